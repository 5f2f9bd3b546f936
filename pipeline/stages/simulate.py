"""Stage 3, simulate: run the scenario's schedule and record what happened.

The engine is the one the scenario's robot model names (:mod:`pipeline.stages.engines`):
unicycle scenarios run the noiseless unicycle engine (:mod:`pipeline.stages.unicycle`: one
deterministic run; ``runs.csv``, ``trajectory.csv``, ``crossings.csv``), e-puck scenarios the
sec. V Monte Carlo (:mod:`pipeline.stages.epuck`: every condition of ``[estimator]
conditions`` on the same seeds, the driver the sweeps use too).
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from ..artifacts import ArtifactStore
from ..robots.registry import engine_for
from ..specs import Scenario
from . import names
from .build import STAGE as BUILD
from .build import read_desired_trajectory
from .context import StageContext, StageResult, claim, done
from .engines import ENGINES, EngineRun
from .graph import StageStep, StepCall
from .optimize import STAGE as OPTIMIZE
from .optimize import read_schedule
from .tables import read_optional_table, read_table, table_path

STAGE = names.SIMULATE

#: The tables (file stems) a simulate artifact may hold: ``runs`` always; ``trajectory`` and
#: ``crossings`` from the unicycle engine; the others from the e-puck engine (``loops`` for a
#: periodic x_d, ``calibration`` for estimators that estimate ratios).
SIMULATE_TABLES: tuple[str, ...] = (
    "runs",
    "trajectory",
    "crossings",
    "summary",
    "consistency",
    "bands",
    "nees",
    "nis",
    "calibration",
    "loops",
    "paths",
    "ellipses",
)


def read_simulation_table(
    store: ArtifactStore, scenario: str, key: str, table: str
) -> pd.DataFrame | None:
    """The table ``table`` (a stem of :data:`SIMULATE_TABLES`) of the simulate artifact ``key``
    of ``scenario``; None when this artifact has none (another engine's table).

    Raises
    ------
    ValueError
        When ``table`` is not a simulate table.
    StageError
        When ``runs``, which every simulate artifact holds, cannot be read.
    """
    path = table_path(store, STAGE, scenario, key, table, tables=SIMULATE_TABLES)
    return read_table(path) if table == "runs" else read_optional_table(path)


def run_simulate(
    ctx: StageContext,
    scenario: Scenario,
    build_key: str,
    optimize_key: str,
    *,
    seeds: int | None = None,
    seed: int | None = None,
    log_seeds: int = 3,
    threads: int | None = None,
) -> StageResult:
    """Simulate ``seeds`` runs (default: the scenario's) from root ``seed`` with the engine of
    the scenario's robot model (skipped when the artifact exists).

    A Monte Carlo engine (the e-puck's) runs every condition on ``threads`` threads (default:
    :func:`pipeline.sim.threads.threads`; not a parameter of the artifact, which is the same
    whatever the count) and writes MCAP logs of the first ``log_seeds`` seeds; the unicycle
    engine runs once.
    """
    n_seeds = scenario.simulation.seeds if seeds is None else seeds
    root = scenario.simulation.seed if seed is None else seed
    engine = engine_for(scenario)
    params: dict[str, Any] = {"engine": engine.name, "seeds": n_seeds, "seed": root}
    if engine.monte_carlo:
        params["log_seeds"] = min(log_seeds, n_seeds)
    inputs = {BUILD: build_key, OPTIMIZE: optimize_key}
    with claim(ctx, STAGE, scenario.name, inputs, params) as (key, found):
        return found or _simulate(ctx, scenario, inputs, key, params, threads)


def _step(call: StepCall) -> StageResult:
    build_key, optimize_key = call.upstream[BUILD].key, call.upstream[OPTIMIZE].key
    options = call.options
    return run_simulate(
        call.ctx, call.scenario, build_key, optimize_key, seeds=options.seeds, seed=options.seed
    )


#: The simulate stage reads the build stage's x_d and the optimize stage's schedule.
STEP = StageStep(STAGE, (BUILD, OPTIMIZE), _step)


def _simulate(
    ctx: StageContext,
    scenario: Scenario,
    inputs: dict[str, str],
    key: str,
    params: dict[str, Any],
    threads: int | None = None,
) -> StageResult:
    run = EngineRun(
        scenario,
        read_schedule(ctx.store, scenario.name, inputs[OPTIMIZE]),
        read_desired_trajectory(ctx.store, scenario.name, inputs[BUILD]),
        params["seeds"],
        params["seed"],
        params.get("log_seeds", 0),
        threads,
    )
    with ctx.store.open(STAGE, scenario.name, key) as w:
        info = ENGINES[params["engine"]].simulate(run, w)
        path = ctx.store.commit(
            w,
            params=params,
            inputs=inputs,
            seed=run.root,
            extra=None if info is None else {"engine_info": info},
        )
    return done(ctx, STAGE, scenario.name, key, path)
