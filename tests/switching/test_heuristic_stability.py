"""The sec. IV-C heuristic does not flip on rounding: a relative 1e-12 change of the cost, or
another BLAS kernel (different rounding in the trust-region linear algebra), gives the committed
reference schedule (``results/reference/schedules/``, made with the default kernel): the same
mode sequence and the same switching times on the shipped e-puck scenarios."""

from __future__ import annotations

import dataclasses
import io
import json
import os
import platform
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from pipeline.io.scenario import load_scenario
from pipeline.planning import plan_schedule
from pipeline.scenario_numerics import desired_trajectory
from pipeline.stages.tables import table_bytes
from pipeline.switching.simulate import time_grid
from pipeline.trajectories import SampledTrajectory

from ..conftest import SCENARIOS

REFERENCE_SCHEDULES = SCENARIOS.parent / "results" / "reference" / "schedules"

#: Largest difference of switching times (s) allowed (measured: 7e-11 on fig6; 2e-12 on fig7
#: with cut_radius).
TIME_TOL = 1e-9


def plan(name: str, scale: float = 1.0) -> dict[str, object]:
    """The heuristic's schedule of a shipped scenario, its cost weight scaled by ``scale``, from
    x_d as the build stage stores it (``desired.csv``)."""
    sc = load_scenario(SCENARIOS / f"{name}.toml")
    weight = tuple(w * scale for w in sc.optimize.weight)
    sc = dataclasses.replace(sc, optimize=dataclasses.replace(sc.optimize, weight=weight))
    _, desired = desired_trajectory(sc)
    t = time_grid(0.0, sc.simulation.duration, sc.simulation.dt, [])
    table = pd.DataFrame(np.column_stack([t, desired.sample(t)]))
    stored = pd.read_csv(io.BytesIO(table_bytes(table))).to_numpy(dtype=float)
    res = plan_schedule(sc, SampledTrajectory(stored[:, 0], stored[:, 1:]), None)
    return {"sequence": res.sequence, "times": res.times, "cost": res.cost / scale}


def other_kernel_env() -> dict[str, str]:
    env = dict(os.environ)
    env["OPENBLAS_CORETYPE"] = "Prescott" if platform.machine() == "x86_64" else "ARMV8"
    env["OPENBLAS_NUM_THREADS"] = "1"
    return env


def assert_same(name: str, a: dict[str, object], b: dict[str, object]) -> None:
    assert a["sequence"] == b["sequence"], f"{name}: the mode sequence changed"
    ta, tb = np.asarray(a["times"]), np.asarray(b["times"])
    assert np.abs(ta - tb).max() <= TIME_TOL
    assert float(b["cost"]) == pytest.approx(float(a["cost"]), rel=1e-8)  # type: ignore[arg-type]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig6", "fig7"])
def test_heuristic_survives_rounding(name: str) -> None:
    reference = json.loads((REFERENCE_SCHEDULES / f"{name}.json").read_text())
    code = (
        "import json, sys; sys.path.insert(0, '.');"
        "from tests.switching.test_heuristic_stability import plan;"
        f"print(json.dumps(plan({name!r})))"
    )
    other = subprocess.Popen(  # runs beside the in-process plan
        [sys.executable, "-c", code],
        env=other_kernel_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=SCENARIOS.parent,
    )
    perturbed = plan(name, 1.0 + 1e-12)
    out, err = other.communicate()
    assert other.returncode == 0, err
    assert len(reference["sequence"]) > 50
    assert_same(name, reference, perturbed)
    assert_same(name, reference, json.loads(out.strip().splitlines()[-1]))
