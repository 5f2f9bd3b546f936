"""Everything ``make reproduce`` computes, scheduled on a few worker processes.

The work falls in three phases, each waiting for the one before:

1. independent jobs, side by side: every scenario through build, optimize and simulate
   (:func:`pipeline.stages.runner.run_through`), every real-data replay and the sec. III
   checks; the longest start first (:func:`ordered_jobs`), so that the workers end together;
2. the sweeps, chunk by chunk, on the same worker processes (they need the base scenarios'
   schedules of phase 1), then the layout designs of the design files, one K per task
   (:func:`pipeline.stages.design.design_over_markings`);
3. the report over everything.

Every job writes its own artifacts through the store (which the workers share), so the
results do not depend on the number of workers or the order jobs finish in.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from ..artifacts import ArtifactStore
from ..design.request import DesignRequest
from ..io.scenario import load_scenario
from ..io.sweep_file import Sweep
from ..replay.dataset import load_dataset
from ..specs import Scenario
from ..sweeps.executors import ExecutorSpec, Pools
from .context import StageContext, StageResult
from .design import design_over_markings
from .filtering import run_filtering
from .replay import run_replay
from .report import run_report
from .runner import run_through
from .sweep import run_sweep

#: Job kinds, in the order :func:`ordered_jobs` starts them (within a kind, longest first).
KINDS = ("planned", "replay", "scenario", "filtering")


@dataclass(frozen=True)
class Job:
    """One independent job of phase 1 (picklable, for the worker processes).

    Attributes
    ----------
    kind
        ``planned``: a scenario whose schedule the sec. IV-C heuristic builds (the longest
        jobs); ``scenario``: any other scenario; ``replay``: a dataset file; ``filtering``:
        the sec. III checks.
    path
        The scenario or dataset file ("" for the checks).
    size
        What orders jobs of one kind, longest first: simulated robot-seconds (duration ×
        seeds × conditions) for scenarios, recorded seconds × estimators for replays.
    """

    kind: str
    path: str
    size: float

    def describe(self) -> str:
        """``KIND NAME`` for progress and messages."""
        return f"{self.kind} {Path(self.path).stem}" if self.path else self.kind


def scenario_job(path: Path, scenario: Scenario) -> Job:
    """The job of a scenario file."""
    sim = scenario.simulation
    conditions = len(scenario.estimator.conditions) if scenario.estimator else 1
    size = sim.duration * max(sim.seeds, 1) * max(conditions, 1)
    kind = "planned" if scenario.optimize.method == "heuristic" else "scenario"
    return Job(kind, str(path), size)


def replay_job(path: Path) -> Job:
    """The job of a dataset file: its log's length times its estimators (the searching
    estimators of kidnapped runs count ten times: a particle search is the costliest part)."""
    ds = load_dataset(path)
    weight = sum(10.0 if e.recovery is not None else 1.0 for e in ds.estimators)
    return Job("replay", str(path), float(path.stat().st_size) * weight)


def ordered_jobs(jobs: Sequence[Job]) -> list[Job]:
    """``jobs`` in the order they start: by :data:`KINDS`, then largest first."""
    return sorted(jobs, key=lambda j: (KINDS.index(j.kind), -j.size, j.path))


def run_job(job: Job, *, results: str, argv: list[str], force: bool, trials: int) -> str:
    """Worker: run one job against the store at ``results`` (messages go to stderr); returns
    its description."""
    _run_here(StageContext(ArtifactStore(Path(results), argv), force=force), job, trials)
    return job.describe()


def reproduce_all(
    ctx: StageContext,
    jobs: Sequence[Job],
    sweeps: Sequence[Sweep],
    names: list[str],
    *,
    workers: int,
    trials: int,
    on_job: Callable[[int, int], None] | None = None,
    designs: Sequence[tuple[Path, DesignRequest]] = (),
) -> StageResult:
    """Run the three phases (module docstring) on ``workers`` processes (1: in this process)
    and return the report; ``names`` are the scenarios the report covers, ``on_job(done,
    total)`` follows phase 1, ``designs`` are the design files' scenario files and requests."""
    order = ordered_jobs(jobs)
    spec = ExecutorSpec("processes" if workers > 1 else "serial", workers)
    with Pools() as pools:
        if workers == 1:
            for i, job in enumerate(order, start=1):
                _run_here(ctx, job, trials)
                if on_job is not None:
                    on_job(i, len(order))
        else:
            _run_pooled(ctx, order, pools, workers, trials, on_job)
        for sw in sweeps:
            run_sweep(ctx, sw, spec, pools)
        for scenario_file, request in designs:
            design_over_markings(ctx, scenario_file, request, spec if workers > 1 else None)
    return run_report(ctx, sorted(names), group="all", sweeps=[sw.name for sw in sweeps])


def _run_here(ctx: StageContext, job: Job, trials: int) -> None:
    """Run ``job`` in this process."""
    if job.kind in ("planned", "scenario"):
        run_through(ctx, Path(job.path), "simulate")
    elif job.kind == "replay":
        run_replay(ctx, load_dataset(job.path))
    else:
        run_filtering(ctx, trials=trials)


def _run_pooled(
    ctx: StageContext,
    order: list[Job],
    pools: Pools,
    workers: int,
    trials: int,
    on_job: Callable[[int, int], None] | None,
) -> None:
    """Phase 1 on the pool, at most ``workers`` jobs in flight (so the order holds); the first
    failure is raised once the jobs in flight have ended."""
    pool = pools.get(workers)
    pending = order[::-1]
    running: set[Future[str]] = set()
    finished = 0
    failure: BaseException | None = None
    results, argv = str(ctx.store.root), ctx.store.argv
    while (pending and failure is None) or running:
        while pending and failure is None and len(running) < workers:
            job = pending.pop()
            running.add(
                pool.submit(
                    run_job, job, results=results, argv=argv, force=ctx.force, trials=trials
                )
            )
        done, running = wait(running, return_when=FIRST_COMPLETED)
        for fut in done:
            exc = fut.exception()
            if exc is not None:
                failure = failure or exc
                continue
            finished += 1
            if on_job is not None:
                on_job(finished, len(order))
    if failure is not None:
        raise failure


class ScenarioJobs(NamedTuple):
    """The jobs of scenario files and the scenarios' names (in the files' order)."""

    jobs: list[Job]
    names: list[str]


def scenario_jobs(files: Sequence[Path]) -> ScenarioJobs:
    """The jobs of scenario files and the scenarios' names."""
    jobs, names = [], []
    for f in files:
        sc = load_scenario(f)
        jobs.append(scenario_job(f, sc))
        names.append(sc.name)
    return ScenarioJobs(jobs, names)
