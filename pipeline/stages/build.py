"""Stage 1, build: validate a scenario and sample its desired trajectory.

Writes ``scenario.json`` (every resolved field) and ``desired.csv`` (``x_d`` on the simulation
grid: t, x, y, theta, v, omega).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..robots import STATE_NAMES
from ..scenario_numerics import desired_trajectory
from ..specs import Scenario
from ..switching.simulate import time_grid
from .context import StageContext, StageResult, claim, done
from .tables import table_bytes

STAGE = "build"


def build_params(scenario: Scenario) -> dict[str, object]:
    """The build stage's parameters: the whole resolved scenario."""
    return {"scenario": scenario.to_dict()}


def run_build(ctx: StageContext, scenario: Scenario) -> StageResult:
    """Build the scenario artifact (skipped when it exists)."""
    params = build_params(scenario)
    with claim(ctx, STAGE, scenario.name, {}, params) as (key, found):
        return found or _build(ctx, scenario, key, params)


def _build(
    ctx: StageContext, scenario: Scenario, key: str, params: dict[str, object]
) -> StageResult:
    traj, reference = desired_trajectory(scenario)
    if traj is not None:
        t, xd = traj.t, traj.x
    else:
        t = time_grid(0.0, scenario.simulation.duration, scenario.simulation.dt, [])
        xd = reference.sample(t)
    desired = pd.DataFrame(np.column_stack([t, xd]), columns=["t", *STATE_NAMES])
    with ctx.store.open(STAGE, scenario.name, key) as w:
        w.write_json("scenario.json", scenario.to_dict())
        w.write_bytes("desired.csv", table_bytes(desired))
        path = ctx.store.commit(w, params=params, inputs={}, seed=scenario.simulation.seed)
    return done(ctx, STAGE, scenario.name, key, path)
