"""Stage 3, simulate: run the scenario's schedule and record what happened.

Engine of this stage: the noiseless unicycle of eq. (1) driven by the chase primitives under the
optimized schedule, integrated with RK4 at ``simulation.dt`` with every switch on a step. The
engine is deterministic and draws no random numbers, so it runs once whatever the number of
seeds (the runs table has one row, seed 0); seeds matter to the noisy engines of sec. V.
Writes ``runs.csv``, ``trajectory.csv`` (state, reference and active mode) and
``crossings.csv`` (beam crossings of the true path).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pandas as pd

from ..geometry import detect_crossings
from ..io.scenario import Scenario
from ..robots import STATE_NAMES
from ..sim import tracking_metrics
from ..switching import simulate_schedule
from ..world import initial_state, scenario_modes, sequence_indices
from .build import STAGE as BUILD
from .context import StageContext, StageResult, claim, done
from .epuck import ENGINE as EPUCK_ENGINE
from .epuck import simulate_epuck
from .optimize import STAGE as OPTIMIZE
from .optimize import load_reference
from .tables import table_bytes, write_table

STAGE = "simulate"
ENGINE = "unicycle-noiseless-rk4"


def load_schedule(ctx: StageContext, scenario: str, key: str) -> dict[str, Any]:
    """The ``schedule.json`` of an optimize artifact."""
    path = ctx.store.directory(OPTIMIZE, scenario, key) / "schedule.json"
    value: dict[str, Any] = json.loads(path.read_text())
    return value


def run_simulate(
    ctx: StageContext,
    scenario: Scenario,
    build_key: str,
    optimize_key: str,
    seeds: int | None = None,
    seed: int | None = None,
    log_seeds: int = 3,
) -> StageResult:
    """Simulate ``seeds`` runs (default: the scenario's) from root ``seed``.

    e-puck scenarios run the sec. V Monte Carlo (:mod:`pipeline.stages.epuck`), both conditions,
    with MCAP logs of the first ``log_seeds`` seeds; unicycle scenarios the noiseless engine.
    """
    n_seeds = scenario.simulation.seeds if seeds is None else seeds
    root = scenario.simulation.seed if seed is None else seed
    epuck = scenario.robot.model == "epuck"
    params: dict[str, Any] = {
        "engine": EPUCK_ENGINE if epuck else ENGINE,
        "seeds": n_seeds,
        "seed": root,
    }
    if epuck:
        params["log_seeds"] = min(log_seeds, n_seeds)
    inputs = {BUILD: build_key, OPTIMIZE: optimize_key}
    with claim(ctx, STAGE, scenario.name, inputs, params) as (key, found):
        return found or _simulate(ctx, scenario, build_key, optimize_key, key, params)


def _simulate(
    ctx: StageContext,
    scenario: Scenario,
    build_key: str,
    optimize_key: str,
    key: str,
    params: dict[str, Any],
) -> StageResult:
    n_seeds, root, epuck = params["seeds"], params["seed"], "log_seeds" in params
    inputs = {BUILD: build_key, OPTIMIZE: optimize_key}
    schedule = load_schedule(ctx, scenario.name, optimize_key)
    reference = load_reference(ctx, scenario.name, build_key)
    if epuck:
        with ctx.store.open(STAGE, scenario.name, key) as w:
            extra = simulate_epuck(
                scenario, schedule, reference, n_seeds, root, params["log_seeds"], w
            )
            path = ctx.store.commit(
                w, params=params, inputs=inputs, seed=root, extra={"engine_info": extra}
            )
        return done(ctx, STAGE, scenario.name, key, path)
    modes = scenario_modes(scenario)
    seq = sequence_indices(scenario, schedule["sequence"])
    sim = scenario.simulation
    weight = np.array(scenario.optimize.weight)
    rows = []
    first: dict[str, Any] = {}
    for i in range(1):  # deterministic engine: one run stands for every seed
        traj = simulate_schedule(
            modes,
            seq,
            schedule["times"],
            initial_state(scenario, reference),
            0.0,
            sim.duration,
            sim.dt,
        )
        xd = reference.sample(traj.t)
        m = tracking_metrics(traj.t, traj.x, xd, weight)
        crossings = detect_crossings(scenario.beams, traj.t, traj.x[:, :2])
        rows.append(
            {
                "scenario": scenario.name,
                "condition": "noiseless",
                "seed": i,
                "tracking_rms": m.rms,
                "tracking_max": m.max,
                "tracking_final": m.final,
                "cost": m.cost,
                "crossings": len(crossings),
            }
        )
        if i == 0:
            first = {"traj": traj, "xd": xd, "crossings": crossings}
    runs = pd.DataFrame(rows)
    traj, xd = first["traj"], first["xd"]
    cols = {"t": traj.t}
    cols.update({n: traj.x[:, j] for j, n in enumerate(STATE_NAMES)})
    cols.update({f"{n}_d": xd[:, j] for j, n in enumerate(STATE_NAMES)})
    cols["mode"] = np.asarray([schedule["sequence"][s] for s in traj.mode])
    trajectory = pd.DataFrame(cols)
    crossings_df = pd.DataFrame(
        [
            {
                "time": c.time,
                "beam": scenario.beams[c.beam].name,
                "sign": c.sign,
                "x": c.point[0],
                "y": c.point[1],
            }
            for c in first["crossings"]
        ],
        columns=["time", "beam", "sign", "x", "y"],
    )
    with ctx.store.open(STAGE, scenario.name, key) as w:
        write_table(w, "runs", runs)
        w.write_bytes("trajectory.csv", table_bytes(trajectory))
        w.write_bytes("crossings.csv", table_bytes(crossings_df))
        path = ctx.store.commit(w, params=params, inputs=inputs, seed=root)
    return done(ctx, STAGE, scenario.name, key, path)
