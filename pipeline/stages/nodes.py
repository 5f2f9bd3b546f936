"""Every command that writes artifacts, as one table of :class:`~.graph.Node`-s: what each reads
(files, and the nodes whose artifacts it reads), what it writes, its jobs in ``reproduce`` and
how one job runs. The command line runs each of these commands through :func:`run_node`;
``reproduce`` (:mod:`.reproduce`) enumerates every node's jobs from the shipped files and runs
them in the order of what they read and write.

Adding a node is its two functions (``_NAME_jobs``, ``_run_NAME``) and one line in
:data:`NODES`, after the nodes it reads.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from . import names
from .context import StageContext, StageResult
from .defaults import DEFAULT_SEED, DEFAULT_TRIALS
from .graph import Job, Node, NodeRun, RunEnv, Shipped, node_order

if TYPE_CHECKING:
    from ..specs import Scenario

# The stages, and the readers of the files they take, are imported by the functions that run
# or enumerate them: a command loads only what it runs (``beamtrack simulate`` neither the
# report's figures nor the replay's readers).

#: The sweep executor's name for "in this process".
SERIAL = "serial"


def _every(stage: str, name: str) -> frozenset[str]:
    """The one resource ``STAGE/NAME``."""
    return frozenset({f"{stage}/{name}"})


def _chain(name: str, upto: str) -> frozenset[str]:
    """The resources the scenario chain up to ``upto`` writes for scenario ``name``."""
    return frozenset(f"{s}/{name}" for s in CHAIN[: CHAIN.index(upto) + 1])


def scenario_job(path: Path, scenario: Scenario) -> Job:
    """The job of a scenario file: build, optimize and simulate it. Its size is the simulated
    robot-seconds (duration × seeds × conditions)."""
    sim = scenario.simulation
    conditions = len(scenario.estimator.conditions) if scenario.estimator else 1
    size = sim.duration * max(sim.seeds, 1) * max(conditions, 1)
    kind = "planned" if scenario.optimize.method == "heuristic" else "scenario"
    writes = _chain(scenario.name, names.SIMULATE)
    return Job(kind, str(path), size, node=names.SIMULATE, writes=writes)


def replay_job(path: Path) -> Job:
    """The job of a dataset file: its log's length times its estimators (the searching
    estimators of kidnapped runs count ten times: a particle search is the costliest part)."""
    from ..io.dataset_file import load_dataset

    ds = load_dataset(path)
    weight = sum(10.0 if e.recovery is not None else 1.0 for e in ds.estimators)
    size = float(path.stat().st_size) * weight
    return Job(names.REPLAY, str(path), size, writes=_every(names.REPLAY, ds.name))


def _no_jobs(shipped: Shipped, before: Sequence[Job]) -> list[Job]:
    """Build and optimize have no jobs of their own: the scenario chain runs them."""
    return []


def _simulate_jobs(shipped: Shipped, before: Sequence[Job]) -> list[Job]:
    from ..io.scenario import list_scenarios, load_scenario

    return [scenario_job(f, load_scenario(f)) for f in list_scenarios(shipped.scenarios)]


def _sweep_jobs(shipped: Shipped, before: Sequence[Job]) -> list[Job]:
    from ..io.sweep_file import list_sweeps, load_sweep

    jobs = []
    for f in list_sweeps(shipped.scenarios):
        sw = load_sweep(f, shipped.scenarios)
        base = _chain(sw.base.name, names.OPTIMIZE)
        writes = base | {f"{names.SWEEP}/{sw.name}", f"{names.SWEEP_CHUNKS}/{sw.name}"}
        jobs.append(Job(names.SWEEP, str(f), 0.0, reads=base, writes=writes))
    return jobs


def _design_jobs(shipped: Shipped, before: Sequence[Job]) -> list[Job]:
    from ..io.design_file import load_design
    from ..io.names import list_toml
    from ..io.scenario import find_scenario, load_scenario

    jobs = []
    for f in list_toml(shipped.scenarios / "designs"):
        spec = load_design(f)
        name = load_scenario(find_scenario(spec.scenario, shipped.scenarios)).name
        base = _chain(name, names.OPTIMIZE)
        writes = base | {f"{names.DESIGN}/{name}", f"{names.DESIGN_SWEEP}/{name}"}
        jobs.append(Job(names.DESIGN, str(f), 0.0, reads=base, writes=writes))
    return jobs


def _replay_jobs(shipped: Shipped, before: Sequence[Job]) -> list[Job]:
    from ..io.dataset_file import DATASET_DIR, list_datasets

    return [replay_job(f) for f in list_datasets(shipped.scenarios / DATASET_DIR)]


def _claims_jobs(shipped: Shipped, before: Sequence[Job]) -> list[Job]:
    writes = _every(names.CLAIMS, names.CLAIMS_GROUP)
    return [Job(names.CLAIMS, "", 0.0, params={"trials": shipped.trials}, writes=writes)]


def _written(jobs: Sequence[Job], stage: str) -> list[str]:
    """The names of ``stage`` that ``jobs`` write, in their order."""
    names = [
        w.split("/", 1)[1] for j in jobs for w in sorted(j.writes) if w.startswith(stage + "/")
    ]
    return list(dict.fromkeys(names))


def _report_jobs(shipped: Shipped, before: Sequence[Job]) -> list[Job]:
    """One report over every scenario and sweep the jobs before it write."""
    params = {
        "names": sorted(_written(before, names.SIMULATE)),
        "sweeps": _written(before, names.SWEEP),
        "group": "all",
    }
    reads = frozenset(f"{s}/*" for s in REPORT_READS)
    return [Job(names.REPORT, "", 0.0, params=params, reads=reads)]


def _run_chain(upto: str) -> NodeRun:
    """Run a scenario file through the chain up to ``upto`` (``params``: ``seeds``, ``seed``)."""

    def run(ctx: StageContext, job: Job, env: RunEnv) -> list[StageResult]:
        from .runner import run_through

        seeds, seed = job.params.get("seeds"), job.params.get("seed")
        return run_through(ctx, Path(job.path), upto, seeds=seeds, seed=seed)

    return run


def _run_sweep(ctx: StageContext, job: Job, env: RunEnv) -> list[StageResult]:
    import dataclasses

    from ..io.sweep_file import load_sweep
    from ..sweeps.executors import ExecutorSpec
    from . import sweep

    sw = load_sweep(Path(job.path), env.scenarios)
    chunk = job.params.get("chunk")
    if chunk is not None:
        sw = dataclasses.replace(sw, chunk=chunk)
    executor = env.executor or ExecutorSpec(SERIAL, 1)
    return [sweep.run_sweep(ctx, sw, executor, env.pools)]


def _run_design(ctx: StageContext, job: Job, env: RunEnv) -> list[StageResult]:
    """A design file's K values (or, from the command line, ``params`` ``scenario_file`` and
    ``request``): on the executor unless it is ``serial``."""
    from ..io.design_file import load_design
    from ..io.scenario import find_scenario
    from . import design_sweep

    if "request" in job.params:
        scenario_file, request = Path(job.params["scenario_file"]), job.params["request"]
    else:
        spec = load_design(Path(job.path))
        scenario_file, request = find_scenario(spec.scenario, env.scenarios), spec.request
    executor = env.executor if env.executor and env.executor.kind != SERIAL else None
    results, over = design_sweep.design_over_markings(ctx, scenario_file, request, executor)
    return [*results, *([over] if over is not None else [])]


def _run_replay(ctx: StageContext, job: Job, env: RunEnv) -> list[StageResult]:
    from ..io.dataset_file import load_dataset
    from . import replay

    return [replay.run_replay(ctx, load_dataset(Path(job.path)))]


def _run_claims(ctx: StageContext, job: Job, env: RunEnv) -> list[StageResult]:
    from . import claims

    trials = job.params.get("trials", DEFAULT_TRIALS)
    seed = job.params.get("seed", DEFAULT_SEED)
    return [claims.run_claims(ctx, trials=trials, seed=seed)]


def _run_report(ctx: StageContext, job: Job, env: RunEnv) -> list[StageResult]:
    from . import report

    prm = job.params
    scenarios, group, sweeps = list(prm["names"]), prm.get("group", "all"), prm.get("sweeps")
    return [report.run_report(ctx, scenarios, group=group, sweeps=sweeps)]


#: The artifact kinds the report reads (the newest of each name).
REPORT_READS = (names.SIMULATE, names.SWEEP, names.CLAIMS, names.REPLAY, names.DESIGN_SWEEP)
#: The nodes whose artifacts the report reads (the design node writes the design sweeps).
REPORT_AFTER = (names.SIMULATE, names.SWEEP, names.CLAIMS, names.REPLAY, names.DESIGN)
#: The scenario chain's stages, in order.
CHAIN = (names.BUILD, names.OPTIMIZE, names.SIMULATE)
#: What the scenario stages read.
SCENARIO = ("scenario",)

#: Every command that writes artifacts, each after the nodes it reads (and writing their
#: artifacts too when they are missing: a simulation builds and optimizes first); ``reproduce``
#: enumerates the jobs in this order (which decides between jobs that write the same name).
NODES: dict[str, Node] = {
    n.name: n
    for n in (
        Node(names.BUILD, ("scenario build",), SCENARIO, (), CHAIN[:1], _no_jobs,
             _run_chain(names.BUILD)),
        Node(names.OPTIMIZE, ("optimize",), SCENARIO, CHAIN[:1], CHAIN[:2], _no_jobs,
             _run_chain(names.OPTIMIZE)),
        Node(names.SIMULATE, ("simulate",), SCENARIO, CHAIN[:2], CHAIN, _simulate_jobs,
             _run_chain(names.SIMULATE)),
        Node(names.SWEEP, ("sweep",), ("sweep", "scenario"), CHAIN[:2],
             (names.SWEEP_CHUNKS, names.SWEEP, *CHAIN[:2]), _sweep_jobs, _run_sweep, here=True),
        Node(names.DESIGN, ("design",), ("design", "scenario"), CHAIN[:2],
             (names.DESIGN, names.DESIGN_SWEEP, *CHAIN[:2]), _design_jobs, _run_design,
             here=True),
        Node(names.REPLAY, ("replay",), ("dataset",), (), (names.REPLAY,), _replay_jobs,
             _run_replay),
        Node(names.CLAIMS, ("claims",), (), (), (names.CLAIMS,), _claims_jobs,
             _run_claims),
        Node(names.REPORT, ("report",), (), REPORT_AFTER, (names.REPORT,),
             _report_jobs, _run_report, here=True),
    )
}  # fmt: skip


def run_node(ctx: StageContext, job: Job, env: RunEnv) -> list[StageResult]:
    """Run ``job`` with its node (what every command that writes artifacts calls)."""
    return NODES[job.node_name].run(ctx, job, env)


def enumerate_jobs(shipped: Shipped, nodes: dict[str, Node] | None = None) -> list[Job]:
    """Every node's jobs from the shipped files, node by node in the graph's order (each file is
    read, so that a bad one fails before anything runs)."""
    table = NODES if nodes is None else nodes
    jobs: list[Job] = []
    for name in node_order(table):
        jobs += table[name].jobs(shipped, jobs)
    return jobs
