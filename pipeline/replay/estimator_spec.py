"""The estimator entries of a dataset file (``[[estimators]]``), as frozen objects (parsed and
validated by :mod:`pipeline.io.dataset_file`): which estimator, its noise model, its association
rule, and the settings of its recovery search (``[estimators.recovery]``) or of the Markov grid
(``[estimators.markov]``). Units: metres, seconds, radians.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ..estimation.batched import EstimatorModel
from ..estimation.markov_grid import MarkovModel
from ..estimation.particle_filter import ParticleModel
from ..fields import documented, required
from .estimator_kinds import estimator_kinds

#: The estimators a dataset file may run: the filters by their registry names
#: (:data:`pipeline.estimation.registry.ESTIMATORS`), and replay's own (the dataset authors'
#: Markov grid): :func:`pipeline.replay.estimator_kinds.estimator_kinds`.
ESTIMATOR_KINDS: tuple[str, ...] = estimator_kinds()
#: The kinds of earlier dataset files and their names now (read as an error naming the new one).
RENAMED_KINDS: dict[str, str] = {
    "odometry": "odometry-only",
    "ekf": "beam-updates",
    "calibrating-ekf": "self-calibrating",
}
ASSOCIATION_RULES: tuple[str, ...] = ("nearest", "crossing-rate")


#: The recovery search's particle filter: more particles, wider crossing and outlier models
#: and a milder colour check than :class:`~pipeline.estimation.particle_filter.ParticleModel`'s
#: defaults (real detections).
RECOVERY_PARTICLES = ParticleModel(
    particles=100000,
    min_particles=20000,
    per_bin=100,
    hit_sigma=0.006,
    outlier=0.3,
    colour_miss=0.5,
)


#: The particle-filter keys of an ``[estimators.recovery]`` table (the fields of
#: :class:`~pipeline.estimation.particle_filter.ParticleModel`, with the defaults of
#: :data:`RECOVERY_PARTICLES`): key → (unit, meaning).
RECOVERY_MODEL_DOCS: dict[str, tuple[str, str]] = {
    "particles": ("", "particles drawn when a search (re)starts (at most 2000000)"),
    "min_particles": ("", "fewest particles kept after resampling"),
    "per_bin": ("", "particles per occupied (2 cm, 2 cm, 10°) bin after resampling"),
    "wheel_variance_per_metre": ("m²/m", "per-particle wheel noise per metre of travel"),
    "wheel_variance_per_second": ("m²/s", "per-particle wheel noise per second"),
    "scale_sigma": ("", "σ of each particle's wheel scale ratios around 1"),
    "hit_sigma": ("m", "spread of a crossing across its beam"),
    "outlier": ("", "probability that a detection crossed no mapped boundary"),
    "colour_miss": ("", "weight of a particle whose sensor is on the wrong colour"),
    "colour_spacing": ("m", "odometry travel between colour checks"),
    "direction_tolerance": ("rad", "as for the EKFs"),
    "initial_particles": (
        "",
        "particles drawn at a (re)start when more than `particles` (0: `particles`); the"
        " first resampling keeps at most `particles`",
    ),
}


@dataclass(frozen=True)
class RecoveryConfig:
    """Recovery of a lost pose by a global particle search (:mod:`pipeline.replay.recovery`,
    :mod:`pipeline.estimation.particle_filter`), started on a divergence alarm.

    Attributes
    ----------
    seed
        Entropy of the ``numpy.random.SeedSequence`` of the estimator's random generator.
    model
        The particle filter's sizes and noise (the dataset file gives its fields in the
        recovery table itself).
    min_detections
        Detections the search must have used before it may hand back.
    converged_position_sigma, converged_heading_sigma
        Hand-back when the cloud's largest position standard deviation (m) and its heading
        standard deviation (rad) are both below these.
    max_travel
        A search not handed back after this much odometry travel (m) starts over.
    track
        After the hand-back the particle filter keeps running on the same odometry and
        detections and its cloud is the estimator's output; the EKF only watches for the
        next alarm (which starts a new search).
    lost_travel
        With ``track``: the tracking cloud watches itself and the EKF's alarm is not used
        (0: the EKF's alarm, as without ``track``). The cloud is lost when its colour checks
        have disagreed with the sensors for this much sensor travel in a row (m), a check
        disagreeing when the cloud's mean colour likelihood is below
        ``lost_colour_likelihood``; or when ``lost_crossings`` detections in a row had a mean
        crossing likelihood below ``lost_crossing_likelihood`` (:mod:`pipeline.replay.recovery`).
    lost_colour_likelihood, lost_crossing_likelihood, lost_crossings
        See ``lost_travel``.
    off_floor_below
        Raw reading (the sensor's units) below which every sensor at once means the robot is
        off the floor, lifted (0: never): a tracking cloud raises its alarm, a search drops its
        particles, and neither uses a detection until the robot is back on the floor; the
        search starts again from the first detection after (:mod:`pipeline.replay.recovery`).
    """

    seed: int = required("", "entropy of the `SeedSequence` of the estimator's generator")
    model: ParticleModel = documented(
        RECOVERY_PARTICLES, "", "the particle filter: its fields are keys of this table"
    )
    min_detections: int = documented(10, "", "detections used before a hand-back")
    converged_position_sigma: float = documented(
        0.015, "m", "hand-back once the cloud's largest position σ is below it"
    )
    converged_heading_sigma: float = documented(
        0.1, "rad", "hand-back once the cloud's heading σ is below it"
    )
    max_travel: float = documented(
        3.0, "m", "a search not converged after this much odometry travel starts over"
    )
    track: bool = documented(
        False, "", "the particles keep running after the hand-back and are the output"
    )
    lost_travel: float = documented(
        0.0,
        "m",
        "with `track`: the cloud's own alarm after this much travel of colour disagreement"
        " (0: the EKF's alarm)",
    )
    lost_colour_likelihood: float = documented(
        0.75, "", "a colour check disagrees below this mean likelihood of the cloud"
    )
    lost_crossing_likelihood: float = documented(
        0.45, "", "a detection disagrees below this mean crossing likelihood of the cloud"
    )
    lost_crossings: int = documented(
        3, "", "the cloud's alarm after this many disagreeing detections in a row"
    )
    off_floor_below: float = documented(
        0.0,
        "raw",
        "every sensor below it: the robot is lifted, the search waits for the floor (0: never)",
    )

    def to_dict(self) -> dict[str, Any]:
        """The flat table of the dataset file: the seed, the model's fields, the rest."""
        d = dataclasses.asdict(self)
        model = d.pop("model")
        return {"seed": d.pop("seed"), **model, **d}


@dataclass(frozen=True)
class MarkovConfig:
    """The dataset authors' Markov localization (:mod:`pipeline.estimation.markov_grid`,
    docs/method/markov-grid.md): the grid, their noise, how often it runs and when its
    self-confidence counts as converged.

    Attributes
    ----------
    headings, resolution, sigma_obs, alpha_xy, alpha_theta, prob_uniform, max_prob_error,
    confidence_xy, confidence_heading
        As :class:`~pipeline.estimation.markov_grid.MarkovModel` (sources there).
    step_samples
        The grid is updated every this many samples (their ``--skip_steps`` default 3: one
        step per 0.3 s at 10 Hz, the period of their paper, sec. 4).
    confident
        Self-confidence (W.7) at or above which the estimate counts as converged (their paper
        plots trajectories "starting from a confidence level of 0.2", sec. 4).
    """

    headings: int = documented(36, "", "heading cells over 360° (the authors recommend 36)")
    resolution: float = documented(0.01, "m", "position cell size (the authors': 1 cm)")
    sigma_obs: float = documented(
        0.5, "", "σ of a reading around the map's grey level, 0-1 scale (theirs: 0.5)"
    )
    alpha_xy: float = documented(0.1, "", "relative translation error of the motion model")
    alpha_theta: float = documented(0.1, "", "relative rotation error of the motion model")
    prob_uniform: float = documented(
        0.0, "", "weight of the uniform distribution mixed in at each step (kidnappings)"
    )
    max_prob_error: float = documented(
        0.01, "", "a motion kernel stops below this fraction of its peak"
    )
    confidence_xy: float = documented(0.03, "m", "self-confidence: mass within this distance")
    confidence_heading: float = documented(
        0.17453292519943295, "rad", "self-confidence: mass within this heading (10°)"
    )
    step_samples: int = documented(3, "samples", "one grid step every this many samples")
    confident: float = documented(
        0.2, "", "self-confidence at or above which the estimate counts as converged"
    )

    def model(self) -> MarkovModel:
        """The grid's model."""
        return MarkovModel(
            headings=self.headings,
            resolution=self.resolution,
            sigma_obs=self.sigma_obs,
            alpha_xy=self.alpha_xy,
            alpha_theta=self.alpha_theta,
            prob_uniform=self.prob_uniform,
            max_prob_error=self.max_prob_error,
            confidence_xy=self.confidence_xy,
            confidence_heading=self.confidence_heading,
        )


@dataclass(frozen=True)
class EstimatorConfig:
    """One estimator and its noise model.

    Attributes
    ----------
    name
        Label of the estimator in tables and logs.
    kind
        A registry name (:func:`~pipeline.replay.estimator_kinds.estimator_kinds`; shipped:
        :data:`ESTIMATOR_KINDS`): ``odometry-only`` (dead reckoning),
        ``beam-updates`` (x, y, θ with beam updates, eqs. 5-7 at the sensor) or
        ``self-calibrating`` (adds the left/right wheel and axle scales); or one of replay's own
        (:data:`pipeline.replay.estimator_kinds.REPLAY_ONLY`: ``markov-grid``).
    wheel_variance_per_metre
        Variance (m² per metre of the wheel's travel) of each wheel's travel error.
    wheel_variance_per_second
        Variance (m² per second) of each wheel's travel error added whatever the motion
        (odometry drift of a standing robot).
    initial_position_sigma, initial_heading_sigma
        Standard deviations of the initial estimate (m, rad).
    sensor_sigma
        Standard deviation (m) of the crossing point across the boundary line.
    gate
        χ² gate (2 dof) on the distance from the predicted sensor point to a segment.
    ambiguity
        A detection is dropped when a second segment is within this much χ² of the best.
    direction_tolerance
        Angle (rad) beyond perpendicular by which the estimated sensor motion may point
        against the crossing direction the colour change implies.
    scale_sigma, axle_sigma
        ``self-calibrating``: initial standard deviations of the wheel and axle scales.
    scale_variance_per_metre
        ``self-calibrating``: random-walk variance of each scale per metre travelled.
    association
        ``nearest`` (the candidate nearest in χ²) or ``crossing-rate`` (the most likely
        candidate, the χ² likelihood times the rate at which the sensor's motion crosses the
        segment; :func:`pipeline.replay.association.associate`).
    extent_update
        After each beam update, also use that the crossing point lies on the segment's extent
        (its run of collinear neighbours): a truncated-Gaussian update along the line
        (:func:`pipeline.estimation.odometry_filters.extent_measurement`).
    recovery
        ``beam-updates`` and ``self-calibrating``: recover from divergence alarms by a global
        particle search (None: no recovery).
    unknown_start
        Start from a uniform prior over the map (every position and heading) instead of the
        initial pose: the recovery search runs from the first detection and hands back to the
        EKF (needs ``recovery``).
    markov
        ``markov-grid``: the grid and its noise (None: the defaults); it always starts from
        a uniform prior.
    """

    name: str = required("", "label in tables and logs (letters, digits, `-_.`)")
    kind: str = required(
        "",
        "an estimator registry name, `odometry-only`, `beam-updates` (x, y, θ) or"
        " `self-calibrating` (adds k_l, k_r, k_b), or replay's own `markov-grid` (the dataset"
        " authors' Markov localization)",
    )
    wheel_variance_per_metre: float = documented(
        1e-4, "m²/m", "variance of each wheel's travel error per metre it travels"
    )
    wheel_variance_per_second: float = documented(
        1e-6, "m²/s", "the same per second whatever the motion (drift of a standing robot)"
    )
    initial_position_sigma: float = documented(0.003, "m", "σ of the initial position")
    initial_heading_sigma: float = documented(0.03, "rad", "σ of the initial heading")
    sensor_sigma: float = documented(0.004, "m", "σ of the crossing point across the boundary")
    gate: float = documented(9.21, "χ², 2 dof", "association gate (99 %)")
    ambiguity: float = documented(
        0.0, "χ²", "drop a detection when a candidate on another line is within this much χ²"
    )
    direction_tolerance: float = documented(
        0.3, "rad", "how far past perpendicular the sensor motion may point against the crossing"
    )
    scale_sigma: float = documented(
        0.03, "", "`self-calibrating`: initial σ of the wheel scale ratios"
    )
    axle_sigma: float = documented(0.05, "", "`self-calibrating`: initial σ of the axle ratio")
    scale_variance_per_metre: float = documented(
        1e-6, "1/m", "`self-calibrating`: random-walk variance of each ratio per metre"
    )
    association: str = documented(
        "nearest", "", "`nearest` (least χ²) or `crossing-rate` (χ² likelihood × crossing rate)"
    )
    extent_update: bool = documented(
        False, "", "after each beam update, also use that the crossing lies on the segment's run"
    )
    recovery: RecoveryConfig | None = documented(
        None,
        "",
        "the `[estimators.recovery]` table: a global search on divergence alarms",
        shown="none (no recovery)",
    )
    unknown_start: bool = documented(
        False,
        "",
        "start from a uniform prior over the map: the recovery search from the first detection"
        " (needs `[estimators.recovery]`)",
    )
    markov: MarkovConfig | None = documented(
        None,
        "",
        "`markov-grid`: the `[estimators.markov]` table (the grid and its noise)",
        shown="none (the defaults)",
    )


def replay_model(cfg: EstimatorConfig, axle: float) -> EstimatorModel:
    """The model a dataset's estimator ``cfg`` gives its filter's definition: its wheel
    variance per metre ``q_d`` for the pose-only and the self-calibrating filters alike, its
    per-second wheel variance ``q_t`` and ratio random walk ``q_k``, the prior of the ratios,
    no heading random walk, and the nominal axle ``axle`` (m). The dataset's noise model
    replaces the filter's own (``DefinedFilter.own_model`` is the simulation's)."""
    q = cfg.wheel_variance_per_metre
    return EstimatorModel(
        axle_length=axle,
        wheel_variance=q,
        calibrating_wheel_variance=q,
        wheel_scale_sigma=cfg.scale_sigma,
        axle_scale_sigma=cfg.axle_sigma,
        wheel_variance_per_second=cfg.wheel_variance_per_second,
        scale_variance=cfg.scale_variance_per_metre,
    )
