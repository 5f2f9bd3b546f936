"""The simulate stage for e-puck scenarios (sec. V): Monte Carlo over seeds, both conditions.

Writes ``runs`` (one row per condition and seed), ``summary`` (percentiles, fraction lost,
paired differences with bootstrap intervals), ``bands.csv`` (estimate error over time),
``loops.csv`` (error per loop, for circular x_d), ``paths.csv`` (seed 0 of each condition:
truth, estimate, x_d) and ``logs/CONDITION-seedN.mcap`` for the first few seeds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from ..io.mcap_log import world_scene, write_run_log
from ..io.scenario import Scenario
from ..sim.epuck_config import CONDITIONS
from ..sim.epuck_engine import run_epuck
from ..sim.epuck_metrics import error_bands, error_per_loop, run_table, summary_table
from ..sim.epuck_setup import epuck_config
from ..trajectories import SampledReference
from .tables import table_bytes, write_table

ENGINE = "epuck-batched"
CHUNK = 250  # seeds per batch (bounds memory; results do not depend on it)


def loop_period(scenario: Scenario) -> float | None:
    """The period (s) of a circular x_d, else None."""
    tr = scenario.trajectory
    if tr.kind == "circle":
        return 2.0 * math.pi * tr.radius / tr.speed
    if tr.kind == "lemniscate":
        return tr.period
    return None


def simulate_epuck(
    scenario: Scenario,
    schedule: dict[str, Any],
    reference: SampledReference,
    seeds: int,
    root: int,
    log_seeds: int,
    writer: Any,
) -> dict[str, Any]:
    """Run both conditions for ``seeds`` seeds and write the tables and logs into ``writer``."""
    cfg = epuck_config(scenario, schedule["sequence"], schedule["times"], reference)
    children = np.random.SeedSequence(root).spawn(seeds + 1)
    trial_seeds, stats_seed = children[:seeds], children[seeds]
    tables, bands, loops, paths = [], [], [], []
    period = loop_period(scenario)
    names = [b.name for b in scenario.beams]
    scene = world_scene(
        cfg.markings.lines,
        names,
        cfg.width,
        cfg.landmarks,
        [lm.name for lm in scenario.landmarks],
        2.0,
    )
    every = max(1, round(0.1 / cfg.dt))
    for cond in CONDITIONS:
        runs = []
        for start in range(0, seeds, CHUNK):
            chunk = trial_seeds[start : start + CHUNK]
            record = tuple(i for i in range(len(chunk)) if start + i < log_seeds)
            run = run_epuck(cfg, chunk, cond, record)
            runs.append(run)
            tables.append(
                run_table(
                    run, scenario.name, np.arange(start, start + len(chunk)), cfg.lost_threshold
                )
            )
            for i, data in run.recorded.items():
                seed_id = start + i
                writer.write_bytes(
                    f"logs/{cond}-seed{seed_id}.mcap",
                    write_run_log(
                        run.t,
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
                    tr, es = data["truth"][::every], data["estimate"][::every]
                    paths.append(
                        pd.DataFrame(
                            {
                                "condition": cond,
                                "t": run.t[::every],
                                "x": tr[:, 0],
                                "y": tr[:, 1],
                                "theta": tr[:, 2],
                                "x_hat": es[:, 0],
                                "y_hat": es[:, 1],
                                "theta_hat": es[:, 2],
                                "x_d": cfg.desired[::every, 0],
                                "y_d": cfg.desired[::every, 1],
                            }
                        )
                    )
        merged = runs[0] if len(runs) == 1 else _concat(runs)
        bands.append(error_bands(merged))
        if period is not None:
            loops.append(error_per_loop(merged, period))
    runs_df = pd.concat(tables, ignore_index=True)
    summary = summary_table(runs_df, np.random.default_rng(stats_seed))
    write_table(writer, "runs", runs_df)
    write_table(writer, "summary", summary)
    writer.write_bytes("bands.csv", table_bytes(pd.concat(bands, ignore_index=True)))
    if loops:
        writer.write_bytes("loops.csv", table_bytes(pd.concat(loops, ignore_index=True)))
    writer.write_bytes("paths.csv", table_bytes(pd.concat(paths, ignore_index=True)))
    return {"steps": cfg.n_steps, "lost_threshold_m": cfg.lost_threshold}


def _concat(runs: list[Any]) -> Any:
    """Join runs of one condition over seed chunks (arrays stacked along seeds)."""
    first = runs[0]
    out = type(first)(
        first.condition,
        first.t,
        np.concatenate([r.position_error for r in runs]),
        np.concatenate([r.heading_error for r in runs]),
        np.concatenate([r.tracking_error for r in runs]),
        np.concatenate([r.detected for r in runs]),
        np.concatenate([r.missed for r in runs]),
        np.concatenate([r.false_detections for r in runs]),
        np.concatenate([r.misassociated for r in runs]),
        np.concatenate([r.rejected for r in runs]),
    )
    return out
