"""Stage 1, build: validate a scenario and sample its desired trajectory.

Writes ``scenario.json`` (every resolved field) and ``desired.csv`` (``x_d`` on the simulation
grid: t, x, y, theta, v, omega).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ..artifacts import ArtifactStore
from ..robots import STATE_NAMES
from ..scenario_numerics import desired_trajectory
from ..specs import Scenario
from ..switching.simulate import time_grid
from ..trajectories import SampledTrajectory
from . import names
from .context import StageContext, StageResult, claim, done
from .graph import StageStep, StepCall
from .tables import read_artifact_json, read_table, table_bytes

STAGE = names.BUILD
SCENARIO_FILE = "scenario.json"
DESIRED_FILE = "desired.csv"


def build_params(scenario: Scenario) -> dict[str, object]:
    """The build stage's parameters: the whole resolved scenario."""
    return {"scenario": scenario.to_dict()}


def run_build(ctx: StageContext, scenario: Scenario) -> StageResult:
    """Build the scenario artifact (skipped when it exists)."""
    params = build_params(scenario)
    with claim(ctx, STAGE, scenario.name, {}, params) as (key, found):
        return found or _build(ctx, scenario, key, params)


def _step(call: StepCall) -> StageResult:
    return run_build(call.ctx, call.scenario)


#: The build stage reads no other stage.
STEP = StageStep(STAGE, (), _step)


def _build(
    ctx: StageContext, scenario: Scenario, key: str, params: dict[str, object]
) -> StageResult:
    traj, desired_path = desired_trajectory(scenario)
    if traj is not None:
        t, xd = traj.t, traj.x
    else:
        t = time_grid(0.0, scenario.simulation.duration, scenario.simulation.dt, [])
        xd = desired_path.sample(t)
    desired = pd.DataFrame(np.column_stack([t, xd]), columns=["t", *STATE_NAMES])
    with ctx.store.open(STAGE, scenario.name, key) as w:
        w.write_json(SCENARIO_FILE, scenario.to_dict())
        w.write_bytes(DESIRED_FILE, table_bytes(desired))
        path = ctx.store.commit(w, params=params, inputs={}, seed=scenario.simulation.seed)
    return done(ctx, STAGE, scenario.name, key, path)


def read_scenario_record(store: ArtifactStore, scenario: str, key: str) -> dict[str, Any]:
    """The resolved scenario (``scenario.json``) of the build artifact ``key`` of ``scenario``
    (OSError or ValueError when it cannot be read; :func:`.tables.read_artifact_json`)."""
    return read_artifact_json(store, STAGE, scenario, key, SCENARIO_FILE)


def read_desired(store: ArtifactStore, scenario: str, key: str) -> pd.DataFrame:
    """x_d as the build artifact ``key`` of ``scenario`` sampled it (``desired.csv``: t in s,
    x, y in m, theta in rad, v in m/s, omega in rad/s)."""
    return read_table(store.directory(STAGE, scenario, key) / DESIRED_FILE)


def read_desired_trajectory(store: ArtifactStore, scenario: str, key: str) -> SampledTrajectory:
    """:func:`read_desired` as a :class:`~pipeline.trajectories.SampledTrajectory`."""
    arr = read_desired(store, scenario, key).to_numpy(dtype=float)
    return SampledTrajectory(arr[:, 0], arr[:, 1:])


def desired_inputs(store: ArtifactStore, scenario: str, key: str) -> dict[str, str]:
    """The input record of an artifact computed from x_d alone: ``build/desired.csv`` → the
    SHA-256 of that file of the build artifact ``key`` (from its manifest), so that builds
    differing elsewhere share what follows from x_d."""
    outputs = store.manifest(STAGE, scenario, key)["outputs"]
    return {f"{STAGE}/{DESIRED_FILE}": str(outputs[DESIRED_FILE]["sha256"])}
