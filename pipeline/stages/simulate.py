"""Stage 3, simulate: run the scenario's schedule and record what happened.

Unicycle scenarios: the noiseless unicycle of eq. (1) driven by the chase primitives under the
optimized schedule, integrated with RK4 at ``simulation.dt`` with every switch on a step. The
engine is deterministic and draws no random numbers, so it runs once whatever the number of
seeds (the runs table has one row, seed 0). Writes ``runs.csv``, ``trajectory.csv`` (state,
reference and active mode) and ``crossings.csv`` (beam crossings of the true path).

e-puck scenarios: the sec. V Monte Carlo (:func:`pipeline.sim.montecarlo.run_monte_carlo`, the
driver the sweeps use too), every condition of ``[estimator] conditions`` on the same seeds
(:func:`simulate_epuck`).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pandas as pd

from ..geometry import detect_crossings
from ..io.mcap_log import world_scene, write_run_log
from ..robots import STATE_NAMES
from ..scenario_numerics import initial_state, scenario_modes, sequence_indices
from ..sim import tracking_metrics
from ..sim.epuck_metrics import (
    calibration_series,
    consistency_series,
    consistency_summary,
    error_bands,
    error_per_loop,
    nis_series,
    summary_table,
)
from ..sim.epuck_setup import epuck_config
from ..sim.montecarlo import loop_period, run_monte_carlo
from ..specs import Scenario
from ..switching import simulate_schedule
from ..trajectories import SampledTrajectory
from .build import STAGE as BUILD
from .context import StageContext, StageResult, claim, done
from .epuck import ENGINE as EPUCK_ENGINE
from .optimize import STAGE as OPTIMIZE
from .optimize import load_desired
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

    e-puck scenarios run the sec. V Monte Carlo (:func:`simulate_epuck`), every condition, with
    MCAP logs of the first ``log_seeds`` seeds; unicycle scenarios the noiseless engine.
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
    reference = load_desired(ctx, scenario.name, build_key)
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


def simulate_epuck(
    scenario: Scenario,
    schedule: dict[str, Any],
    reference: SampledTrajectory,
    seeds: int,
    root: int,
    log_seeds: int,
    writer: Any,
) -> dict[str, Any]:
    """Run every condition for ``seeds`` seeds and write the tables and logs into ``writer``.

    Trial i is child i of ``SeedSequence(root)`` (child ``seeds`` seeds the bootstrap). Writes
    ``runs`` (one row per condition and seed), ``summary`` (percentiles, fraction lost, fraction
    within the lost threshold after the first loop, paired differences of every pair of
    conditions with bootstrap intervals), ``consistency`` (per condition: average NEES and NIS
    against their χ² bands), ``bands.csv`` (estimate error over time), ``nees.csv`` (average
    NEES over time), ``nis.csv`` (average NIS per time window), ``calibration.csv`` (estimated
    against true ratios over time, for estimators that have them), ``loops`` (per condition and
    loop of a circular or figure-eight x_d: the largest estimate error, and the tracking and
    estimate RMS over seeds with bootstrap intervals from child 0 of the bootstrap seed;
    :func:`~pipeline.sim.epuck_metrics.error_per_loop`), ``paths.csv`` (seed 0 of each
    condition: truth, estimate, x_d), ``ellipses.csv`` (seed 0: the estimate and its pose
    covariance at every detection) and ``logs/CONDITION-seedN.mcap`` for the first
    ``log_seeds`` seeds.
    """
    cfg = epuck_config(scenario, schedule["sequence"], schedule["times"], reference)
    children = np.random.SeedSequence(root).spawn(seeds + 1)
    trial_seeds, stats_seed = children[:seeds], children[seeds]
    period = loop_period(scenario)
    mc = run_monte_carlo(
        cfg,
        trial_seeds,
        np.arange(seeds, dtype=np.int64),
        scenario.name,
        record=range(log_seeds),
        settle=period or 0.0,
        keep_runs=True,
    )
    names = [b.name for b in scenario.beams]
    scene = world_scene(
        cfg.markings.lines,
        names,
        cfg.width,
        cfg.landmarks,
        [lm.name for lm in scenario.landmarks],
        2.0,
    )
    loop_entropy = int(np.random.default_rng(stats_seed.spawn(1)[0]).integers(0, 2**63))
    every = max(1, round(0.1 / cfg.dt))
    t = np.arange(cfg.n_steps + 1, dtype=np.float64) * cfg.dt
    bands, loops, nees, nis, calib, paths, ellipses, consistency = ([] for _ in range(8))
    for cond, run in mc.merged.items():
        bands.append(error_bands(run))
        nees.append(consistency_series(run))
        nis.append(nis_series(run))
        calib.append(calibration_series(run))
        consistency.append(consistency_summary(run, scenario.name, period or 0.0))
        if period is not None:
            loops.append(error_per_loop(run, period, scenario.name, loop_entropy))
        for seed_id, data in sorted(mc.recorded[cond].items()):
            writer.write_bytes(
                f"logs/{cond}-seed{seed_id}.mcap",
                write_run_log(
                    t,
                    data["truth"],
                    data["estimate"],
                    cfg.desired,
                    data["events"],
                    scene,
                    names,
                    every,
                ),
            )
            if seed_id == 0:
                paths.append(_path_table(cond, t, data, cfg.desired, every))
                ellipses.append(_ellipse_table(cond, data, cfg.dt))
    runs_df = mc.runs
    summary = summary_table(runs_df, np.random.default_rng(stats_seed))
    write_table(writer, "runs", runs_df)
    write_table(writer, "summary", summary)
    write_table(writer, "consistency", pd.DataFrame(consistency))
    writer.write_bytes("bands.csv", table_bytes(pd.concat(bands, ignore_index=True)))
    writer.write_bytes("nees.csv", table_bytes(pd.concat(nees, ignore_index=True)))
    writer.write_bytes("nis.csv", table_bytes(pd.concat(nis, ignore_index=True)))
    calib = [c for c in calib if not c.empty]
    if calib:
        writer.write_bytes("calibration.csv", table_bytes(pd.concat(calib, ignore_index=True)))
    if loops:
        write_table(writer, "loops", pd.concat(loops, ignore_index=True))
    if paths:
        writer.write_bytes("paths.csv", table_bytes(pd.concat(paths, ignore_index=True)))
        writer.write_bytes("ellipses.csv", table_bytes(pd.concat(ellipses, ignore_index=True)))
    return {
        "steps": cfg.n_steps,
        "lost_threshold_m": cfg.lost_threshold,
        "conditions": list(mc.merged),
        "settle_s": period or 0.0,
    }


def _path_table(cond: str, t: Any, data: dict[str, Any], desired: Any, every: int) -> pd.DataFrame:
    tr, es = data["truth"][::every], data["estimate"][::every]
    return pd.DataFrame(
        {
            "condition": cond,
            "t": t[::every],
            "x": tr[:, 0],
            "y": tr[:, 1],
            "theta": tr[:, 2],
            "x_hat": es[:, 0],
            "y_hat": es[:, 1],
            "theta_hat": es[:, 2],
            "x_d": desired[::every, 0],
            "y_d": desired[::every, 1],
        }
    )


ELLIPSE_COLUMNS = ["condition", "t", "marking", "x", "y", "x_hat", "y_hat", "p_xx", "p_xy", "p_yy"]


def _ellipse_table(cond: str, data: dict[str, Any], dt: float) -> pd.DataFrame:
    """The estimate and its position covariance (m²) after every detection of one seed, with
    the true position at that step (for the 95 % ellipses of the path figures)."""
    rows = []
    for ev in data["events"]:
        k = round(ev["time"] / dt)
        cov = data["covariance"][k]
        rows.append(
            {
                "condition": cond,
                "t": ev["time"],
                "marking": ev["marking"],
                "x": data["truth"][k, 0],
                "y": data["truth"][k, 1],
                "x_hat": data["estimate"][k, 0],
                "y_hat": data["estimate"][k, 1],
                "p_xx": cov[0],
                "p_xy": cov[1],
                "p_yy": cov[3],
            }
        )
    return pd.DataFrame(rows, columns=ELLIPSE_COLUMNS)
