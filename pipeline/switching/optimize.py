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
ratio test happened to stop.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cost import DEFAULT_STEPS, QuadraticTracking, evaluate_switching_cost
from .modes import Mode
from .trust_region import solve_trust_region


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


def _to_tau(delta: NDArray[np.float64], t0: float, tf: float) -> NDArray[np.float64]:
    """Switching times from durations (rounding of the cumulative sum kept inside [t0, tf])."""
    tau = np.maximum.accumulate(t0 + np.cumsum(delta)[:-1]) if delta.size > 1 else np.zeros(0)
    return np.asarray(np.clip(tau, t0, tf))


def _face_basis(free: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Orthonormal basis (m, f − 1) of {p : Σp = 0, p_i = 0 for bound i}: the Helmert basis of the
    sum-zero subspace of the f free coordinates, column k ∝ (1, …, 1, −k, 0, …) (closed form, so
    the face does not depend on a factorization's rounding)."""
    idx = np.flatnonzero(free)
    m = free.size
    f = idx.size
    if f <= 1:
        return np.zeros((m, 0))
    k = np.arange(1, f, dtype=float)
    Zf = np.triu(np.ones((f, f - 1)))
    Zf[np.arange(1, f), np.arange(f - 1)] = -k
    Zf /= np.sqrt(k * (k + 1.0))
    Z = np.zeros((m, f - 1))
    Z[idx] = Zf
    return Z


def _duration_derivatives(
    grad: NDArray[np.float64], hess: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gradient (m,) and Hessian (m, m) in the durations δ from those in the times τ (m − 1).

    ``τ_k = t0 + Σ_{i ≤ k} δ_i``, so ``∂J/∂δ_i = Σ_{k ≥ i} ∂J/∂τ_k`` and
    ``∂²J/∂δ_i∂δ_j = Σ_{k ≥ i, l ≥ j} ∂²J/∂τ_k∂τ_l``: reversed cumulative sums, O(m²) rather than
    the O(m³) of the products with the map's matrix (the last duration does not move τ).
    """
    m = grad.size + 1
    g = np.zeros(m)
    Hd = np.zeros((m, m))
    if m > 1:
        g[:-1] = np.cumsum(grad[::-1])[::-1]
        Hd[:-1, :-1] = np.cumsum(np.cumsum(hess[::-1, ::-1], axis=0), axis=1)[::-1, ::-1]
    return g, Hd


def _newton_decrement(g: NDArray[np.float64], H: NDArray[np.float64]) -> float:
    """``½ gᵀH⁻¹g`` when H is positive definite, else infinity."""
    if g.size == 0:
        return 0.0
    try:
        c = np.linalg.cholesky(0.5 * (H + H.T))
    except np.linalg.LinAlgError:
        return float("inf")
    y = np.linalg.solve(c, g)
    return 0.5 * float(y @ y)


def _feasible_fraction(
    delta: NDArray[np.float64], p: NDArray[np.float64], free: NDArray[np.bool_], tol: float
) -> tuple[float, int]:
    """``(α, i)``: the fraction of step p that keeps every duration ≥ 0 and the mode it closes
    (−1 for none). A step that leaves a free duration within ``tol`` (s) of zero closes it too,
    so that whether a mode closes does not hang on the last bits of a step landing on the
    bound."""
    alpha, hit = 1.0, -1
    for i in np.flatnonzero(free & (p < 0)):
        a = -delta[i] / p[i]
        if a < alpha or (hit < 0 and delta[i] + p[i] <= tol):
            alpha, hit = float(min(a, 1.0)), int(i)
    return alpha, hit


def _curvature_release(
    delta: NDArray[np.float64],
    g: NDArray[np.float64],
    Hd: NDArray[np.float64],
    bound: NDArray[np.bool_],
    pinned: NDArray[np.bool_],
    reopened: NDArray[np.int64],
    radius: float,
    tol: float,
    orient: NDArray[np.float64],
) -> tuple[list[int], float] | None:
    """At a first-order KKT point, the closed modes whose reopening the second-order model says
    pays most: ``(mode, predicted decrease)``, or None.

    A mode closed by a step keeps a non-negative multiplier at an indefinite point even where
    opening it again along a direction of negative curvature lowers the cost; the multiplier test
    cannot see that. For each closed mode (reopened fewer than twice, against cycling), the
    trust-region step of radius ``radius`` on the face with that mode (or that adjacent pair of
    closed modes) free is solved; it qualifies if the step opens it (beyond ``tol`` s).
    Returns ``(modes, predicted decrease)`` of the best, or None."""
    best: tuple[list[int], float] | None = None
    closed = np.flatnonzero(bound & (reopened < 2))
    # single modes, and adjacent pairs (two neighbours closed together reopen only together: with
    # one of them closed, opening the other merges it with a like neighbour)
    groups = [[int(i)] for i in closed] + [
        [int(i), int(i) + 1] for i in closed if int(i) + 1 in set(closed.tolist())
    ]
    for group in groups:
        free = ~bound & ~pinned
        free[group] = True
        Z = _face_basis(free)
        if Z.shape[1] == 0:
            continue
        sub = solve_trust_region(Z.T @ g, Z.T @ Hd @ Z, radius, orient=Z.T @ orient)
        p = Z @ sub.p
        if np.any(p[group] <= tol):
            continue
        others = free.copy()
        others[group] = False
        alpha, _ = _feasible_fraction(delta, p, others, 0.0)
        pred = -(alpha * float(g @ p) + 0.5 * alpha**2 * float(p @ Hd @ p))
        if best is None or pred > best[1]:
            best = (group, pred)
    return best


def optimize_switching_times(
    modes: Sequence[Mode],
    sequence: Sequence[int],
    x0: ArrayLike,
    t0: float,
    tf: float,
    tau0: ArrayLike,
    cost: QuadraticTracking,
    *,
    gtol: float = 1e-8,
    ftol: float = 1e-10,
    polish: float = 1e-9,
    collapse: float = 1e-8,
    fixed: Sequence[bool] | None = None,
    max_iter: int = 100,
    radius: float | None = None,
    steps: int = DEFAULT_STEPS,
    eta: float = 1e-4,
) -> SwitchingResult:
    """Minimize J(τ) (eq. 16, squared) over ordered switching times in ``[t0, tf]``.

    Parameters
    ----------
    modes, sequence, x0, t0, tf, cost, steps
        As in :func:`pipeline.switching.cost.switching_cost`.
    tau0
        Initial interior switching times, non-decreasing in ``[t0, tf]``.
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
    radius
        Initial trust radius (s); default a tenth of the horizon.
    eta
        Smallest actual/predicted reduction ratio for accepting a step.
    """
    started = time.perf_counter()
    T = float(tf - t0)
    tau = np.asarray(tau0, dtype=float).reshape(-1)
    m = len(sequence)
    if tau.size != m - 1:
        raise ValueError(f"need {m - 1} initial switching times, got {tau.size}")
    bounds = np.concatenate([[t0], tau, [tf]])
    delta = np.diff(bounds)
    if np.any(delta < 0):
        raise ValueError("initial switching times must be ordered inside [t0, tf]")
    pinned = np.zeros(m, dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool).copy()
    if pinned.shape != (m,):
        raise ValueError(f"fixed needs one flag per mode ({m}), got {pinned.shape}")
    bound = (delta <= 0.0) & ~pinned
    delta[bound] = 0.0
    # a fixed direction in duration space that settles the trust region's hard case
    orient = np.arange(1.0, m + 1.0) - 0.5 * (m + 1.0)
    reopened = np.zeros(m, dtype=int)  # releases by the curvature test, per mode
    just_reopened = False
    eager = False
    evals = 0

    def evaluate(d: NDArray[np.float64], order: int) -> Any:
        nonlocal evals
        evals += 1
        return evaluate_switching_cost(
            modes, sequence, x0, t0, tf, _to_tau(d, t0, tf), cost, order=order, steps=steps
        )

    ev = evaluate(delta, 2)
    initial_cost = ev.cost
    rad = 0.1 * T if radius is None else float(radius)
    history: list[dict[str, Any]] = []
    converged = False
    message = "iteration limit"
    it = 0
    for it in range(1, max_iter + 1):
        g, Hd = _duration_derivatives(ev.gradient, ev.hessian)
        free = ~bound & ~pinned
        # multipliers of the active bounds: g = μ·1 + λ on the face, λ_i ≥ 0 at bound i
        mu = float(np.mean(g[free])) if free.any() else 0.0
        lam = np.where(bound, g - mu, 0.0)
        release = np.flatnonzero(bound & (lam < -gtol))
        Z = _face_basis(free)
        gz = Z.T @ g
        gnorm = float(np.linalg.norm(gz))
        record: dict[str, Any] = {
            "iteration": it,
            "cost": ev.cost,
            "gradient_norm": gnorm,
            "radius": rad,
            "active": [int(i) for i in np.flatnonzero(bound)],
        }
        Hz = Z.T @ Hd @ Z
        decrement = _newton_decrement(gz, Hz)
        record["newton_decrement"] = decrement
        first_order = gnorm <= gtol or decrement <= ftol * max(initial_cost, 1e-300)
        if just_reopened:  # step along what the second-order test saw until a step is taken
            first_order = False
        if release.size == 0 and first_order and bound.any():
            reopen = _curvature_release(
                delta, g, Hd, bound, pinned, reopened, 0.1 * T, collapse * T, orient
            )
            if reopen is not None and reopen[1] > polish * abs(ev.cost):
                bound[reopen[0]] = False
                reopened[reopen[0]] += 1
                rad = max(rad, 0.1 * T)
                just_reopened = True
                names = " and ".join(str(i) for i in reopen[0])
                record.update(
                    accepted=False,
                    ratio=None,
                    step=0.0,
                    event=f"released bound on mode {names} (second-order test)",
                )
                history.append(record)
                continue
        if release.size == 0 and first_order:
            converged = True
            message = (
                "KKT conditions hold"
                if gnorm <= gtol
                else "Newton decrement below ftol × initial cost"
            )
            record.update(accepted=False, ratio=None, step=0.0, event="converged")
            history.append(record)
            break
        if gnorm <= gtol and release.size:
            worst = int(release[np.argmin(lam[release])])
            bound[worst] = False
            record.update(
                accepted=False, ratio=None, step=0.0, event=f"released bound on mode {worst}"
            )
            history.append(record)
            continue
        sub = solve_trust_region(gz, Hz, rad, orient=Z.T @ orient)
        p = Z @ sub.p
        if not np.all(np.isfinite(p)):  # a failed subproblem: no step, a smaller region
            rad *= 0.25
            record.update(accepted=False, ratio=None, step=0.0, event="no finite step")
            history.append(record)
            if rad < 1e-14 * T:
                message = "trust region collapsed"
                break
            continue
        alpha, hit = _feasible_fraction(delta, p, free, collapse * T)
        trial = delta + alpha * p
        if hit >= 0:
            trial[hit] = 0.0
        trial = np.maximum(trial, 0.0)
        trial[free] += (T - trial.sum()) / max(int(free.sum()), 1)  # keep Σδ = T exactly
        trial = np.maximum(trial, 0.0)
        pred = -(alpha * float(g @ p) + 0.5 * alpha**2 * float(p @ Hd @ p))
        # the cost alone decides, derivatives only where accepted; after a step the model
        # predicted well the next is likely accepted too, and its derivatives come at once
        new = evaluate(trial, 2 if eager else 0)
        actual = ev.cost - new.cost
        ratio = actual / pred if pred > 0 else (1.0 if actual >= 0 else -1.0)
        step_norm = alpha * float(np.linalg.norm(p))
        floor = polish * abs(ev.cost)
        # an interior Newton step on a positive-definite face whose predicted decrease is below
        # what the discretized cost resolves: taken without the ratio test
        polishing = (
            not sub.on_boundary and np.isfinite(decrement) and hit < 0 and 0.0 < pred <= floor
        )
        if polishing:
            accepted = actual >= -floor
        else:
            if ratio < 0.25:
                rad = 0.25 * max(step_norm, 1e-3 * rad)
            elif ratio > 0.75 and step_norm >= 0.99 * rad:
                rad = min(2.0 * rad, T)
            accepted = ratio > eta and actual >= 0
        event = "polish" if polishing else ""
        if accepted and hit >= 0:
            event = f"mode {hit} collapsed"
        record.update(accepted=bool(accepted), ratio=float(ratio), step=step_norm, event=event)
        history.append(record)
        eager = bool(accepted and ratio > 0.75)
        if accepted:
            just_reopened = False
            delta, ev = trial, (new if new.hessian.shape[0] == m - 1 else evaluate(trial, 2))
            if hit >= 0:
                bound[hit] = True
            bound |= (delta <= 0.0) & ~pinned
        if rad < 1e-14 * T:
            message = "trust region collapsed"
            break
        if accepted and step_norm < 1e-14 * T:
            message = "no further progress"
            break
    return SwitchingResult(
        tau=_to_tau(delta, t0, tf),
        cost=ev.cost,
        iterations=it,
        converged=converged,
        history=history,
        evaluations=evals,
        message=message,
        gradient=ev.gradient,
        durations=delta,
        wall_time=time.perf_counter() - started,
        initial_cost=initial_cost,
        active=tuple(int(i) for i in np.flatnonzero(bound)),
    )
