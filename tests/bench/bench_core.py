"""Benchmarks (``make bench``): collected only with ``-o python_files='bench_*.py'``."""

from __future__ import annotations

import numpy as np

from pipeline.geometry import Beam, detect_crossings, swap_lines
from pipeline.io.scenario import load_scenario
from pipeline.scenario_numerics import initial_state, scenario_modes, sequence_indices
from pipeline.switching import simulate_schedule

from ..conftest import SCENARIOS


def test_bench_simulate_fig3(benchmark) -> None:  # type: ignore[no-untyped-def]
    sc = load_scenario(SCENARIOS / "fig3.toml")
    modes = scenario_modes(sc)
    seq = sequence_indices(sc, sc.trajectory.sequence)
    x0 = initial_state(sc)
    benchmark(simulate_schedule, modes, seq, sc.trajectory.times, x0, 0.0, 15.0, 0.01)


def test_bench_detect_crossings(benchmark) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(0)
    beams = [*swap_lines(rng.uniform(-1, 1, (6, 2))), Beam.from_coefficients("l", 1, 1, 0.1)]
    t = np.linspace(0, 100, 100_001)
    xy = np.cumsum(rng.normal(0, 0.01, (t.size, 2)), axis=0)
    benchmark(detect_crossings, beams, t, xy)
