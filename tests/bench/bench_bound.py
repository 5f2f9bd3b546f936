"""Compute time of the relaxed lower bound and of the rounding route (``make bench``).

For every shipped scenario: the heuristic's schedule is taken from the committed references
(results/reference/schedules, so no heuristic runs here), the relaxed bound is computed from
it as the optimize stage does (:func:`pipeline.planning.plan_schedule` with ``bound``), and the
rounding route (sum-up rounding of the relaxed optimum, then the heuristic's rounds from it,
:func:`pipeline.switching.rounding.rounded_schedule`) is run and timed beside it. Writes
results/bench/bound_timing.csv: per scenario the reference J, the bound, its accuracy, the
meshes and IPOPT iterations, the bound's solve time (s), its a-posteriori check (the relaxed
weights integrated from x0 and interval by interval, each field on the NLP's branch: J, largest
defect, and whether the optimum passes), the rounding route's J, modes and time (s), and each
schedule's gap to the bound. Times depend on the
machine and its load: measured, never asserted.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from threadpoolctl import threadpool_limits

from pipeline.io.scenario import load_scenario
from pipeline.planning import _bound_from, _Problem, heuristic_options
from pipeline.scenario_numerics import desired_trajectory
from pipeline.stages.reference import SCHEDULES
from pipeline.switching.rounding import rounded_schedule
from pipeline.switching.simulate import time_grid
from pipeline.trajectories import SampledTrajectory

from ..conftest import REPO, SCENARIOS

OUT = Path(os.environ.get("BEAMTRACK_RESULTS", "results")) / "bench"
NAMES = tuple(
    sorted(
        p.stem
        for p in (REPO / SCHEDULES).glob("*.json")
        if (SCENARIOS / p.name).with_suffix(".toml").is_file()
    )
)
ROWS: list[dict[str, Any]] = []


def problem(name: str) -> tuple[_Problem, dict[str, Any]]:
    """The scenario's planning problem and its committed reference schedule."""
    sc = load_scenario(SCENARIOS / f"{name}.toml")
    _, desired = desired_trajectory(sc)
    t = time_grid(0.0, sc.simulation.duration, sc.simulation.dt, [])
    reference = json.loads((REPO / SCHEDULES / f"{name}.json").read_text())
    return _Problem.of(sc, SampledTrajectory(t, desired.sample(t))), reference


@pytest.mark.parametrize("name", NAMES)
def test_bound_and_rounding_time(name: str) -> None:
    prob, ref = problem(name)
    seq = [prob.scenario.landmark_index(n) for n in ref["sequence"]]
    with threadpool_limits(limits=1, user_api="blas"):
        started = time.perf_counter()
        bound = _bound_from(prob, seq, ref["times"])
        bound_time = time.perf_counter() - started
        started = time.perf_counter()
        fine = bound.finest
        rounded = rounded_schedule(
            prob.tracking,
            fine.weights,
            fine.grid,
            step=prob.opt.rounding_step,
            options=heuristic_options(prob.opt),
            states=fine.states,
        ).result
        cost = prob.evaluate(rounded.sequence, rounded.tau).cost
        rounding_time = time.perf_counter() - started
    ROWS.append(
        {
            "scenario": name,
            "reference_cost": ref["cost"],
            "bound": bound.bound,
            "bound_accuracy": bound.accuracy,
            "meshes": ";".join(str(s.intervals) for s in bound.solutions),
            "ipopt_iterations": sum(s.iterations for s in bound.solutions),
            "bound_time_s": bound_time,
            "bound_simulated": bound.simulated,
            "bound_defect": bound.check.defect if bound.check is not None else float("nan"),
            "bound_validated": bound.validated,
            "rounding_cost": cost,
            "rounding_modes": len(rounded.sequence),
            "rounding_time_s": rounding_time,
            "reference_gap": (ref["cost"] - bound.bound) / bound.bound,
            "rounding_gap": (cost - bound.bound) / bound.bound,
        }
    )
    OUT.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(ROWS).to_csv(OUT / "bound_timing.csv", index=False)
    print(f"\n{name}: " + ", ".join(f"{k}={v}" for k, v in ROWS[-1].items()), flush=True)
    assert np.isfinite(bound.bound)
