"""Switching-time optimization by a trust-region Newton method with exact Hessians ([10], [15]).

The variables are the mode durations ``δ_i = τ_i − τ_{i−1} ≥ 0`` (i = 1..m) with
``Σ δ_i = tf − t0``; the switching times stay ordered inside ``[t0, tf]`` by construction. A
mode whose duration reaches zero is an *active bound*: the step that reaches it is cut exactly
there (never clipped silently) and recorded in the history; a bound is released when its
Lagrange multiplier says that reopening the mode would lower the cost. On the face defined by
the active bounds, each step solves the trust-region subproblem exactly with the (possibly
indefinite) reduced Hessian. Converged when the reduced gradient is below ``gtol`` and every
active bound's multiplier is non-negative (the KKT conditions).

The exact derivatives are those of the continuous cost; the ratio test compares the model with
the discretized cost, which differs from it by the integration error. Near the optimum the
predicted decrease falls below that error and the ratio says nothing, so an interior Newton
step on a positive-definite face whose predicted decrease is below ``polish`` × J is taken without
the ratio test (unless it raises the cost by more than that). Such steps converge quadratically to
the stationary point of the derivatives, a point fixed by the problem rather than by where the
ratio test happened to stop. Eqs. (N.1)-(N.11) of docs/method/trust-region.md.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .defaults import DEFAULT_STEPS, GTOL, MAX_ITER
from .faces import to_tau
from .newton import Evaluator, Search, Tolerances
from .problem import SwitchingProblem


@dataclass(frozen=True)
class SwitchingResult:
    """Outcome of :func:`optimize_switching_times`.

    Attributes
    ----------
    tau
        Optimized interior switching times (s), shape (m − 1,).
    cost
        J at ``tau``.
    iterations
        Newton iterations taken (accepted or not).
    converged
        Whether the KKT conditions hold to tolerance.
    history
        One dict per iteration: cost, reduced-gradient norm, radius, ratio, accepted, active
        bounds (indices of zero-length modes), step norm.
    evaluations
        Number of trajectory simulations (cost evaluations with or without derivatives).
    message
        Why the iteration stopped.
    gradient
        ∂J/∂τ at ``tau``.
    durations
        Mode durations (s), shape (m,).
    wall_time
        Seconds spent.
    """

    tau: NDArray[np.float64]
    cost: float
    iterations: int
    converged: bool
    history: list[dict[str, Any]]
    evaluations: int
    message: str
    gradient: NDArray[np.float64]
    durations: NDArray[np.float64]
    wall_time: float = 0.0
    initial_cost: float = float("nan")
    active: tuple[int, ...] = field(default_factory=tuple)


def _initial_durations(
    tau0: ArrayLike, t0: float, tf: float, m: int, fixed: Sequence[bool] | None
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The durations of ``tau0`` and the pinned (fixed) modes, both checked."""
    tau = np.asarray(tau0, dtype=float).reshape(-1)
    if tau.size != m - 1:
        raise ValueError(f"need {m - 1} initial switching times, got {tau.size}")
    bounds = np.concatenate([[t0], tau, [tf]])
    delta = np.diff(bounds)
    if np.any(delta < 0):
        raise ValueError("initial switching times must be ordered inside [t0, tf]")
    pinned = np.zeros(m, dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool).copy()
    if pinned.shape != (m,):
        raise ValueError(f"fixed needs one flag per mode ({m}), got {pinned.shape}")
    return delta, pinned


def optimize_switching_times(
    problem: SwitchingProblem,
    tau0: ArrayLike,
    *,
    gtol: float = GTOL,
    ftol: float = 1e-10,
    polish: float = 1e-9,
    collapse: float = 1e-8,
    fixed: Sequence[bool] | None = None,
    max_iter: int = MAX_ITER,
    radius: float | None = None,
    steps: int = DEFAULT_STEPS,
    eta: float = 1e-4,
    cut_radius: bool = False,
) -> SwitchingResult:
    """Minimize J(τ) (eq. 16, squared) over ordered switching times in ``[t0, tf]``.

    Parameters
    ----------
    problem
        The modes, their sequence, the start, the horizon ``[t0, tf]`` and the cost.
    tau0
        Initial interior switching times (s), non-decreasing in ``[t0, tf]``.
    gtol
        Tolerance on the reduced gradient (units of J per second).
    ftol
        Converged also when the Newton decrement ``½ gᵀH⁻¹g`` on the face (H positive definite)
        is below ``ftol`` times the initial cost: the remaining decrease is below what the
        integration resolves. Where that stop happens depends on the path (0 turns it off; the
        heuristic does).
    polish
        Relative predicted decrease below which an interior Newton step is taken without the
        ratio test (see the module docstring).
    fixed
        Optional flag per mode: these modes keep their durations (the switching times around
        a run of fixed modes move together with the free ones before it, or stay where no
        free mode precedes them). Used to re-plan part of a schedule under the cost of more.
    collapse
        A step that leaves a duration below ``collapse × (tf − t0)`` closes that mode (an active
        bound), as a step that would make it negative does.
    max_iter
        Iteration limit.
    steps
        RK4 steps per segment, as in :func:`pipeline.switching.cost.evaluate_switching_cost`.
    radius
        Initial trust radius (s); default a tenth of the horizon.
    eta
        Smallest actual/predicted reduction ratio for accepting a step.
    cut_radius
        After an accepted step cut at a closing mode, shrink the trust radius to at most twice
        the step taken (eq. (N.10a) of docs/method/trust-region.md): on long horizons of
        repeated loops the path otherwise amplifies rounding.
    """
    started = time.perf_counter()
    t0, tf = problem.t0, problem.tf
    tol = Tolerances(gtol, ftol, polish, collapse, eta, float(tf - t0), cut_radius)
    delta, pinned = _initial_durations(tau0, t0, tf, len(problem.sequence), fixed)
    evaluate = Evaluator(problem, steps)
    search = Search(evaluate, delta, pinned, radius, tol)
    message = "iteration limit"
    it = 0
    for it in range(1, max_iter + 1):
        stop = search.iterate(it)
        if stop is not None:
            message = stop
            break
    return SwitchingResult(
        tau=to_tau(search.delta, t0, tf),
        cost=search.ev.cost,
        iterations=it,
        converged=search.converged,
        history=search.history,
        evaluations=evaluate.count,
        message=message,
        gradient=search.ev.gradient,
        durations=search.delta,
        wall_time=time.perf_counter() - started,
        initial_cost=search.initial_cost,
        active=tuple(int(i) for i in np.flatnonzero(search.bound)),
    )
