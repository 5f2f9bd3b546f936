"""One cost-justified change of a re-plan's window sequence: sec. IV-C's remove and insert,
applied at run time (:func:`revise_window`, used by :func:`pipeline.control.replanning.replan`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..switching import (
    CostEvaluation,
    Mode,
    QuadraticTracking,
    SwitchingProblem,
    evaluate_switching_cost,
)

#: A mode this close (s) to its floor after the times' optimization is pressed against it.
AT_FLOOR = 1e-9


@dataclass(frozen=True)
class Window:
    """The part of a schedule a re-plan may change, and the cost it is judged by.

    Attributes
    ----------
    sequence
        Mode of each window segment: the mode running at ``t0``, then the later ones up to
        ``tf``.
    tau
        The window's interior switching times (s), in ``(t0, tf]``.
    floor
        Each window mode's floor (s), the running mode's reduced by the time it has run.
    free
        Window switches ``0..free − 1`` may move; the later ones stay.
    t0, tf
        The window's cost runs from ``t0`` (now) to ``tf`` (the window's end plus the tail).
    """

    sequence: list[int]
    tau: NDArray[np.float64]
    floor: NDArray[np.float64]
    free: int
    t0: float
    tf: float


class Revision(NamedTuple):
    """The outcome of :func:`revise_window`: the window after the change (the same one if none
    pays), the change (``"removed"``, ``"inserted"`` or ``""``) and the window's cost after it."""

    window: Window
    change: str
    cost: float


def revise_window(
    modes: Sequence[Mode],
    window: Window,
    x_now: NDArray[np.float64],
    cost: QuadraticTracking,
    *,
    steps: int,
) -> Revision:
    """One cost-justified change of the window's sequence: sec. IV-C's remove and insert.

    *Remove*: a mode strictly inside the free part (both its switches free) that the times'
    optimization pressed against its floor (it wanted to be shorter) is removed, its time going
    to its neighbours (its two switches replaced by one at their midpoint; identical neighbours
    are merged, their floors added). *Insert*: the free mode of largest segment cost (both
    switches free) gets every other mode in its middle third, ``(τ_{i−1} + L/3, τ_{i−1} + 2L/3)``
    with ``L = τ_i − τ_{i−1}``, each of the three pieces with a third of its floor. Every
    candidate is judged by the window's cost alone (eq. 16, squared, one forward integration);
    the cheapest, if it is cheaper than the window as it is, is returned. The times of a change
    are optimized by the next re-plan, warm-started from them.

    Returns
    -------
    window, change, cost
        The window after the change (the same one if none pays), ``"removed"``, ``"inserted"``
        or ``""``, and its cost.
    """

    def evaluate(seq: list[int], tau: NDArray[np.float64]) -> CostEvaluation:
        problem = SwitchingProblem(modes, seq, x_now, window.t0, window.tf, cost)
        return evaluate_switching_cost(problem, tau, order=0, steps=steps)

    def judge(seq: list[int], tau: NDArray[np.float64]) -> float:
        return float(evaluate(seq, tau).cost)

    seq, tau, fl = window.sequence, window.tau, window.floor
    now = evaluate(seq, tau)
    best: tuple[float, Window, str] = (float(now.cost), window, "")
    bounds = np.concatenate([[window.t0], tau, [window.tf]])
    durations = np.diff(bounds)
    for p in range(1, window.free):
        if fl[p] <= 0.0 or durations[p] > fl[p] + AT_FLOOR:
            continue
        if seq[p - 1] == seq[p + 1]:  # the neighbours merge
            r_seq = seq[:p] + seq[p + 2 :]
            r_tau = np.concatenate([tau[: p - 1], tau[p + 1 :]])
            r_fl = np.concatenate([fl[:p], fl[p + 2 :]])
            r_fl[p - 1] += fl[p + 1]
            r_free = window.free - 2
        else:
            r_seq = seq[:p] + seq[p + 1 :]
            r_tau = np.concatenate([tau[: p - 1], [0.5 * (tau[p - 1] + tau[p])], tau[p + 1 :]])
            r_fl = np.concatenate([fl[:p], fl[p + 1 :]])
            r_free = window.free - 1
        c = judge(r_seq, r_tau)
        if c < best[0]:
            best = (c, Window(r_seq, r_tau, r_fl, r_free, window.t0, window.tf), "removed")
    p = 1 + int(np.argmax(now.segment_costs[1 : window.free])) if window.free >= 2 else 0
    if p > 0 and durations[p] > 0.0:
        a, length = float(bounds[p]), float(durations[p])
        cut = np.array([a + length / 3.0, a + 2.0 * length / 3.0])
        i_tau = np.concatenate([tau[:p], cut, tau[p:]])
        i_fl = np.concatenate([fl[:p], np.full(3, fl[p] / 3.0), fl[p + 1 :]])
        for other in range(len(modes)):
            if other == seq[p]:
                continue
            i_seq = [*seq[:p], seq[p], other, *seq[p:]]
            c = judge(i_seq, i_tau)
            if c < best[0]:
                best = (
                    c,
                    Window(i_seq, i_tau, i_fl, window.free + 2, window.t0, window.tf),
                    "inserted",
                )
    return Revision(best[1], best[2], best[0])
