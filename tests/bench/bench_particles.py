"""Particle-filter benchmarks (``make bench``): the global search's detection step on the
shipped Thymio map at random_1's settings (beam-updates-global's particle count, its models),
the motion update, the crossing weighing and the estimate, each alone and together, as a
detection step of :class:`pipeline.replay.recovery.Search` runs them. The compiled loops are
compiled (or loaded from numba's cache) before the timing."""

from __future__ import annotations

from functools import cache

import numpy as np

from pipeline.estimation import particle_filter as pf
from pipeline.io.dataset_file import load_dataset
from pipeline.io.map_image import load_ground_map

from ..conftest import SCENARIOS

#: A step's wheel travels (m), duration (s) and nominal axle (m); the reporting sensor (m,
#: robot frame) and its body-frame displacement (m).
STEP = (0.004, 0.0045, 0.1, 0.095)
SENSOR = (0.072, 0.011)
VELOCITY = np.array([0.004, 0.0003])


@cache
def _cloud() -> tuple[pf.ParticleModel, pf.CellMap, pf.Particles]:
    """random_1's global search model, its map, and particles drawn from a first report."""
    ds = load_dataset(SCENARIOS / "datasets" / "random_1.toml")
    (est,) = (e for e in ds.estimators if e.name == "beam-updates-global")
    assert est.recovery is not None
    model = est.recovery.model
    gmap = load_ground_map(
        ds.map.path, resolution=ds.map.resolution, cell=ds.map.cell, white_above=ds.map.white_above
    )
    p0, p1 = gmap.shifted(np.zeros(2))
    rng = np.random.default_rng(np.random.SeedSequence(1))
    cloud = pf.initialise(rng, model, p0, p1, gmap.normal, SENSOR, VELOCITY, True)
    return model, pf.CellMap(gmap.white, gmap.cell, np.zeros(2)), cloud


def _step(model: pf.ParticleModel, cmap: pf.CellMap, cloud: pf.Particles) -> pf.PoseEstimate:
    rng = np.random.default_rng(np.random.SeedSequence(2))
    pf.predict(cloud, rng, model, *STEP)
    pf.weigh_crossing(cloud, cmap, model, SENSOR, VELOCITY, True)
    return pf.estimate(cloud)


def test_bench_particles_detection_step(benchmark) -> None:  # type: ignore[no-untyped-def]
    model, cmap, cloud = _cloud()
    benchmark(_step, model, cmap, cloud)


def test_bench_particles_predict(benchmark) -> None:  # type: ignore[no-untyped-def]
    model, _, cloud = _cloud()
    rng = np.random.default_rng(np.random.SeedSequence(3))
    benchmark(pf.predict, cloud, rng, model, *STEP)


def test_bench_particles_crossing(benchmark) -> None:  # type: ignore[no-untyped-def]
    model, cmap, cloud = _cloud()
    benchmark(pf.weigh_crossing, cloud, cmap, model, SENSOR, VELOCITY, True)


def test_bench_particles_estimate(benchmark) -> None:  # type: ignore[no-untyped-def]
    _, _, cloud = _cloud()
    benchmark(pf.estimate, cloud)
