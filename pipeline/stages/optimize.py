"""Stage 2, optimize: the switching schedule of a scenario (paper sec. IV).

``optimize.method`` says how: ``given`` evaluates the ``[schedule]`` as written; ``times``
optimizes its switching times with the trust-region Newton method and exact derivatives
(sec. IV-B); ``heuristic`` builds the mode sequence with the sec. IV-C heuristic, window by window.
With ``optimize.bound`` the relaxed lower bound on J, its accuracy and the schedule's gap to it
are computed too, and with ``optimize.rounding`` the heuristic's schedule is compared with the
one rounded from the relaxed optimum (``route`` says which was kept, ``route_costs`` both J).
Writes ``schedule.json`` (sequence, times, costs, iterations, history, tracking error, bound) and
``initial.csv`` / ``final.csv`` (the initial and final schedules simulated on the grid:
t, x, y, mode). The files depend on the inputs alone; the planning time is the manifest's
``planning_time_s``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..artifacts import ArtifactStore, artifact_key
from ..errors import InputError
from ..jsonable import jsonable
from ..planning import plan_schedule, simulate_plan
from ..specs import Scenario, ScheduleSpec
from ..trajectories import SampledTrajectory
from . import names
from .build import STAGE as BUILD
from .build import desired_inputs, read_desired_trajectory
from .context import StageContext, StageResult, claim, done
from .graph import StageStep, StepCall
from .tables import read_artifact_json, read_optional_table, read_table, table_bytes, table_path

STAGE = names.OPTIMIZE
SCHEDULE_FILE = "schedule.json"
#: The path tables: ``final`` always, ``initial`` when there is an initial schedule to draw.
PATH_TABLES = ("initial", "final")


def given_schedule(scenario: Scenario, source: str) -> ScheduleSpec | None:
    """The schedule written in the scenario, or the generating sequence of ``primitives``."""
    if scenario.schedule is not None:
        return scenario.schedule
    if scenario.trajectory.kind == "primitives":
        return ScheduleSpec(scenario.trajectory.sequence, scenario.trajectory.times)
    if scenario.optimize.method in ("given", "times"):
        raise InputError(
            source,
            "schedule",
            "missing: this trajectory kind needs a [schedule] "
            "table (sequence of landmark names and interior switching times)",
        )
    return None


def read_schedule(store: ArtifactStore, scenario: str, key: str) -> dict[str, Any]:
    """The ``schedule.json`` of the optimize artifact ``key`` of ``scenario`` (sequence, times,
    costs, … ; see the module docstring). OSError or ValueError when it cannot be read
    (:func:`.tables.read_artifact_json`)."""
    return read_artifact_json(store, STAGE, scenario, key, SCHEDULE_FILE)


def read_path_table(
    store: ArtifactStore, scenario: str, key: str, which: str
) -> pd.DataFrame | None:
    """The ``which`` (``initial`` or ``final``) schedule simulated on the grid (t, x, y, mode)
    of the optimize artifact ``key``; None for an ``initial`` table that was not written.

    Raises
    ------
    ValueError
        When ``which`` is neither ``initial`` nor ``final``.
    """
    path = table_path(store, STAGE, scenario, key, which, tables=PATH_TABLES)
    return read_optional_table(path) if which == "initial" else read_table(path)


def _path_table(traj: Any, sequence: list[str]) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "t": traj.t,
            "x": traj.x[:, 0],
            "y": traj.x[:, 1],
            "mode": [sequence[i] for i in traj.mode],
        }
    )


#: The scenario fields a schedule depends on. Noise, sensor, estimator, robot hardware and beams
#: do not enter sec. IV's planning, so scenarios differing only there share one schedule.
PLANNING_FIELDS = ("landmarks", "control", "trajectory", "initial", "schedule", "optimize")


def planning_params(scenario: Scenario, schedule: ScheduleSpec | None) -> dict[str, Any]:
    """The optimize stage's parameters: what the schedule of ``scenario`` depends on."""
    full = scenario.to_dict()
    params: dict[str, Any] = {name: full[name] for name in PLANNING_FIELDS}
    params["simulation"] = {
        "dt": scenario.simulation.dt,
        "duration": scenario.simulation.duration,
    }
    params["method"] = scenario.optimize.method
    params["schedule"] = (
        None
        if schedule is None
        else {"sequence": list(schedule.sequence), "times": list(schedule.times)}
    )
    return params


@dataclass(frozen=True)
class OptimizeJob:
    """One schedule to compute: everything its artifact key and its computation need
    (picklable, so that executor workers can compute it, :func:`compute_job`).

    Attributes
    ----------
    scenario
        The scenario whose schedule it is.
    schedule
        The schedule written in it (:func:`given_schedule`), or None.
    build_key
        The build artifact holding its x_d.
    key, inputs, params
        The optimize artifact's key and what it is computed from.
    desired_t, desired_x
        x_d as the build stage sampled it (s; x, y, θ, v, ω).
    """

    scenario: Scenario
    schedule: ScheduleSpec | None
    build_key: str
    key: str
    inputs: dict[str, str]
    params: dict[str, Any]
    desired_t: NDArray[np.float64]
    desired_x: NDArray[np.float64]

    def describe(self) -> str:
        """``optimize SCENARIO`` for messages."""
        return f"optimize {self.scenario.name}"


@dataclass(frozen=True)
class ComputedSchedule:
    """A computed schedule, ready to be written: ``schedule.json``'s content, the bytes of
    ``final.csv`` and (when there is an initial schedule to draw) ``initial.csv``, and the
    planning time (s), which goes to the manifest (``planning_time_s``), not into a file: the
    files depend on the inputs alone."""

    result: dict[str, Any]
    final: bytes
    initial: bytes | None
    wall_time: float = 0.0


def optimize_job(ctx: StageContext, scenario: Scenario, build_key: str, source: str) -> OptimizeJob:
    """The optimize job of ``scenario`` on the build artifact ``build_key``.

    The key depends on :func:`planning_params` and the content of the build stage's
    ``desired.csv``, not on the build artifact's key: a sweep over noise or beams reuses one
    schedule.
    """
    schedule = given_schedule(scenario, source)
    params = planning_params(scenario, schedule)
    inputs = desired_inputs(ctx.store, scenario.name, build_key)
    desired = read_desired_trajectory(ctx.store, scenario.name, build_key)
    return OptimizeJob(
        scenario,
        schedule,
        build_key,
        artifact_key(STAGE, inputs, params),
        inputs,
        params,
        desired.t,
        desired.x,
    )


def run_optimize(ctx: StageContext, scenario: Scenario, build_key: str, source: str) -> StageResult:
    """Produce the schedule artifact for ``scenario`` (skipped when it exists)."""
    job = optimize_job(ctx, scenario, build_key, source)
    with claim(ctx, STAGE, scenario.name, job.inputs, job.params) as (_, found):
        if found is not None:
            return found

        def on_window(done_: int, total: int) -> None:
            ctx.report_progress(f"optimize {scenario.name}", done_, total)

        return write_schedule(ctx, job, compute_job(job, on_window))


def _step(call: StepCall) -> StageResult:
    return run_optimize(call.ctx, call.scenario, call.upstream[BUILD].key, call.options.source)


#: The optimize stage reads the build stage's x_d.
STEP = StageStep(STAGE, (BUILD,), _step)


def compute_job(
    job: OptimizeJob, on_window: Callable[[int, int], None] | None = None
) -> ComputedSchedule:
    """Compute the schedule of ``job`` (pure: reads and writes no artifact); ``on_window`` is
    called as the heuristic's windows complete."""
    scenario = job.scenario
    desired = SampledTrajectory(job.desired_t, job.desired_x)
    plan = plan_schedule(scenario, desired, job.schedule, on_window)
    traj, _, metrics = simulate_plan(scenario, desired, plan.sequence, plan.times)
    result: dict[str, Any] = {
        "method": plan.method,
        "sequence": plan.sequence,
        "times": plan.times,
        "t0": 0.0,
        "tf": scenario.simulation.duration,
        "modes": len(plan.sequence),
        "switches": len(plan.times),
        "initial_sequence": plan.initial_sequence,
        "initial_times": plan.initial_times,
        "initial_cost": plan.initial_cost,
        "cost": plan.cost,
        "iterations": plan.iterations,
        "evaluations": plan.evaluations,
        "converged": plan.converged,
        "history": jsonable(plan.history, null_nonfinite=True),
        "route": plan.route,
        "route_costs": plan.route_costs,
        "bound": plan.bound,
        "bound_accuracy": plan.bound_accuracy,
        "bound_simulated": plan.bound_simulated,
        "bound_defect": plan.bound_defect,
        "bound_validated": plan.bound_validated,
        "gap": plan.gap,
        **metrics,
    }
    tr = scenario.trajectory
    if tr.kind == "primitives" and list(tr.sequence) == plan.sequence:
        err = np.abs(np.array(plan.times) - np.array(tr.times))
        result["true_times"] = list(tr.times)
        result["time_error_max"] = float(err.max()) if err.size else 0.0
    initial = None
    if plan.initial_times or len(plan.initial_sequence) == 1:
        init, _, _ = simulate_plan(scenario, desired, plan.initial_sequence, plan.initial_times)
        initial = table_bytes(_path_table(init, plan.initial_sequence))
    final = table_bytes(_path_table(traj, plan.sequence))
    return ComputedSchedule(result, final, initial, plan.wall_time)


def write_schedule(ctx: StageContext, job: OptimizeJob, computed: ComputedSchedule) -> StageResult:
    """Write the schedule artifact of ``job`` (the caller holds its claim)."""
    name = job.scenario.name
    with ctx.store.open(STAGE, name, job.key) as w:
        w.write_json(SCHEDULE_FILE, computed.result)
        w.write_bytes("final.csv", computed.final)
        if computed.initial is not None:
            w.write_bytes("initial.csv", computed.initial)
        path = ctx.store.commit(
            w,
            params=job.params,
            inputs=job.inputs,
            extra={"build_key": job.build_key, "planning_time_s": computed.wall_time},
        )
    return done(ctx, STAGE, name, job.key, path)
