"""Schedules for a scenario: evaluate, optimize the times (sec. IV-B) or run the heuristic
(sec. IV-C). Pure: a scenario and its sampled x_d in, a frozen result out."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import threadpool_limits

from .scenario_numerics import initial_state, landmark_array, scenario_modes, sequence_indices
from .sim import tracking_metrics
from .specs import OptimizeSpec, Scenario, ScheduleSpec
from .switching import (
    CostEvaluation,
    QuadraticTracking,
    ScheduleTrajectory,
    SwitchingProblem,
    TrackingProblem,
    evaluate_switching_cost,
    optimize_switching_times,
    simulate_schedule,
)
from .switching.heuristic import HeuristicOptions
from .switching.relaxed import relaxed_bound
from .switching.relaxed_collocation import schedule_start
from .switching.relaxed_problem import RelaxedBound, RelaxedProblem
from .switching.rounding import rounded_schedule
from .switching.symbolic_chase import chase_bearings, chase_guard, symbolic_fields
from .switching.windowed import run_windowed_heuristic
from .trajectories import SampledTrajectory


@dataclass(frozen=True)
class PlanResult:
    """A schedule and how it was found.

    Attributes
    ----------
    method
        ``given``, ``times`` or ``heuristic``.
    sequence, times
        Landmark names per mode and the interior switching times (s).
    initial_sequence, initial_times
        The schedule the method started from.
    cost, initial_cost
        J (eq. 16, squared) of the final and initial schedules.
    iterations, evaluations
        Newton iterations and trajectory simulations spent.
    converged
        Whether the (last) optimization met its KKT tolerance (None for ``given``).
    history
        Per-iteration records (``times``) or per-round records (``heuristic``).
    wall_time
        Seconds spent.
    bound, bound_accuracy
        The relaxed lower bound on J and its estimated discretization error
        (:func:`pipeline.switching.relaxed.relaxed_bound`); None when ``optimize.bound`` is off.
    route
        Which construction gave the schedule: ``heuristic`` (sec. IV-C) or ``rounding`` (sum-up
        rounding of the relaxed optimum, :mod:`pipeline.switching.rounding`); for ``given`` and
        ``times`` the method's name.
    route_costs
        J of each construction tried, by route.
    bound_time
        Seconds spent on the bound (and the rounding route).
    bound_simulated
        J of the relaxed optimum's weights integrated from x0 with a tight adaptive integrator
        (:func:`pipeline.switching.relaxed.check_relaxed`).
    bound_defect
        The largest mismatch (∞-norm, state units) between an interval of the collocated
        trajectory and its integration from the interval's start.
    bound_validated
        Whether the optimum is a trajectory of the relaxed system (small defects, the J
        reproduced; :attr:`pipeline.switching.relaxed_problem.RelaxedBound.validated`): only
        then is the bound to be trusted.
    """

    method: str
    sequence: list[str]
    times: list[float]
    initial_sequence: list[str]
    initial_times: list[float]
    cost: float
    initial_cost: float
    iterations: int
    evaluations: int
    converged: bool | None
    history: list[dict[str, Any]]
    wall_time: float
    bound: float | None = None
    bound_accuracy: float | None = None
    route: str = ""
    route_costs: dict[str, float] = field(default_factory=dict)
    bound_time: float = 0.0
    bound_simulated: float | None = None
    bound_defect: float | None = None
    bound_validated: bool | None = None

    @property
    def gap(self) -> float | None:
        """``(J − bound) / bound``, the schedule's relative gap to the relaxed bound."""
        if self.bound is None or self.bound <= 0.0:
            return None
        return (self.cost - self.bound) / self.bound


def _names(scenario: Scenario, idx: list[int]) -> list[str]:
    return [scenario.landmarks[i].name for i in idx]


def plan_schedule(
    scenario: Scenario,
    desired: SampledTrajectory,
    schedule: ScheduleSpec | None,
    on_window: Callable[[int, int], None] | None = None,
) -> PlanResult:
    """Find the schedule of ``scenario`` by its ``optimize.method``, tracking the sampled x_d
    ``desired``; ``on_window(done, total)`` is called as the heuristic's windows complete (by
    :func:`pipeline.switching.windowed.run_windowed_heuristic`).

    The trust-region steps factor matrices of a few hundred rows, for which BLAS threads only
    contend (a 150 × 150 eigendecomposition took 56 ms with threads on a busy 2-core machine,
    1.3 ms without), so planning runs with one BLAS thread.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        started = time.perf_counter()
        problem = _Problem.of(scenario, desired)
        if scenario.optimize.method in ("given", "times"):
            assert schedule is not None
            plan = _plan_given(problem, schedule, started)
        else:
            plan = _plan_heuristic(problem, started, on_window)
        if not scenario.optimize.bound:
            return replace(plan, route=plan.method, route_costs={plan.method: plan.cost})
        return _with_bound(problem, plan, started)


@dataclass(frozen=True)
class _Problem:
    """A scenario's planning problem: what its schedule tracks, on the horizon ``[0, tf]`` (s)."""

    scenario: Scenario
    tracking: TrackingProblem
    tf: float

    @classmethod
    def of(cls, scenario: Scenario, desired: SampledTrajectory) -> _Problem:
        opt = scenario.optimize
        cost = QuadraticTracking.sampled(np.array(opt.weight), desired.t, desired.x)
        tracking = TrackingProblem(
            scenario_modes(scenario),
            landmark_array(scenario),
            desired.t,
            desired.x,
            initial_state(scenario, desired),
            cost,
        )
        return cls(scenario, tracking, scenario.simulation.duration)

    @property
    def opt(self) -> OptimizeSpec:
        return self.scenario.optimize

    def schedule(self, sequence: Sequence[int]) -> SwitchingProblem:
        """The switching-time problem of the mode sequence ``sequence`` from x0 on [0, tf]."""
        t = self.tracking
        return SwitchingProblem(t.modes, sequence, t.x0, 0.0, self.tf, t.cost)

    def evaluate(self, sequence: Sequence[int], tau: ArrayLike) -> CostEvaluation:
        """The cost (no derivatives) of the schedule ``(sequence, tau)`` from x0 on [0, tf]."""
        return evaluate_switching_cost(self.schedule(sequence), tau, order=0, steps=self.opt.steps)


#: The fields of a ``times`` plan's :class:`PlanResult` that are its optimization's, by name.
_FROM_OPTIMIZATION = ("cost", "initial_cost", "iterations", "evaluations", "converged", "history")


def _plan_given(problem: _Problem, schedule: ScheduleSpec, started: float) -> PlanResult:
    """The ``given`` schedule evaluated, or its switching times optimized (``times``)."""
    opt = problem.opt
    seq = sequence_indices(problem.scenario, schedule.sequence)
    tau0 = np.array(schedule.times, dtype=float)
    if opt.method == "given":
        cost = problem.evaluate(seq, tau0).cost
        return PlanResult(
            method="given",
            sequence=list(schedule.sequence),
            times=list(schedule.times),
            initial_sequence=list(schedule.sequence),
            initial_times=list(schedule.times),
            cost=cost,
            initial_cost=cost,
            iterations=0,
            evaluations=1,
            converged=None,
            history=[],
            wall_time=time.perf_counter() - started,
        )
    res = optimize_switching_times(
        problem.schedule(seq), tau0, gtol=opt.gtol, max_iter=opt.max_iter, steps=opt.steps
    )
    return PlanResult(
        method="times",
        sequence=list(schedule.sequence),
        times=[float(v) for v in res.tau],
        initial_sequence=list(schedule.sequence),
        initial_times=list(schedule.times),
        wall_time=time.perf_counter() - started,
        **{name: getattr(res, name) for name in _FROM_OPTIMIZATION},
    )


def heuristic_options(opt: OptimizeSpec) -> HeuristicOptions:
    """The heuristic's options of a scenario's ``[optimize]`` table (``gtol`` and ``max_iter``
    are the ``times`` method's; the heuristic's own ``gtol`` and ``min_improvement`` keep their
    defaults)."""
    shared = {f.name for f in fields(OptimizeSpec)} - {"gtol"}
    return HeuristicOptions(
        **{f.name: getattr(opt, f.name) for f in fields(HeuristicOptions) if f.name in shared}
    )


def _plan_heuristic(
    problem: _Problem, started: float, on_window: Callable[[int, int], None] | None
) -> PlanResult:
    """The mode sequence and times by the windowed sec. IV-C heuristic."""
    scenario = problem.scenario
    wres = run_windowed_heuristic(
        problem.tracking,
        window=problem.opt.window,
        options=heuristic_options(problem.opt),
        on_window=on_window,
    )
    history = []
    for w, window in enumerate(wres.windows):
        for r in window.rounds:
            history.append({"window": w, **r})
    init_seq, init_tau = wres.initial_schedule
    final_ev = problem.evaluate(wres.sequence, wres.tau)
    init_ev = problem.evaluate(init_seq, init_tau)
    return PlanResult(
        method="heuristic",
        sequence=_names(scenario, wres.sequence),
        times=[float(v) for v in wres.tau],
        initial_sequence=_names(scenario, init_seq),
        initial_times=[float(v) for v in init_tau],
        cost=final_ev.cost,
        initial_cost=init_ev.cost,
        iterations=wres.iterations,
        evaluations=wres.evaluations,
        converged=all(r.optimizations[-1].converged for r in wres.windows),
        history=history,
        wall_time=time.perf_counter() - started,
    )


def _relaxed(problem: _Problem) -> RelaxedProblem:
    """The relaxed problem of the scenario's chase modes, horizon, start and cost."""
    t = problem.tracking
    fields_ = symbolic_fields(t.modes)
    return RelaxedProblem(
        fields_,
        t.x0,
        0.0,
        problem.tf,
        t.cost,
        chase_bearings(t.landmarks),
        chase_guard(t.landmarks),
    )


def _bound_from(problem: _Problem, sequence: Sequence[int], tau: ArrayLike) -> RelaxedBound:
    """The relaxed bound, IPOPT started from the schedule ``(sequence, tau)`` (a feasible
    relaxed point: the solver descends from its J)."""
    opt = problem.opt
    n_int = max(1, round(problem.tf / opt.bound_step))
    grid = np.linspace(0.0, problem.tf, n_int + 1)
    t = problem.tracking
    dt = min(problem.scenario.simulation.dt, problem.tf / n_int / 10)
    traj = simulate_schedule(t.modes, sequence, tau, t.x0, 0.0, problem.tf, dt)
    states = np.stack([np.interp(grid, traj.t, traj.x[:, k]) for k in range(t.x0.size)], axis=1)
    start = schedule_start(grid, states, sequence, tau, len(t.modes))
    return relaxed_bound(_relaxed(problem), n_int, rtol=opt.bound_rtol, start=start)


def _with_bound(problem: _Problem, plan: PlanResult, started: float) -> PlanResult:
    """``plan`` with the relaxed bound, and for the heuristic the rounding route beside it:
    the schedule of lower J is kept (the heuristic's unless rounding is lower by more than a
    relative 1e-9, so that rounding in the last bits does not flip the choice)."""
    scenario, opt = problem.scenario, problem.opt
    t_bound = time.perf_counter()
    seq = sequence_indices(scenario, plan.sequence)
    bound = _bound_from(problem, seq, plan.times)
    costs = {plan.route or plan.method: plan.cost}
    out = replace(plan, route=plan.method)
    if plan.method == "heuristic" and opt.rounding:
        fine = bound.finest
        rounding = rounded_schedule(
            problem.tracking,
            fine.weights,
            fine.grid,
            step=opt.rounding_step,
            options=heuristic_options(opt),
            states=fine.states,
        )
        rounded = rounding.result
        cost = problem.evaluate(rounded.sequence, rounded.tau).cost
        costs["rounding"] = cost
        if cost < plan.cost * (1.0 - 1e-9):
            out = replace(
                out,
                route="rounding",
                sequence=_names(scenario, rounded.sequence),
                times=[float(v) for v in rounded.tau],
                cost=cost,
                iterations=out.iterations + rounding.iterations,
                evaluations=out.evaluations + rounding.evaluations,
            )
            if cost < bound.bound:  # a better local relaxed optimum lies below this schedule
                other = _bound_from(problem, rounded.sequence, rounded.tau)
                bound = min(bound, other, key=lambda b: b.bound)
        else:
            out = replace(
                out,
                iterations=out.iterations + rounding.iterations,
                evaluations=out.evaluations + rounding.evaluations,
            )
    return replace(
        out,
        bound=bound.bound,
        bound_accuracy=bound.accuracy,
        bound_simulated=bound.simulated,
        bound_defect=bound.check.defect if bound.check is not None else None,
        bound_validated=bound.validated,
        route_costs=costs,
        bound_time=time.perf_counter() - t_bound,
        wall_time=time.perf_counter() - started,
    )


class PlanTrajectory(NamedTuple):
    """A schedule on the simulation grid: the trajectory, x_d's samples on its times, and the
    tracking metrics (``tracking_rms``, ``tracking_max``, ``tracking_final``)."""

    trajectory: ScheduleTrajectory
    desired: NDArray[np.float64]
    metrics: dict[str, float]


def simulate_plan(
    scenario: Scenario, desired: SampledTrajectory, sequence: list[str], times: list[float]
) -> PlanTrajectory:
    """The schedule on the simulation grid: trajectory, x_d's samples and tracking metrics."""
    sim = scenario.simulation
    traj = simulate_schedule(
        scenario_modes(scenario),
        sequence_indices(scenario, sequence),
        times,
        initial_state(scenario, desired),
        0.0,
        sim.duration,
        sim.dt,
    )
    xd = desired.sample(traj.t)
    m = tracking_metrics(traj.t, traj.x, xd, np.array(scenario.optimize.weight))
    metrics = {"tracking_rms": m.rms, "tracking_max": m.max, "tracking_final": m.final}
    return PlanTrajectory(traj, xd, metrics)
