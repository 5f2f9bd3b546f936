"""The sweep stage: the sec. V Monte Carlo over the points of a sweep file, chunk by chunk.

1. Each point's schedule comes from the build and optimize stages run on the point's planning
   fields (points that differ only in noise, sensor, estimator or beams share one schedule, the
   base scenario's).
2. The work is split into chunks of seeds (:mod:`pipeline.sweeps.chunks`); each chunk is stored
   as its own artifact under ``results/sweep-chunks/SWEEP/KEY/`` as soon as it finishes, so an
   interrupted sweep resumes with the missing chunks only.
3. The sweep artifact ``results/sweep/SWEEP/KEY/`` is assembled from the stored chunks:
   ``runs.csv`` (every point × condition × seed), ``summary`` (per point and condition, with
   95 % intervals), ``paired`` (per point and pair of conditions, the paired gain of the second
   over the first), ``points`` and figures.

Each chunk runs every condition of its point's ``[estimator] conditions`` through the Monte
Carlo driver of the simulate stage (:func:`pipeline.sim.montecarlo.run_monte_carlo`).

The sweep key depends on the points and their schedules, never on the executor, the number of
workers or the chunk size, and neither do the tables.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from typing import Any, NamedTuple

import matplotlib.pyplot as plt
import pandas as pd

from ..artifacts import ArtifactStore, artifact_key, canonical_json
from ..estimation.registry import ordered
from ..io.sweep_file import Sweep
from ..plots.sweep import sweep_figures
from ..robots.registry import engine_for, robot_model
from ..sim.epuck.config import EpuckConfig
from ..specs import Scenario
from ..sweeps.chunks import ChunkTask, chunk_ranges, run_chunk
from ..sweeps.executors import ExecutorSpec, Pools, run_tasks
from ..sweeps.summary import paired_summary, point_summary
from ..trajectories import SampledTrajectory
from . import names
from .build import read_desired_trajectory, run_build
from .context import StageContext, StageResult, claim, done
from .optimize import STAGE as OPTIMIZE
from .optimize import (
    ComputedSchedule,
    OptimizeJob,
    compute_job,
    given_schedule,
    optimize_job,
    planning_params,
    read_schedule,
    write_schedule,
)
from .tables import read_artifact_json, read_table, table_bytes, table_path, write_table

STAGE = names.SWEEP
CHUNKS = names.SWEEP_CHUNKS
SPEC_FILE = "sweep.json"
RUNS_FILE = "runs.csv"
#: The tables (file stems) of a sweep artifact.
SWEEP_TABLES = ("runs", "summary", "paired", "points")


def read_sweep_spec(store: ArtifactStore, name: str, key: str) -> dict[str, Any]:
    """The sweep file as run (``sweep.json``) of the sweep artifact ``key`` of sweep ``name``
    (OSError or ValueError when it cannot be read; :func:`.tables.read_artifact_json`)."""
    return read_artifact_json(store, STAGE, name, key, SPEC_FILE)


def read_sweep_table(store: ArtifactStore, name: str, key: str, table: str) -> pd.DataFrame:
    """The table ``table`` (a stem of :data:`SWEEP_TABLES`; every sweep artifact holds each)
    of the sweep artifact ``key`` of sweep ``name``.

    Raises
    ------
    ValueError
        When ``table`` is not a sweep table.
    """
    return read_table(table_path(store, STAGE, name, key, table, tables=SWEEP_TABLES))


def read_chunk_runs(store: ArtifactStore, name: str, key: str) -> pd.DataFrame:
    """The rows of the stored chunk ``key`` of sweep ``name``."""
    return read_table(store.directory(CHUNKS, name, key) / RUNS_FILE)


def planning_scenario(base: Scenario, point: Scenario) -> Scenario:
    """The point with every field the schedule does not depend on reset to the base's, so
    points that differ only there reuse the base scenario's build and optimize artifacts."""
    return dataclasses.replace(
        point,
        description=base.description,
        beams=base.beams,
        robot=base.robot,
        noise=base.noise,
        sensor=base.sensor,
        estimator=base.estimator,
        simulation=dataclasses.replace(
            point.simulation, seeds=base.simulation.seeds, seed=base.simulation.seed
        ),
    )


class PointKeys(NamedTuple):
    """The keys of a sweep point's build and optimize artifacts."""

    build: str
    optimize: str


def chunk_key(scenario: Scenario, optimize_key: str, *, start: int, stop: int) -> str:
    """Key of one chunk: the point's scenario (less its seed count), its schedule, the range,
    and the engine of its robot model."""
    params = scenario.to_dict()
    params["simulation"]["seeds"] = None  # a chunk does not depend on how many seeds follow it
    engine = engine_for(scenario).name
    return artifact_key(
        CHUNKS,
        {"optimize": optimize_key},
        {"engine": engine, "scenario": params, "start": start, "stop": stop},
    )


def _schedules(
    ctx: StageContext, sweep: Sweep, executor: ExecutorSpec, pools: Pools | None
) -> list[PointKeys]:
    """The build and optimize keys of every point.

    Each distinct schedule is computed once; those not stored yet are computed by the
    executor's workers, side by side (:func:`pipeline.stages.optimize.compute_job`), and
    written here as each arrives.
    """
    sub = StageContext(ctx.store, force=False, echo=ctx.echo, progress=ctx.progress)
    jobs: dict[bytes, OptimizeJob] = {}
    signature = []
    for p in sweep.points:
        plan = planning_scenario(sweep.base, p.scenario)
        sig = canonical_json(planning_params(plan, given_schedule(plan, str(sweep.base_path))))
        if sig not in jobs:
            jobs[sig] = optimize_job(sub, plan, run_build(sub, plan).key, str(sweep.base_path))
        signature.append(sig)
    missing = []
    for job in jobs.values():
        if ctx.store.exists(OPTIMIZE, job.scenario.name, job.key):
            with claim(sub, OPTIMIZE, job.scenario.name, job.inputs, job.params):
                pass  # marked as the latest, as the stage would
        else:
            missing.append(job)
    if missing:
        ctx.echo(f"sweep {sweep.name}: computing {len(missing)} schedules ({_where(executor)})")

    def store_schedule(job: OptimizeJob, computed: ComputedSchedule) -> None:
        with claim(sub, OPTIMIZE, job.scenario.name, job.inputs, job.params) as (_, found):
            if found is None:  # unless another process wrote it meanwhile
                write_schedule(sub, job, computed)

    run_tasks(missing, compute_job, executor, store_schedule, lambda j: j.describe(), pools)
    return [PointKeys(jobs[sig].build_key, jobs[sig].key) for sig in signature]


def _where(executor: ExecutorSpec) -> str:
    """The executor as messages name it."""
    if executor.scheduler:
        return f"dask at {executor.scheduler}"
    return executor.kind if executor.kind == "serial" else f"{executor.kind}, {executor.workers}"


def run_sweep(
    ctx: StageContext, sweep: Sweep, executor: ExecutorSpec, pools: Pools | None = None
) -> StageResult:
    """Run (or resume) ``sweep`` and write its artifact (skipped when it exists); local worker
    processes come from ``pools`` when given (see :class:`pipeline.sweeps.executors.Pools`)."""
    keys = _schedules(ctx, sweep, executor, pools)
    params: dict[str, Any] = {
        "engine": engine_for(sweep.base).name,
        "sweep": sweep.to_dict(),
        "scenarios": [p.scenario.to_dict() for p in sweep.points],
    }
    inputs = {f"optimize/point{p.index}": keys[p.index].optimize for p in sweep.points}
    with claim(ctx, STAGE, sweep.name, inputs, params) as (key, found):
        return found or _sweep(ctx, sweep, executor, keys, key, inputs, params, pools)


def _tasks(ctx: StageContext, sweep: Sweep, keys: list[PointKeys]) -> list[ChunkTask]:
    tasks = []
    loaded: dict[PointKeys, tuple[dict[str, Any], SampledTrajectory]] = {}
    for p in sweep.points:
        build_key, opt_key = keys[p.index]
        if keys[p.index] not in loaded:  # points sharing a schedule read it once
            loaded[keys[p.index]] = (
                read_schedule(ctx.store, sweep.base.name, opt_key),
                read_desired_trajectory(ctx.store, sweep.base.name, build_key),
            )
        schedule, desired = loaded[keys[p.index]]
        for a, b in chunk_ranges(p.scenario.simulation.seeds, chunk=sweep.chunk):
            tasks.append(
                ChunkTask(
                    p.index,
                    a,
                    b,
                    p.scenario,
                    tuple(schedule["sequence"]),
                    tuple(schedule["times"]),
                    desired.t,
                    desired.x,
                    chunk_key(p.scenario, opt_key, start=a, stop=b),
                    _configure(p.scenario),
                )
            )
    return tasks


def _configure(
    scenario: Scenario,
) -> Callable[[Scenario, list[str], list[float], SampledTrajectory], EpuckConfig]:
    """The Monte Carlo configuration of the scenario's robot model (its engine's ``config``;
    sweep files only take models that have one, :attr:`~pipeline.robots.registry.RobotModel.
    sweepable`)."""
    config = robot_model(scenario).engine.config
    if config is None:
        raise ValueError(f"{scenario.name}: robot model {scenario.robot.model!r} has no sweeps")
    return config


def _sweep(
    ctx: StageContext,
    sweep: Sweep,
    executor: ExecutorSpec,
    keys: list[PointKeys],
    key: str,
    inputs: dict[str, str],
    params: dict[str, Any],
    pools: Pools | None,
) -> StageResult:
    store = ctx.store
    tasks = _tasks(ctx, sweep, keys)
    stored = {t.key for t in tasks if not ctx.force and store.exists(CHUNKS, sweep.name, t.key)}
    missing = [t for t in tasks if t.key not in stored]
    where = _where(executor)
    ctx.echo(
        f"sweep {sweep.name}: {len(sweep.points)} points, {len(tasks)} chunks "
        f"({len(stored)} stored), computing {len(missing)} ({where})"
    )
    completed = len(stored)
    ctx.report_progress(f"sweep {sweep.name}", completed, len(tasks))

    def store_chunk(task: ChunkTask, rows: pd.DataFrame) -> None:
        nonlocal completed
        chunk_params = {"point": task.point, "start": task.start, "stop": task.stop}
        with store.open(CHUNKS, sweep.name, task.key) as w:
            w.write_bytes(RUNS_FILE, table_bytes(rows))
            store.commit(
                w,
                params=chunk_params,
                inputs={"optimize": keys[task.point].optimize},
                seed=task.scenario.simulation.seed,
            )
        completed += 1
        ctx.report_progress(f"sweep {sweep.name}", completed, len(tasks))

    run_tasks(missing, run_chunk, executor, store_chunk, lambda t: t.describe(sweep.name), pools)
    runs = assemble_runs(ctx, sweep, tasks)
    roots = {p.index: p.scenario.simulation.seed for p in sweep.points}
    points = points_table(sweep)
    summary = _with_values(point_summary(runs, roots), points, sweep)
    paired = _with_values(paired_summary(runs, roots), points, sweep)
    with store.open(STAGE, sweep.name, key) as w:
        w.write_bytes(RUNS_FILE, table_bytes(_with_values(runs, points, sweep)))
        write_table(w, "summary", summary)
        write_table(w, "paired", paired)
        write_table(w, "points", points)
        w.write_json(SPEC_FILE, params["sweep"])
        for fname, fig in sweep_figures(sweep.name, summary, list(sweep.axes), paired).items():
            w.write_figure(f"figures/{fname}", fig)
            plt.close(fig)
        path = store.commit(
            w,
            params=params,
            inputs=inputs,
            seed=sweep.base.simulation.seed,
            extra={"chunks": len(tasks), "chunk_size": sweep.chunk},
        )
    return done(ctx, STAGE, sweep.name, key, path)


def assemble_runs(ctx: StageContext, sweep: Sweep, tasks: list[ChunkTask]) -> pd.DataFrame:
    """Every stored chunk's rows, ordered by point, condition (as in sec. V) and seed."""
    frames = [read_chunk_runs(ctx.store, sweep.name, t.key) for t in tasks]
    runs = pd.concat(frames, ignore_index=True)
    order = ordered(list(runs["condition"].unique()))
    runs["_c"] = runs["condition"].map({c: i for i, c in enumerate(order)})
    runs = runs.sort_values(["point", "_c", "seed"], kind="stable").drop(columns="_c")
    return runs.reset_index(drop=True)


def points_table(sweep: Sweep) -> pd.DataFrame:
    """One row per point: index, label, axis values and the overrides (JSON)."""
    rows = []
    for p in sweep.points:
        row: dict[str, Any] = {"point": p.index, "label": p.label}
        row.update(p.values)
        row["overrides"] = json.dumps(p.overrides, sort_keys=True)
        rows.append(row)
    return pd.DataFrame(rows)


def _with_values(df: pd.DataFrame, points: pd.DataFrame, sweep: Sweep) -> pd.DataFrame:
    """``df`` with the axis values of its point inserted after the ``point`` column."""
    cols = ["point", *sweep.axes]
    merged = df.merge(points[cols], on="point", how="left", sort=False)
    order = ["point", *sweep.axes, *[c for c in df.columns if c != "point"]]
    return merged[order]
