"""The current results a check compares with the reference: the schedules the scenarios were
simulated under, the e-puck scenarios' runs and the sweeps' runs (newest artifacts)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from ...artifacts import ArtifactStore
from ...errors import StageError
from ..context import StageContext
from ..engines import is_monte_carlo
from ..optimize import STAGE as OPTIMIZE
from ..optimize import read_schedule
from ..simulate import STAGE as SIMULATE
from ..simulate import read_simulation_table
from ..sweep import STAGE as SWEEP
from ..sweep import read_sweep_table
from .schedules import schedule_record
from .statistics import KEYS, METRICS, SWEEP_KEYS, as_stored

#: The columns of a runs table that are compared (after the key columns).
RUN_COLUMNS = ["seed", *METRICS, "lost"]


def newest_keys(store: ArtifactStore, stage: str) -> dict[str, str]:
    """Name → key of the newest ``stage`` artifact, for every name that has one, sorted."""
    return {n: k for n in store.names(stage) if (k := store.latest(stage, n)) is not None}


def current_schedules(ctx: StageContext) -> dict[str, dict[str, Any]]:
    """Scenario → :func:`schedule_record` of the schedule its results were simulated under:
    the optimize input of its newest simulate artifact, else its newest optimize artifact."""
    out: dict[str, dict[str, Any]] = {}
    for scen in ctx.store.names(OPTIMIZE, complete=False):
        key: str | None = None
        sim = ctx.store.latest(SIMULATE, scen)
        if sim is not None:
            key = ctx.store.manifest(SIMULATE, scen, sim)["inputs"].get(OPTIMIZE)
        if key is None or not ctx.store.exists(OPTIMIZE, scen, key):
            key = ctx.store.latest(OPTIMIZE, scen)
        if key is not None:
            out[scen] = schedule_record(read_schedule(ctx.store, scen, key))
    return out


def current_runs(ctx: StageContext) -> pd.DataFrame:
    """The runs of every e-puck scenario's newest simulate artifact (the columns compared)."""
    store = ctx.store
    frames = []
    for scen, key in newest_keys(store, SIMULATE).items():
        if not is_monte_carlo(store.manifest(SIMULATE, scen, key)["params"].get("engine")):
            continue
        runs = read_simulation_table(store, scen, key, "runs")
        if runs is None:  # every simulate artifact has its runs (the reader raises otherwise)
            raise StageError(f"{SIMULATE}/{scen}/{key}: no runs table")
        frames.append(runs[[*KEYS, *RUN_COLUMNS]])
    if not frames:
        raise StageError("no e-puck simulate artifacts to compare: run 'beamtrack reproduce'")
    return as_stored(pd.concat(frames, ignore_index=True))


def current_sweep_runs(ctx: StageContext) -> pd.DataFrame | None:
    """The runs of every sweep's newest artifact (None when there is none)."""
    frames = []
    for name, key in newest_keys(ctx.store, SWEEP).items():
        runs = read_sweep_table(ctx.store, name, key, "runs")
        runs.insert(0, "sweep", name)
        frames.append(runs[[*SWEEP_KEYS, *RUN_COLUMNS]])
    return as_stored(pd.concat(frames, ignore_index=True)) if frames else None
