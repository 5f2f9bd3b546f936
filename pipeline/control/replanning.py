"""Re-planning the switching schedule at run time from the current estimate (the paper's sec. VI
future work: "computing switching times as a function of combinatorial information").

At time ``t_now`` the robot is (by its estimate) at ``x_now`` and runs a :class:`Schedule`
(sequence, switching times, floors). The re-planner optimizes the switching times that fall in
the receding window ``(t_now, t_now + horizon]`` for the cost of eq. (16) (squared) from
``t_now`` to ``tail`` seconds past the window, the later switches held where they are, from
``x_now``, warm-started at the running times, with a bounded number of Newton iterations
(:func:`pipeline.switching.optimize_switching_times` with the later modes' durations fixed).
Times before ``t_now`` are the past and stay; times after the window stay. The optimizer works on
the durations of the window's modes, so the new times are ordered and inside the window by
construction: never in the past, never out of order. The mode running at ``t_now`` keeps running
until its (possibly moved) switch.

*Floors.* Without a bound, a re-plan may drive a mode's duration to zero, and a closed mode never
reopens. With floors (per mode, s, :attr:`Schedule.floor`), each of the window's modes keeps at
least its floor, enforced exactly by splitting it into a fixed part of that length and a free
remainder (:func:`_split_window`). *Revision.* After the times, one change to the window's
sequence, as in the sec. IV-C heuristic, is tried: remove a mode pressed against its floor, or
insert a mode in the middle third of the costliest one. It is kept only if the window's cost says
it pays (:func:`pipeline.control.revision.revise_window`). So the sequence changes only by
explicit, cost-justified removals and insertions.

With the window reaching the end of the horizon and ``x_now`` on the optimal trajectory, the
tail of the optimal schedule is optimal for the tail problem (Bellman's principle), so a
re-plan changes nothing. A window without a tail is myopic: it lowers its own cost by leaving a
state at its end that costs more later (tested); the tail pays for that state (eq. (H.6) of
docs/method/heuristic.md).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..switching import (
    Mode,
    QuadraticTracking,
    SwitchingProblem,
    evaluate_switching_cost,
    optimize_switching_times,
)
from ..switching.defaults import REPLAN_STEPS
from .revision import Window, revise_window


@dataclass(frozen=True, kw_only=True)
class ReplanOptions:
    """How a re-plan is computed.

    Attributes
    ----------
    horizon
        Length of the receding window (s): the switching times in it are re-planned.
    tail
        How far past the window the cost runs (s), over the schedule's fixed switches, so that
        the state a re-plan leaves at the window's end is paid for (without it a re-plan is
        myopic and can raise the cost of the whole run while lowering the window's).
    max_iter
        Newton iterations per re-plan (the compute budget).
    steps
        RK4 steps per segment of the window's cost. A mode with a floor is two segments (its
        fixed and its free part, :func:`_split_window`), so 10 integrate it with about as many
        steps as 20 would without floors; on fig6 and fig7 10 and 20 give the same tracking
        (within 0.3 %, 20 seeds) at half the compute.
    revise
        After the times, try one change of the window's sequence (sec. IV-C's remove and
        insert, judged by the cost alone; :func:`revise_window`). Only with floors.
    """

    horizon: float = 10.0
    tail: float = 10.0
    max_iter: int = 5
    steps: int = REPLAN_STEPS
    revise: bool = True


@dataclass(frozen=True)
class Schedule:
    """A running schedule on ``[0, t_final]``: what a re-plan starts from and returns.

    Attributes
    ----------
    sequence
        The mode of each of the m segments, shape (m,).
    times
        The m − 1 interior switching times (s), non-decreasing.
    t_final
        End of the schedule's horizon (s).
    floor
        Optional shortest duration (s) of each of the m modes, shape (m,): a re-plan's times keep
        every mode of its window at least this long (the running mode counts the time it has
        already run), or as long as it is if shorter; only a revision removes a mode. Without it
        a mode may close (duration 0) for good, whatever that costs later. The bound is exact
        (:func:`_split_window`).

    Raises
    ------
    ValueError
        For a sequence that is not one longer than the times, or a floor of other than m
        durations.
    """

    sequence: NDArray[np.int64]
    times: NDArray[np.float64]
    t_final: float
    floor: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        sequence = np.asarray(self.sequence, dtype=np.int64).reshape(-1)
        times = np.asarray(self.times, dtype=float).reshape(-1)
        floor = None if self.floor is None else np.asarray(self.floor, dtype=float).reshape(-1)
        if sequence.size != times.size + 1:
            raise ValueError(f"{times.size} switching times need {times.size + 1} modes")
        if floor is not None and floor.size != sequence.size:
            raise ValueError(
                f"floor needs one duration per mode ({sequence.size}), got {floor.size}"
            )
        object.__setattr__(self, "sequence", sequence)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "t_final", float(self.t_final))
        object.__setattr__(self, "floor", floor)


@dataclass(frozen=True)
class Replan:
    """A re-planned schedule.

    Attributes
    ----------
    schedule
        The schedule after the re-plan: all its interior switching times, its sequence (changed
        only by a revision) and its floors (None without floors).
    change
        The revision made: ``""``, ``"removed"`` or ``"inserted"``.
    cost_before, cost_after
        The cost from ``t_now`` to ``tail`` past the window under the running and the re-planned
        times, from ``x_now``.
    iterations
        Newton iterations spent.
    free
        How many switching times lay in the window (0: nothing to re-plan).
    wall_time
        Seconds spent.
    """

    schedule: Schedule
    change: str
    cost_before: float
    cost_after: float
    iterations: int
    free: int
    wall_time: float


def _split_window(
    window_seq: list[int],
    durations: NDArray[np.float64],
    lower: NDArray[np.float64],
    free: int,
) -> tuple[list[int], NDArray[np.float64], list[bool], NDArray[np.int64]]:
    """The window with each free mode ``p`` (positions 0..free) of positive lower bound ``l_p``
    split into a fixed part of length ``l_p`` and a free part of length ``δ_p − l_p ≥ 0``.

    A chase mode is autonomous, so two consecutive parts of one mode run the same flow as the
    whole: the split changes no trajectory, and ``δ_p ≥ l_p`` becomes the optimizer's own bound
    ``δ_p − l_p ≥ 0`` on the free part (:func:`optimize_switching_times` with ``fixed``).

    Returns the split sequence, its durations, its ``fixed`` flags and, for each window mode,
    the index of the part that ends it (the mode's switch is that part's end).
    """
    seq: list[int] = []
    dur: list[float] = []
    fixed: list[bool] = []
    ends = np.zeros(len(window_seq), dtype=np.int64)
    for p, mode in enumerate(window_seq):
        if p <= free and lower[p] > 0.0:
            seq.append(mode)
            dur.append(float(lower[p]))
            fixed.append(True)
        seq.append(mode)
        dur.append(float(durations[p] - (lower[p] if p <= free else 0.0)))
        fixed.append(p > free)
        ends[p] = len(seq) - 1
    return seq, np.asarray(dur), fixed, ends


class _Span(NamedTuple):
    """Where a re-plan's window lies in the schedule: ``first`` the mode running at ``t_now``,
    ``last`` one past the last free switch, ``far`` the index of the window cost's last mode
    (its end ``t_far``)."""

    first: int
    last: int
    far: int
    t_far: float


def _span(tau: NDArray[np.float64], t_now: float, t_final: float, opt: ReplanOptions) -> _Span:
    first = int(np.searchsorted(tau, t_now, side="right"))  # the mode running at t_now
    last = int(np.searchsorted(tau, t_now + opt.horizon, side="right"))  # free: (t_now, t_now+H]
    # the cost runs on past the window, over `tail` seconds of the schedule's fixed part, so that
    # the state a re-plan leaves at the window's end is paid for
    t_far = min(t_now + opt.horizon + opt.tail, t_final)
    if last < tau.size:
        t_far = min(max(t_far, float(tau[last])), t_final)
    far = int(np.searchsorted(tau, t_far, side="left"))
    last = min(last, far)  # switches at the end of the horizon stay there
    return _Span(first, last, far, t_far)


def _window_floor(
    fl_all: NDArray[np.float64] | None,
    tau: NDArray[np.float64],
    span: _Span,
    t_now: float,
    durations: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The floors of the window's modes: the running mode's less the time it has run, none
    longer than the mode is (zeros without floors)."""
    if fl_all is None:
        return np.zeros(durations.size)
    first = span.first
    lower = fl_all[first : span.far + 1].copy()
    ran = t_now - (float(tau[first - 1]) if first > 0 else 0.0)  # the running mode's past
    lower[0] = max(lower[0] - ran, 0.0)
    return np.asarray(np.minimum(lower, durations))  # a mode already shorter keeps its length


def _optimize_window(
    modes: Sequence[Mode],
    window: Window,
    x: NDArray[np.float64],
    cost: QuadraticTracking,
    opt: ReplanOptions,
    upper: float,
) -> tuple[Window, float, float, int]:
    """The window with its free switching times optimized (floors exact by
    :func:`_split_window`): the window, its cost before and after, the Newton iterations."""
    t_now, t_far, free = window.t0, window.tf, window.free
    durations = np.diff(np.concatenate([[t_now], window.tau, [t_far]]))
    split_seq, split_dur, fixed, ends = _split_window(
        window.sequence, durations, window.floor, free
    )
    split_tau = t_now + np.cumsum(split_dur)[:-1]
    problem = SwitchingProblem(modes, split_seq, x, t_now, t_far, cost)
    before = evaluate_switching_cost(problem, split_tau, order=0, steps=opt.steps).cost
    res = optimize_switching_times(
        problem, split_tau, max_iter=opt.max_iter, steps=opt.steps, ftol=0.0, fixed=fixed
    )
    moved = window.tau.copy()
    after = float(before)
    if res.cost <= before and np.all(np.isfinite(res.tau)):
        # ordered by construction up to the rounding of the durations' sums
        moved[:free] = np.maximum.accumulate(np.clip(res.tau[ends[:free]], t_now, upper))
        after = float(res.cost)
    optimized = Window(window.sequence, moved, window.floor, free, t_now, t_far)
    return optimized, float(before), after, res.iterations


def _joined_floor(
    fl_all: NDArray[np.float64], span: _Span, lower: NDArray[np.float64], window: Window
) -> NDArray[np.float64]:
    """Every mode's floor after the re-plan: the window's (after a revision) between the past's
    and the later ones; the running mode's floor kept whole (its past counts against it, as in
    :func:`_window_floor`)."""
    head = fl_all[: span.first + 1].copy()
    head[-1] = window.floor[0] + (fl_all[span.first] - lower[0])
    return np.concatenate([head, window.floor[1:], fl_all[span.far + 1 :]])


def replan(
    modes: Sequence[Mode],
    schedule: Schedule,
    t_now: float,
    x_now: ArrayLike,
    cost: QuadraticTracking,
    options: ReplanOptions | None = None,
) -> Replan:
    """Re-optimize the switching times inside ``(t_now, t_now + horizon]``, and with floors and
    ``options.revise`` try one change of the window's sequence (:func:`revise_window`).

    Parameters
    ----------
    modes
        The modes the schedule's sequence indexes.
    schedule
        The running schedule (its floors, if any, bound the times' optimization).
    t_now
        The current time (s).
    x_now
        The state (estimate) at ``t_now``, the modes' state vector.
    cost
        The tracking cost (eq. 16, squared) with the desired trajectory.
    options
        Window, tail, iterations, RK4 steps, revision (default :class:`ReplanOptions`).
    """
    opt = options or ReplanOptions()
    started = time.perf_counter()
    tau, seq_all, fl_all = schedule.times, schedule.sequence, schedule.floor
    x = np.asarray(x_now, dtype=float)
    span = _span(tau, t_now, schedule.t_final, opt)
    first, far, t_far = span.first, span.far, span.t_far
    free = span.last - first
    if free <= 0 or t_far <= t_now:
        nan = float("nan")
        return Replan(schedule, "", nan, nan, 0, 0, time.perf_counter() - started)
    window_seq = [int(v) for v in seq_all[first : far + 1]]
    window_tau = tau[first:far]
    durations = np.diff(np.concatenate([[t_now], window_tau, [t_far]]))
    lower = _window_floor(fl_all, tau, span, t_now, durations)
    upper = float(tau[span.last]) if span.last < tau.size else t_far
    window, before, after, iterations = _optimize_window(
        modes, Window(window_seq, window_tau, lower, free, t_now, t_far), x, cost, opt, upper
    )
    change = ""
    if opt.revise and fl_all is not None:
        window, change, revised = revise_window(modes, window, x, cost, steps=opt.steps)
        if change:
            after = min(after, revised)
    new_tau = np.concatenate([tau[:first], window.tau, tau[far:]])
    new_seq = np.concatenate([seq_all[:first], window.sequence, seq_all[far + 1 :]])
    new_fl = None if fl_all is None else _joined_floor(fl_all, span, lower, window)
    return Replan(
        schedule=Schedule(new_seq, new_tau, schedule.t_final, new_fl),
        change=change,
        cost_before=before,
        cost_after=after,
        iterations=iterations,
        free=free,
        wall_time=time.perf_counter() - started,
    )
