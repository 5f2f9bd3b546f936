"""Layout-design objective cost (``make bench``): milliseconds per layout of the closed form
(:class:`~pipeline.design.objective.LayoutObjective`, batches of 1 and of a CMA-ES generation)
against the stepwise recursion through the engines' sensing, on fig6's whole planned path, for
both filters, and of the pose-only filter's error covariance
(:class:`~pipeline.design.error.ErrorObjective`, objective ``error``); and the one-off cost of
reading the predictions' affine maps. Writes results/bench/design_objective.csv; and the sampled
objective's cost per layout (results/bench/design_sampled.csv)."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.design.error import ErrorObjective, expected_error_stepwise
from pipeline.design.layouts import Box, Layout, LayoutSpace
from pipeline.design.nominal import nominal_path
from pipeline.design.objective import LayoutObjective, expected_covariance_stepwise
from pipeline.io.scenario import load_scenario
from pipeline.scenario_numerics import desired_trajectory
from pipeline.sim.epuck.resolve import epuck_config

from ..conftest import REPO, SCENARIOS

OUT = Path(os.environ.get("BEAMTRACK_RESULTS", "results")) / "bench"
GENERATION = 9  # CMA-ES's default population for 3 lines (6 coordinates)


def test_bench_design_objective() -> None:
    sc = load_scenario(SCENARIOS / "fig6.toml")
    sched = json.loads((REPO / "results" / "reference" / "schedules" / "fig6.json").read_text())
    _, desired = desired_trajectory(sc)
    cfg = epuck_config(sc, list(sched["sequence"]), list(sched["times"]), desired)
    path = nominal_path(cfg)
    space = LayoutSpace(3, "line", Box(-0.4, 0.4, -0.4, 0.4))
    rng = np.random.default_rng(0)
    layouts: list[Layout] = [space.decode(rng.random(space.dimension)) for _ in range(GENERATION)]
    rows = []
    kinds = [
        ("beam-updates", "covariance"),
        ("self-calibrating", "covariance"),
        ("beam-updates", "error"),
    ]
    for cond, kind in kinds:
        t0 = time.perf_counter()
        obj = (
            LayoutObjective(cfg, path, cond)
            if kind == "covariance"
            else ErrorObjective(cfg, path, cond)
        )
        setup = time.perf_counter() - t0
        t0 = time.perf_counter()
        for lay in layouts:
            obj.evaluate(lay)
        one = (time.perf_counter() - t0) / len(layouts)
        t0 = time.perf_counter()
        obj.evaluate_many(layouts)
        batch = (time.perf_counter() - t0) / len(layouts)
        t0 = time.perf_counter()
        if kind == "covariance":
            expected_covariance_stepwise(cfg, path, layouts[:3], cond)
        else:
            expected_error_stepwise(cfg, path, layouts[:3], cond)
        stepwise = (time.perf_counter() - t0) / 3
        rows.append(
            {
                "condition": cond,
                "objective": kind,
                "steps": cfg.n_steps,
                "affine_map_s": setup,
                "closed_form_ms": 1000 * one,
                "closed_form_batched_ms": 1000 * batch,
                "stepwise_ms": 1000 * stepwise,
            }
        )
    table = pd.DataFrame(rows)
    OUT.mkdir(parents=True, exist_ok=True)
    table.to_csv(OUT / "design_objective.csv", index=False)
    print()
    print(table.to_string(index=False))


def test_bench_sampled_objective() -> None:
    """The sampled objective's cost per layout on fig6's whole planned path (30 design robots,
    the pose-only filter on the compiled engine), wall and CPU seconds, one thread. Writes
    results/bench/design_sampled.csv."""
    from pipeline.design.sampled import SampledObjective

    sc = load_scenario(SCENARIOS / "fig6.toml")
    sched = json.loads((REPO / "results" / "reference" / "schedules" / "fig6.json").read_text())
    _, desired = desired_trajectory(sc)
    cfg = epuck_config(sc, list(sched["sequence"]), list(sched["times"]), desired)
    space = LayoutSpace(3, "line", Box(-0.4, 0.4, -0.4, 0.4))
    rng = np.random.default_rng(0)
    layouts = [space.decode(rng.random(space.dimension)) for _ in range(GENERATION)]
    robots = 30
    obj = SampledObjective(cfg, "beam-updates", robots=robots, seed=1, scenario="fig6", n_threads=1)
    obj.scores(layouts[:1])  # the kernel's first compilation is not a layout's cost
    t0, c0 = time.perf_counter(), time.process_time()
    obj.scores(layouts)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    table = pd.DataFrame(
        [
            {
                "condition": "beam-updates",
                "robots": robots,
                "steps": cfg.n_steps,
                "wall_ms_per_layout": 1000 * wall / len(layouts),
                "cpu_ms_per_layout": 1000 * cpu / len(layouts),
                "robot_steps_per_cpu_s": robots * cfg.n_steps * len(layouts) / cpu,
            }
        ]
    )
    OUT.mkdir(parents=True, exist_ok=True)
    table.to_csv(OUT / "design_sampled.csv", index=False)
    print()
    print(table.to_string(index=False))
