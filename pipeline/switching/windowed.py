"""The sec. IV-C heuristic over consecutive windows of a long horizon.

Long horizons (a dozen loops) would need hundreds of modes at once; the dense Newton method
scales with the cube of their number. :func:`run_windowed_heuristic` runs
:func:`pipeline.switching.heuristic.run_heuristic` window by window, each from the state the
previous window's schedule reached.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .cost import evaluate_switching_cost
from .heuristic import HeuristicOptions, HeuristicResult, Spent, run_heuristic
from .problem import TrackingProblem
from .sequences import COLLAPSED, ModeTimes, drop_collapsed, merge_identical


@dataclass(frozen=True)
class WindowedResult(Spent):
    """A schedule built window by window, each window's heuristic started from the state the
    previous window's schedule reached."""

    sequence: list[int]
    tau: NDArray[np.float64]
    windows: list[HeuristicResult]
    edges: NDArray[np.float64]

    def _parts(self) -> Sequence[HeuristicResult]:
        return self.windows

    @property
    def initial_schedule(self) -> ModeTimes:
        """The windows' initial schedules joined (sequence, interior times)."""
        seq: list[int] = []
        dur: list[float] = []
        for w, (a, b) in zip(
            self.windows, zip(self.edges[:-1], self.edges[1:], strict=True), strict=True
        ):
            seq += w.initial_sequence
            dur += list(np.diff(np.concatenate([[a], w.initial_tau, [b]])))
        merged, d = merge_identical(seq, dur)
        return ModeTimes(merged, float(self.edges[0]) + np.cumsum(d)[:-1])

    @property
    def initial_cost(self) -> float:
        """Sum of the windows' initial costs."""
        return float(sum(w.initial_cost for w in self.windows))


def _window(
    problem: TrackingProblem, a: float, b: float, x0: NDArray[np.float64]
) -> TrackingProblem:
    """``problem`` on the window ``[a, b]`` (s) from the state ``x0``: x_d's samples inside it,
    and x_d interpolated at its ends."""
    t, xd = problem.desired_t, problem.desired_x
    inside = (t > a) & (t < b)
    tw = np.concatenate([[a], t[inside], [b]])
    xw = np.stack([np.interp(tw, t, xd[:, j]) for j in range(xd.shape[1])], axis=1)
    return replace(problem, desired_t=tw, desired_x=xw, x0=x0)


def run_windowed_heuristic(
    problem: TrackingProblem,
    *,
    window: float,
    options: HeuristicOptions | None = None,
    on_window: Callable[[int, int], None] | None = None,
) -> WindowedResult:
    """:func:`run_heuristic` over consecutive windows of ``window`` seconds.

    Long horizons (a dozen loops) would need hundreds of modes at once; the dense Newton method
    scales with the cube of their number. Windows keep each problem small; the state is carried
    from one window to the next. ``on_window(done, total)`` is called as each window completes.
    """
    opt = options or HeuristicOptions()
    t0, tf = problem.t0, problem.tf
    n = max(1, round((tf - t0) / window))
    edges = np.linspace(t0, tf, n + 1)
    state = problem.x0
    seq: list[int] = []
    durations: list[float] = []
    results = []
    for k, (a, b) in enumerate(itertools.pairwise(edges)):
        part = _window(problem, a, b, state)
        res = run_heuristic(part, options=opt)
        results.append(res)
        seq += res.sequence
        durations += list(np.diff(np.concatenate([[a], res.tau, [b]])))
        schedule = part.switching(res.sequence)
        state = evaluate_switching_cost(schedule, res.tau, order=0, steps=opt.steps).final_state
        if on_window is not None:
            on_window(k + 1, n)
    seq, dur = drop_collapsed(seq, np.asarray(durations), tol=COLLAPSED * (tf - t0))
    return WindowedResult(seq, t0 + np.cumsum(dur)[:-1], results, edges)
