"""Schedules for a scenario: evaluate, optimize the times (sec. IV-B) or run the heuristic
(sec. IV-C). Pure: a scenario and its sampled reference in, a frozen result out."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from .scenario_numerics import initial_state, landmark_array, scenario_modes, sequence_indices
from .sim import tracking_metrics
from .specs import Scenario, ScheduleSpec
from .switching import (
    QuadraticTracking,
    ScheduleTrajectory,
    optimize_switching_times,
    simulate_schedule,
)
from .switching.cost import evaluate_switching_cost
from .switching.heuristic import HeuristicOptions, run_windowed_heuristic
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


def _names(scenario: Scenario, idx: list[int]) -> list[str]:
    return [scenario.landmarks[i].name for i in idx]


def plan_schedule(
    scenario: Scenario,
    reference: SampledTrajectory,
    schedule: ScheduleSpec | None,
    on_window: Callable[[int, int], None] | None = None,
) -> PlanResult:
    """Find the schedule of ``scenario`` by its ``optimize.method``; ``on_window(done, total)``
    is called as the heuristic's windows complete.

    The trust-region steps factor matrices of a few hundred rows, for which BLAS threads only
    contend (a 150 × 150 eigendecomposition took 56 ms with threads on a busy 2-core machine,
    1.3 ms without), so planning runs with one BLAS thread.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _plan(scenario, reference, schedule, on_window)


def _plan(
    scenario: Scenario,
    reference: SampledTrajectory,
    schedule: ScheduleSpec | None,
    on_window: Callable[[int, int], None] | None,
) -> PlanResult:
    started = time.perf_counter()
    opt = scenario.optimize
    modes = scenario_modes(scenario)
    x0 = initial_state(scenario, reference)
    tf = scenario.simulation.duration
    cost = QuadraticTracking.sampled(np.array(opt.weight), reference.t, reference.x)
    if opt.method in ("given", "times"):
        assert schedule is not None
        seq = sequence_indices(scenario, schedule.sequence)
        tau0 = np.array(schedule.times, dtype=float)
        ev0 = evaluate_switching_cost(modes, seq, x0, 0.0, tf, tau0, cost, order=0, steps=opt.steps)
        if opt.method == "given":
            return PlanResult(
                "given",
                list(schedule.sequence),
                list(schedule.times),
                list(schedule.sequence),
                list(schedule.times),
                ev0.cost,
                ev0.cost,
                0,
                1,
                None,
                [],
                time.perf_counter() - started,
            )
        res = optimize_switching_times(
            modes,
            seq,
            x0,
            0.0,
            tf,
            tau0,
            cost,
            gtol=opt.gtol,
            max_iter=opt.max_iter,
            steps=opt.steps,
        )
        return PlanResult(
            "times",
            list(schedule.sequence),
            [float(v) for v in res.tau],
            list(schedule.sequence),
            list(schedule.times),
            res.cost,
            res.initial_cost,
            res.iterations,
            res.evaluations,
            res.converged,
            res.history,
            time.perf_counter() - started,
        )
    hopt = HeuristicOptions(
        switches_per_segment=opt.switches_per_segment,
        min_dwell=opt.min_dwell,
        insert_threshold=opt.insert_threshold,
        epsilon=opt.epsilon,
        max_rounds=opt.max_rounds,
        max_modes=opt.max_modes,
        min_segment=opt.min_segment,
        inner_max_iter=opt.inner_max_iter,
        steps=opt.steps,
    )
    wres = run_windowed_heuristic(
        modes,
        landmark_array(scenario),
        reference.t,
        reference.x,
        x0,
        cost,
        opt.window,
        hopt,
        on_window,
    )
    history = []
    for w, window in enumerate(wres.windows):
        for r in window.rounds:
            history.append({"window": w, **r})
    init_seq, init_tau = wres.initial_schedule
    final_ev = evaluate_switching_cost(
        modes, wres.sequence, x0, 0.0, tf, wres.tau, cost, order=0, steps=opt.steps
    )
    init_ev = evaluate_switching_cost(
        modes, init_seq, x0, 0.0, tf, init_tau, cost, order=0, steps=opt.steps
    )
    converged = all(r.optimizations[-1].converged for r in wres.windows)
    return PlanResult(
        "heuristic",
        _names(scenario, wres.sequence),
        [float(v) for v in wres.tau],
        _names(scenario, init_seq),
        [float(v) for v in init_tau],
        final_ev.cost,
        init_ev.cost,
        wres.iterations,
        wres.evaluations,
        converged,
        history,
        time.perf_counter() - started,
    )


def simulate_plan(
    scenario: Scenario, reference: SampledTrajectory, sequence: list[str], times: list[float]
) -> tuple[ScheduleTrajectory, NDArray[np.float64], dict[str, float]]:
    """The schedule on the simulation grid: trajectory, reference samples and tracking metrics."""
    sim = scenario.simulation
    traj = simulate_schedule(
        scenario_modes(scenario),
        sequence_indices(scenario, sequence),
        times,
        initial_state(scenario, reference),
        0.0,
        sim.duration,
        sim.dt,
    )
    xd = reference.sample(traj.t)
    m = tracking_metrics(traj.t, traj.x, xd, np.array(scenario.optimize.weight))
    return traj, xd, {"tracking_rms": m.rms, "tracking_max": m.max, "tracking_final": m.final}
