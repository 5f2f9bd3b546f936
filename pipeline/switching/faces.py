"""The optimizer's variables: mode durations on the faces of their bounds ``δ_i ≥ 0``.

The switching-time optimizer (:mod:`pipeline.switching.optimize`) works on the durations
``δ_i = τ_i − τ_{i−1}`` (i = 1..m) with ``Σ δ_i = tf − t0``. A mode at duration zero is an active
bound; the free durations span a *face*. Here: times from durations and back, the face's basis,
the derivatives in durations, the Newton decrement, the fraction of a step that keeps every
duration non-negative and the trial durations (eqs. (N.1)-(N.3) and (N.9)-(N.11) of
docs/method/trust-region.md).

Compiled (numba) but the basis: an iteration's work on a face of a few modes was mostly numpy's
dispatch. The products, factorizations and sums are numpy's to the bit: the same BLAS and LAPACK
routines on the same layouts (``ddot``, ``dgemv``, ``dpotrf``, ``dgesv``), cumulative
sums in numpy's order and sums by its pairwise summation
(:func:`pipeline.switching.trust_region.pairwise_sum`).
"""

from __future__ import annotations

import functools

import numba
import numpy as np
from numba.np.linalg import _LAPACK
from numpy.typing import NDArray

from ..numba_cache import use_numba_cache
from .trust_region import matvec, pairwise_sum, subproblem, vector_norm

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

Array = NDArray[np.float64]
Flags = NDArray[np.bool_]

#: LAPACK's ``dpotrf`` as numba calls it (numba's own ``cholesky`` factors the upper triangle).
_POTRF = _LAPACK().numba_xxpotrf(numba.float64)  # type: ignore[no-untyped-call]


@numba.njit(cache=True)
def to_tau(delta: Array, t0: float, tf: float) -> Array:
    """Switching times from durations (rounding of the cumulative sum kept inside [t0, tf])."""
    m = delta.size
    tau = np.zeros(max(m - 1, 0))
    acc, top = 0.0, -np.inf
    for i in range(m - 1):
        acc = delta[0] if i == 0 else acc + delta[i]  # numpy's cumsum
        top = max(top, t0 + acc)  # its running maximum
        tau[i] = min(max(top, t0), tf)
    return tau


@numba.njit(cache=True)
def time_bounds(delta: Array, t0: float, tf: float) -> Array:
    """``[t0, τ_1, …, τ_{m−1}, tf]`` from the durations (:func:`to_tau`)."""
    out = np.empty(delta.size + 1)
    out[0], out[-1] = t0, tf
    out[1:-1] = to_tau(delta, t0, tf)
    return out


def face_basis(free: Flags) -> Array:
    """Orthonormal basis (m, f − 1) of {p : Σp = 0, p_i = 0 for bound i}: the Helmert basis of the
    sum-zero subspace of the f free coordinates, column k ∝ (1, …, 1, −k, 0, …) (closed form, so
    the face does not depend on a factorization's rounding). Read-only: kept for the next call
    with the same free coordinates (an optimization stays on a face for many iterations)."""
    return _face_basis(np.asarray(free, dtype=bool).tobytes())


@functools.lru_cache(maxsize=32)
def _face_basis(free_bytes: bytes) -> Array:
    """:func:`face_basis` of the free flags as bytes."""
    free = np.frombuffer(free_bytes, dtype=bool)
    idx = np.flatnonzero(free)
    m = free.size
    f = idx.size
    if f <= 1:
        empty = np.zeros((m, 0))
        empty.setflags(write=False)
        return empty
    k = np.arange(1, f, dtype=float)
    Zf = np.triu(np.ones((f, f - 1)))
    Zf[np.arange(1, f), np.arange(f - 1)] = -k
    Zf /= np.sqrt(k * (k + 1.0))
    Z = np.zeros((m, f - 1))
    Z[idx] = Zf
    Z.setflags(write=False)
    return Z


@numba.njit(cache=True)
def duration_derivatives(grad: Array, hess: Array) -> tuple[Array, Array]:
    """Gradient (m,) and Hessian (m, m) in the durations δ from those in the times τ (m − 1).

    ``τ_k = t0 + Σ_{i ≤ k} δ_i``, so ``∂J/∂δ_i = Σ_{k ≥ i} ∂J/∂τ_k`` and
    ``∂²J/∂δ_i∂δ_j = Σ_{k ≥ i, l ≥ j} ∂²J/∂τ_k∂τ_l``: reversed cumulative sums (rows first, then
    columns), O(m²) rather than the O(m³) of the products with the map's matrix (the last
    duration does not move τ).
    """
    K = grad.size
    g = np.zeros(K + 1)
    Hd = np.zeros((K + 1, K + 1))
    for i in range(K - 1, -1, -1):
        g[i] = grad[i] if i == K - 1 else g[i + 1] + grad[i]
    rows = np.empty((K, K))
    for i in range(K - 1, -1, -1):
        for j in range(K):
            rows[i, j] = hess[i, j] if i == K - 1 else rows[i + 1, j] + hess[i, j]
    for i in range(K):
        for j in range(K - 1, -1, -1):
            Hd[i, j] = rows[i, j] if j == K - 1 else Hd[i, j + 1] + rows[i, j]
    return g, Hd


@numba.njit(cache=True)
def newton_decrement(g: Array, H: Array) -> float:
    """``½ gᵀH⁻¹g`` when H is positive definite, else infinity: ``‖L⁻¹g‖²/2`` with L the lower
    Cholesky factor of H's symmetric part, factored as numpy's ``cholesky`` does (``dpotrf`` on
    the lower triangle in column order) and solved as its ``solve`` does (``dgesv``)."""
    n = g.size
    if n == 0:
        return 0.0
    c = np.asfortranarray(0.5 * (H + H.T))
    if _POTRF(ord("d"), ord("L"), n, c.ctypes, n) != 0:  # not positive definite
        return np.inf
    for j in range(n):
        c[:j, j] = 0.0
    y = np.linalg.solve(c, g)
    return 0.5 * float(np.dot(y, y))


@numba.njit(cache=True)
def face_derivatives(
    grad: Array, hess: Array, bound: Flags, pinned: Flags, Z: Array
) -> tuple[Array, Array, Flags, Array, Array, float]:
    """The derivatives on the face of the active bounds, from those in the times:
    ``(g, Hd, free, λ, Zᵀg, ‖Zᵀg‖)`` with g, Hd in the durations, the free modes, the active
    bounds' multipliers λ (``g = μ·1 + λ`` on the face, eq. (N.4)) and the reduced gradient on
    the basis Z of the face (:func:`face_basis`). The reduced Hessian ``ZᵀHdZ`` is the caller's
    (numpy's ``dgemm`` and numba's differ in the last bits on faces of a hundred modes)."""
    g, Hd = duration_derivatives(grad, hess)
    free = ~bound & ~pinned
    n_free = int(np.count_nonzero(free))
    mu = pairwise_sum(g[free]) / n_free if n_free else 0.0
    lam = np.where(bound, g - mu, 0.0)
    if Z.shape[1] == 0:
        return g, Hd, free, lam, np.zeros(0), 0.0
    gz = matvec(Z.T, g)
    return g, Hd, free, lam, gz, vector_norm(gz)


@numba.njit(cache=True)
def feasible_fraction(delta: Array, p: Array, free: Flags, tol: float) -> tuple[float, int]:
    """``(α, i)``: the fraction of step p that keeps every duration ≥ 0 and the mode it closes
    (−1 for none). A step that leaves a free duration within ``tol`` (s) of zero closes it too,
    so that whether a mode closes does not hang on the last bits of a step landing on the
    bound."""
    alpha, hit = 1.0, -1
    for i in range(p.size):
        if not (free[i] and p[i] < 0):
            continue
        a = -delta[i] / p[i]
        if a < alpha or (hit < 0 and delta[i] + p[i] <= tol):
            alpha, hit = min(a, 1.0), i
    return alpha, hit


@numba.njit(cache=True)
def predicted_decrease(alpha: float, g: Array, Hd: Array, p: Array) -> float:
    """The quadratic model's decrease ``−(α gᵀp + ½ α² pᵀHp)`` along the step ``α p``."""
    return -(alpha * float(np.dot(g, p)) + 0.5 * alpha**2 * float(np.dot(p @ Hd, p)))


@numba.njit(cache=True)
def trial_durations(delta: Array, p: Array, alpha: float, hit: int, free: Flags, T: float) -> Array:
    """``δ + αp``, the mode ``hit`` closed exactly, kept ≥ 0 and summing to T exactly."""
    trial = delta + alpha * p
    if hit >= 0:
        trial[hit] = 0.0
    trial = np.maximum(trial, 0.0)
    n_free = max(int(np.count_nonzero(free)), 1)
    trial[free] += (T - pairwise_sum(trial)) / n_free  # keep Σδ = T exactly
    return np.maximum(trial, 0.0)


@numba.njit(cache=True)
def face_step(
    delta: Array,
    Z: Array,
    gz: Array,
    Hz: Array,
    radius: float,
    orient: Array,
    free: Flags,
    g: Array,
    Hd: Array,
    collapse: float,
    T: float,
) -> tuple[bool, bool, int, Array, float, float]:
    """The trust-region step on the face of basis Z: the subproblem of the reduced gradient and
    Hessian ``gz``, ``Hz`` in ``radius`` (hard case oriented by ``orient``,
    :func:`pipeline.switching.trust_region.subproblem`), its step ``p = Z pz`` in the durations
    cut where it closes a mode (eqs. (N.9)-(N.11); a duration left below ``collapse`` (s)
    closes too): ``(on the boundary, finite, closed mode, trial durations, predicted decrease,
    ‖αp‖)``."""
    pz, _, _, on_boundary = subproblem(gz, Hz, radius, orient, True)
    p = Z @ pz if Z.shape[1] else np.zeros(delta.size)
    if not np.isfinite(p).all():
        return on_boundary, False, -1, delta.copy(), 0.0, 0.0
    alpha, hit = feasible_fraction(delta, p, free, collapse)
    trial = trial_durations(delta, p, alpha, hit, free, T)
    pred = predicted_decrease(alpha, g, Hd, p)
    return on_boundary, True, hit, trial, pred, alpha * vector_norm(p)
