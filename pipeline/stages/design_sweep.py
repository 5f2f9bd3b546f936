"""A design over several K (``--markings 1-6``): one ``design`` artifact per K (:mod:`.design`)
on the sweep executors, then a ``design-sweep`` artifact: ``markings.csv`` (per K, filter
designed for and filter run, the designed layout's Monte Carlo RMS), the K needed for each
goal, and ``figures/markings.png``; ``design/NAME/latest`` is then the largest K's design
(:func:`mark_latest_in_order`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from ..artifacts import ArtifactStore
from ..design.request import DesignRequest
from ..io.scenario import load_scenario
from . import names
from .context import StageContext, StageResult, claim, done
from .design import STAGE, _configure, design_scenario
from .optimize import STAGE as OPTIMIZE
from .runner import run_through
from .tables import table_bytes

SWEEP_STAGE = names.DESIGN_SWEEP


def markings_table(store: ArtifactStore, results: Sequence[StageResult]) -> pd.DataFrame:
    """Per design artifact, filter designed for and validation filter: K and the designed
    layout's Monte Carlo RMS, largest error and fraction within the lost threshold (with
    intervals)."""
    rows = []
    for res in results:
        layouts = pd.read_csv(res.path / "layouts.csv", dtype={"designed_for": str})
        layouts["designed_for"] = layouts["designed_for"].fillna("")
        summary = pd.read_json(res.path / "design.json", typ="series")
        d = layouts[layouts["designed_for"] != ""].copy()
        d.insert(0, "scenario", res.scenario)
        d.insert(1, "markings", int(summary["markings"]))
        rows.append(d)
    return pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()


def needed_markings(table: pd.DataFrame, goals: Sequence[float]) -> pd.DataFrame:
    """Per scenario, filter designed for, validation filter and goal, the smallest K whose
    designed layout's Monte Carlo mean RMS (its interval's upper end, so the goal holds at
    95 %) is within the goal (NaN: no K of the sweep reaches it)."""
    rows = []
    groups = table.groupby(["scenario", "designed_for", "condition"], sort=False)
    for (scen, made_for, cond), g in groups:
        g = g.sort_values("markings")
        for goal in goals:
            ok = g[g["estimate_rms_high_m"] <= goal]
            rows.append(
                {
                    "scenario": scen,
                    "designed_for": made_for,
                    "condition": cond,
                    "goal_m": goal,
                    "markings_needed": int(ok["markings"].iloc[0]) if len(ok) else math.nan,
                }
            )
    return pd.DataFrame(rows)


def write_sweep(
    ctx: StageContext, scenario: str, results: Sequence[StageResult], req: DesignRequest
) -> StageResult:
    """The ``design-sweep`` artifact over ``results`` (one design artifact per K)."""
    from ..plots.design import markings_figure

    inputs = {f"{STAGE}-{i}": r.key for i, r in enumerate(results)}
    params = {"goals_m": list(req.goals_m), "markings": list(req.markings)}
    with claim(ctx, SWEEP_STAGE, scenario, inputs, params) as (key, found):
        if found is not None:
            return found
        table = markings_table(ctx.store, results)
        needed = needed_markings(table, req.goals_m)
        with ctx.store.open(SWEEP_STAGE, scenario, key) as w:
            w.write_bytes("markings.csv", table_bytes(table))
            w.write_bytes("needed.csv", table_bytes(needed))
            w.write_figure("figures/markings.png", markings_figure(table, req.goals_m))
            path = ctx.store.commit(w, params=params, inputs=inputs, seed=req.validation.seed)
        return done(ctx, SWEEP_STAGE, scenario, key, path)


@dataclass(frozen=True)
class DesignTask:
    """One K of a design, runnable in another process: the results directory, the scenario
    file, the request for that K, and the command line recorded in its manifest."""

    results: Path
    scenario_file: Path
    request: DesignRequest
    argv: tuple[str, ...] = ()

    def describe(self) -> str:
        """How the executors name the task in messages."""
        return f"design {self.scenario_file.stem} K={self.request.markings[0]}"


def run_design_task(task: DesignTask) -> StageResult:
    """Run one :class:`DesignTask` (the function the executors call)."""
    ctx = StageContext(ArtifactStore(task.results, list(task.argv)))
    return design_scenario(ctx, task.scenario_file, task.request)[0]


def design_over_markings(
    ctx: StageContext, path: Path, req: DesignRequest, executor: Any = None
) -> tuple[list[StageResult], StageResult | None]:
    """Design every K of ``req`` for the scenario at ``path``: the build and optimize stages
    here, then one task per K on ``executor`` (an
    :class:`~pipeline.sweeps.executors.ExecutorSpec`; None: in this process with progress
    bars). With more than one K, also the ``design-sweep`` artifact."""
    from ..sweeps.executors import run_tasks

    scenario = load_scenario(path)
    _configure(scenario, str(path))
    run_through(ctx, path, OPTIMIZE)
    results: dict[int, StageResult] = {}
    if executor is None or len(req.markings) == 1:
        for k in req.markings:
            results[k] = design_scenario(ctx, path, req.one(k))[0]
    else:
        tasks = [
            DesignTask(ctx.store.root, path, req.one(k), tuple(ctx.store.argv))
            for k in req.markings
        ]

        def deliver(task: DesignTask, result: StageResult) -> None:
            results[task.request.markings[0]] = result
            ctx.echo(f"{task.describe()}: {result.path}")

        run_tasks(tasks, run_design_task, executor, deliver, describe=DesignTask.describe)
    ordered = [results[k] for k in req.markings]
    mark_latest_in_order(ctx.store, scenario.name, results)
    sweep = write_sweep(ctx, scenario.name, ordered, req) if len(ordered) > 1 else None
    return ordered, sweep


def mark_latest_in_order(
    store: ArtifactStore, scenario: str, results: dict[int, StageResult]
) -> None:
    """Point ``design/SCENARIO/latest`` at the design of the largest K of ``results`` (K →
    its design), once all are done: each artifact's commit marks itself latest, so K values
    run in parallel would otherwise leave it at whichever finished last. The designs are
    marked in increasing K; the last one marked is the one kept."""
    for k in sorted(results):
        store.mark_latest(STAGE, scenario, results[k].key)
