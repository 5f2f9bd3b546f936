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

**Tracking rounding.** The chase fields' relaxed optimum rides the bearing's cut (a landmark
straight behind the robot, where its field turns hardest and is discontinuous, the field turning
away from the cut on either side; :mod:`pipeline.switching.relaxed`). Sum-up rounding's state
error, of the order of the grid step, then carries the switched robot across the cut, it turns
the other way and no longer follows the relaxed trajectory (fig5: rounded J 50 to 150 against
the relaxed 0.15). Tracking rounding closes the loop on the state instead: from the switched
state at ``t_k`` it gives interval k the mode whose field, integrated over the interval, ends
nearest the relaxed state at ``t_{k+1}`` (in ``Σ_j (W_jj + 1) e_j²``, so that heading and
velocities count where W does not weigh them), and carries on from there. It has no a-priori
error bound; it is one more candidate.

A fine grid gives many short modes where the relaxed weights are fractional (the optimum
chatters). The switching times of each rounded sequence are then optimized and the short modes
pruned by the heuristic's optimize → remove → insert rounds
(:func:`pipeline.switching.heuristic.run_heuristic` started from the rounded schedule), on the
rounding step and on half of it, and the schedule of lowest J is kept.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .heuristic import HeuristicOptions, HeuristicResult, run_heuristic
from .modes import Mode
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


#: RK4 steps per grid interval of tracking rounding's trial integrations.
TRACKING_SUBSTEPS = 8
#: Two candidate modes whose distances to the relaxed state agree to this relative amount are
#: a tie, given to the lower index (so that the last bits of the relaxed optimum do not decide).
TIE_RTOL = 1e-9


def tracking_rounding(
    modes: Sequence[Mode],
    x0: ArrayLike,
    states: ArrayLike,
    grid: ArrayLike,
    weight: ArrayLike,
    substeps: int = TRACKING_SUBSTEPS,
) -> ModeDurations:
    """Tracking rounding of the relaxed trajectory ``states`` (N + 1, n) at the ``grid``
    (N + 1,) s (see the module): interval k gets the mode whose field, integrated from the
    switched state at ``t_k`` by RK4 with ``substeps`` steps, ends nearest ``states[k + 1]`` in
    ``Σ_j (weight_j + 1) e_j²`` (``weight``: the diagonal of W, (n,)); adjacent equal modes
    merged. The relaxed states are rounded to :data:`WEIGHT_DECIMALS` decimals first."""
    X = np.round(np.asarray(states, dtype=float), WEIGHT_DECIMALS)
    g = np.asarray(grid, dtype=float).reshape(-1)
    if X.ndim != 2 or X.shape[0] != g.size:
        raise ValueError(f"need states (N + 1, n) at the N + 1 grid times, got {X.shape}")
    metric = np.asarray(weight, dtype=float).reshape(-1) + 1.0
    x = np.asarray(x0, dtype=float).reshape(-1).copy()
    chosen = []
    for k in range(g.size - 1):
        h = (g[k + 1] - g[k]) / substeps
        ends = []
        for mode in modes:
            y = x.copy()
            for _ in range(substeps):
                k1 = mode.f(y)
                k2 = mode.f(y + h / 2 * k1)
                k3 = mode.f(y + h / 2 * k2)
                k4 = mode.f(y + h * k3)
                y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            ends.append(y)
        dist = np.array([float(metric @ (y - X[k + 1]) ** 2) for y in ends])
        i = int(np.flatnonzero(dist <= dist.min() * (1.0 + TIE_RTOL))[0])
        chosen.append(i)
        x = ends[i]
    return merge_identical(chosen, np.diff(g))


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
        The rounded schedule (sequence, durations (s)) the kept rounds started from.
    result
        The heuristic's rounds from it (the final sequence, times, cost, rounds).
    construction
        Which rounding gave it: ``sum-up`` or ``tracking``, with its step (s).
    candidates
        J of every candidate, by construction and step.
    """

    rounded: ModeDurations
    result: HeuristicResult
    construction: str = "sum-up"
    candidates: dict[str, float] = field(default_factory=dict)

    @property
    def iterations(self) -> int:
        """Newton iterations over every candidate's rounds."""
        return self.spent[0]

    @property
    def evaluations(self) -> int:
        """Trajectory simulations over every candidate's rounds."""
        return self.spent[1]

    spent: tuple[int, int] = (0, 0)


def rounded_schedule(
    problem: TrackingProblem,
    weights: ArrayLike,
    grid: ArrayLike,
    *,
    step: float,
    options: HeuristicOptions | None = None,
    states: ArrayLike | None = None,
) -> RoundedSchedule:
    """Round the relaxed optimum on grids of about ``step`` and ``step / 2`` seconds, by sum-up
    rounding of its ``weights`` (N, m) and, given its ``states`` (N + 1, n), by tracking
    rounding; optimize and prune each by the heuristic's rounds; keep the lowest J (the first
    candidate in that order unless another is lower by more than a relative 1e-9).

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
    states
        The relaxed optimum's states at the mesh boundaries, for tracking rounding; None: sum-up
        rounding only.
    """
    g = np.asarray(grid, dtype=float).reshape(-1)
    h = float(np.diff(g).mean())
    weight = np.diag(problem.cost.matrix())
    best: RoundedSchedule | None = None
    costs: dict[str, float] = {}
    spent = [0, 0]
    for s in (step, step / 2):
        factor = max(1, round(s / h))
        label = f"{factor * h:g} s"
        coarse_w, coarse_g = coarsen(weights, g, factor)
        starts = {"sum-up": sum_up_rounding(coarse_w, coarse_g)}
        if states is not None:
            X = np.asarray(states, dtype=float)[np.searchsorted(g, coarse_g)]
            starts["tracking"] = tracking_rounding(problem.modes, problem.x0, X, coarse_g, weight)
        for name, rounded in starts.items():
            result = run_heuristic(
                problem, options=options, start=(rounded.sequence, rounded.durations)
            )
            spent[0] += result.iterations
            spent[1] += result.evaluations
            costs[f"{name} {label}"] = result.cost
            if best is None or result.cost < best.result.cost * (1.0 - 1e-9):
                best = RoundedSchedule(rounded, result, f"{name} {label}")
    assert best is not None
    return replace(best, candidates=costs, spent=(spent[0], spent[1]))
