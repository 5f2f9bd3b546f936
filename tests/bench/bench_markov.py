"""Markov-grid benchmarks (``make bench``): one update of the dataset authors' grid
(docs/method/markov-grid.md) on the shipped Thymio map at random_1's settings (36 headings,
1 cm cells: 36 × 150 × 150), the motion update, the sensor update and the estimate, each alone
and together, as the replay runs them (:func:`pipeline.replay.markov_replay.run_markov_grid`).
The compiled loops are compiled (or loaded from numba's cache) before the timing."""

from __future__ import annotations

from functools import cache

import numpy as np

from pipeline.estimation import markov_grid as mg
from pipeline.io.dataset_file import load_dataset
from pipeline.io.map_image import load_ground_map

from ..conftest import SCENARIOS

#: A step's odometry increment (m, m, rad: robot frame) and its two sensors' readings (grey).
STEP = (0.012, 0.001, 0.05)
READINGS = np.array([0.1, 0.9])


@cache
def _grid() -> tuple[mg.MarkovModel, mg.SensorTables, np.ndarray]:
    """random_1's model and sensor tables on its map, and a grid after a few updates."""
    ds = load_dataset(SCENARIOS / "datasets" / "random_1.toml")
    (est,) = (e for e in ds.estimators if e.kind == "markov-grid")
    assert est.markov is not None
    model = est.markov.model()
    gmap = load_ground_map(
        ds.map.path, resolution=ds.map.resolution, cell=ds.map.cell, white_above=ds.map.white_above
    )
    grey = mg.grey_grid(gmap.white, gmap.cell, model.resolution)
    offsets = np.array([[ds.robot.sensor_forward, lat] for lat in ds.robot.sensor_lateral])
    tables = mg.sensor_tables(grey, offsets, model)
    P = mg.uniform(model, grey.shape)
    for _ in range(5):
        P = mg.observe(mg.move(P, *STEP, model), tables, READINGS, model)
    return model, tables, P


def _update(model: mg.MarkovModel, tables: mg.SensorTables, P: np.ndarray) -> mg.GridEstimate:
    return mg.estimate(mg.observe(mg.move(P, *STEP, model), tables, READINGS, model), model)


def test_bench_markov_update(benchmark) -> None:  # type: ignore[no-untyped-def]
    model, tables, P = _grid()
    benchmark(_update, model, tables, P)


def test_bench_markov_move(benchmark) -> None:  # type: ignore[no-untyped-def]
    model, _, P = _grid()
    benchmark(mg.move, P, *STEP, model)


def test_bench_markov_observe(benchmark) -> None:  # type: ignore[no-untyped-def]
    model, tables, P = _grid()
    benchmark(mg.observe, P, tables, READINGS, model)


def test_bench_markov_estimate(benchmark) -> None:  # type: ignore[no-untyped-def]
    model, _, P = _grid()
    benchmark(mg.estimate, P, model)
