"""The sec. IV-C heuristic over consecutive windows of a long horizon.

Long horizons (a dozen loops) would need hundreds of modes at once; the dense Newton method
scales with the cube of their number. :func:`run_windowed_heuristic` runs
:func:`pipeline.switching.heuristic.run_heuristic` window by window, each from the state the
previous window's schedule reached.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cost import QuadraticTracking, evaluate_switching_cost
from .heuristic import HeuristicOptions, HeuristicResult, Spent, run_heuristic
from .modes import Mode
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


def run_windowed_heuristic(
    modes: Sequence[Mode],
    landmarks: ArrayLike,
    desired_t: ArrayLike,
    desired_x: ArrayLike,
    x0: ArrayLike,
    cost: QuadraticTracking,
    *,
    window: float,
    options: HeuristicOptions | None = None,
    on_window: Callable[[int, int], None] | None = None,
) -> WindowedResult:
    """:func:`run_heuristic` over consecutive windows of ``window`` seconds.

    Long horizons (a dozen loops) would need hundreds of modes at once; the dense Newton method
    scales with the cube of their number. Windows keep each problem small; the state is carried
    from one window to the next.
    """
    opt = options or HeuristicOptions()
    t = np.asarray(desired_t, dtype=float)
    xd = np.asarray(desired_x, dtype=float)
    t0, tf = float(t[0]), float(t[-1])
    n = max(1, round((tf - t0) / window))
    edges = np.linspace(t0, tf, n + 1)
    state = np.asarray(x0, dtype=float)
    seq: list[int] = []
    durations: list[float] = []
    results = []
    for k, (a, b) in enumerate(itertools.pairwise(edges)):
        inside = (t > a) & (t < b)
        tw = np.concatenate([[a], t[inside], [b]])
        xw = np.stack([np.interp(tw, t, xd[:, j]) for j in range(xd.shape[1])], axis=1)
        res = run_heuristic(modes, landmarks, tw, xw, state, cost, options=opt)
        results.append(res)
        seq += res.sequence
        durations += list(np.diff(np.concatenate([[a], res.tau, [b]])))
        state = evaluate_switching_cost(
            modes, res.sequence, state, float(a), float(b), res.tau, cost, order=0, steps=opt.steps
        ).final_state
        if on_window is not None:
            on_window(k + 1, n)
    seq, dur = drop_collapsed(seq, np.asarray(durations), tol=COLLAPSED * (tf - t0))
    return WindowedResult(seq, t0 + np.cumsum(dur)[:-1], results, edges)
