"""Mode sequences from the relaxed optimum (:mod:`pipeline.switching.relaxed`): Sager's sum-up
rounding, then the sec. IV-C heuristic's rounds started from the rounded schedule.

**Sum-up rounding** (Sager, Bock & Diehl 2012). On a grid of intervals ``[t_k, t_{k+1})`` with
relaxed weights ``w_{ik}`` (rows on the simplex), interval k gets the mode

    σ_k = argmax_i ( Σ_{l ≤ k} w_{il} Δt_l − Σ_{l < k} [σ_l = i] Δt_l ),

the mode whose integrated relaxed weight runs furthest ahead of the time already given to it
(ties to the lowest index). The integrated difference between the relaxed and the rounded
controls stays below a constant times the grid step, so the rounded trajectory approaches the
relaxed one, and its J the bound, as the grid is refined. Adjacent intervals of one mode are
merged into one mode of the sequence.

A fine grid gives many short modes where the relaxed weights are fractional (the optimum
chatters). The switching times of the rounded sequence are then optimized and the short modes
pruned by the heuristic's optimize → remove → insert rounds
(:func:`pipeline.switching.heuristic.run_heuristic` started from the rounded schedule).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .heuristic import HeuristicOptions, HeuristicResult, run_heuristic
from .problem import TrackingProblem
from .sequences import ModeDurations, merge_identical

#: Relaxed weights are rounded to this many decimals before sum-up rounding, so that a change
#: of the solver's last bits (another BLAS kernel) does not flip a tie between modes.
WEIGHT_DECIMALS = 6


def sum_up_rounding(weights: ArrayLike, grid: ArrayLike) -> ModeDurations:
    """The sum-up rounding of relaxed ``weights`` (N, m) on the intervals of ``grid`` (N + 1,)
    s, adjacent equal modes merged: the sequence of mode indices and their durations (s)."""
    w = np.round(np.asarray(weights, dtype=float), WEIGHT_DECIMALS)
    g = np.asarray(grid, dtype=float).reshape(-1)
    if w.ndim != 2 or w.shape[0] != g.size - 1:
        raise ValueError(f"need weights (N, m) on N intervals, got {w.shape} on {g.size - 1}")
    dt = np.diff(g)
    ahead = np.zeros(w.shape[1])
    chosen = np.empty(w.shape[0], dtype=np.int64)
    for k in range(w.shape[0]):
        ahead += w[k] * dt[k]
        i = int(np.argmax(ahead))
        chosen[k] = i
        ahead[i] -= dt[k]
    return merge_identical([int(c) for c in chosen], dt)


def coarsen(weights: ArrayLike, grid: ArrayLike, factor: int) -> tuple[NDArray[np.float64], ...]:
    """The weights (N, m) averaged over blocks of ``factor`` intervals of ``grid`` (N + 1,) (a
    last short block averages what is left): the coarse weights and the coarse grid."""
    w = np.asarray(weights, dtype=float)
    g = np.asarray(grid, dtype=float).reshape(-1)
    f = max(1, int(factor))
    edges = np.append(np.arange(0, w.shape[0], f), w.shape[0])
    dt = np.diff(g)
    out = np.stack(
        [(w[a:b] * dt[a:b, None]).sum(axis=0) / dt[a:b].sum() for a, b in itertools.pairwise(edges)]
    )
    return out, g[edges]


@dataclass(frozen=True)
class RoundedSchedule:
    """The schedule built from the relaxed weights.

    Attributes
    ----------
    rounded
        The sum-up rounded schedule (sequence, durations (s)) the rounds started from.
    result
        The heuristic's rounds from it (the final sequence, times, cost, rounds).
    """

    rounded: ModeDurations
    result: HeuristicResult


def rounded_schedule(
    problem: TrackingProblem,
    weights: ArrayLike,
    grid: ArrayLike,
    *,
    step: float,
    options: HeuristicOptions | None = None,
) -> RoundedSchedule:
    """Sum-up round the relaxed ``weights`` (N, m) on ``grid`` (N + 1,) s, coarsened to
    intervals of about ``step`` seconds, then optimize and prune it by the heuristic's rounds.

    Parameters
    ----------
    problem
        The tracking problem the weights relax (its modes, horizon, start and cost).
    weights, grid
        The relaxed optimum's weights and mesh (:class:`~.relaxed_problem.RelaxedSolution`).
    step
        The rounding grid's step (s), a multiple of the mesh step (rounded to the nearest).
    options
        The heuristic's options for the rounds (default :class:`HeuristicOptions`).
    """
    g = np.asarray(grid, dtype=float).reshape(-1)
    h = float(np.diff(g).mean())
    coarse_w, coarse_g = coarsen(weights, g, max(1, round(step / h)))
    rounded = sum_up_rounding(coarse_w, coarse_g)
    result = run_heuristic(problem, options=options, start=(rounded.sequence, rounded.durations))
    return RoundedSchedule(rounded, result)
