"""The particle filter's models and sizes (:class:`ParticleModel`), the settings a dataset
file's global search gives :mod:`pipeline.estimation.particle_filter`."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ParticleModel:
    """The particle filter's models and sizes.

    Attributes
    ----------
    particles
        Particles drawn at initialisation (unless ``initial_particles``), and the most kept
        after resampling.
    min_particles
        Fewest particles kept after resampling.
    per_bin
        Particles per occupied pose bin (2 cm, 2 cm, 10°) after resampling.
    wheel_variance_per_metre, wheel_variance_per_second
        ``q_d`` (m² per m of the wheel's travel) and ``q_t`` (m² per s) of the per-particle
        wheel noise.
    scale_sigma
        Standard deviation of the particles' wheel scale ratios around 1.
    hit_sigma
        ``σ`` (m): spread of the crossing point across the beam.
    outlier
        ``ε``: probability that a report is not the crossing of a mapped boundary.
    colour_miss
        Weight of a particle whose sensor is on the wrong colour (per colour check).
    colour_spacing
        Odometry travel (m) between colour checks.
    direction_tolerance
        Angle (rad) past perpendicular by which the sensor's motion may point against the
        crossing direction its colour change implies.
    initial_particles
        Particles drawn at initialisation, when more than ``particles`` (0: ``particles``):
        many while the cloud covers every beam of the map, down to at most ``particles`` at
        the first resampling, once the first reports have thinned it.
    """

    particles: int = 50000
    min_particles: int = 2000
    per_bin: int = 50
    wheel_variance_per_metre: float = 1e-4
    wheel_variance_per_second: float = 1e-6
    scale_sigma: float = 0.03
    hit_sigma: float = 0.005
    outlier: float = 0.1
    colour_miss: float = 0.3
    colour_spacing: float = 0.01
    direction_tolerance: float = 0.1
    initial_particles: int = 0
