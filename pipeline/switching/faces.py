"""The optimizer's variables: mode durations on the faces of their bounds ``δ_i ≥ 0``.

The switching-time optimizer (:mod:`pipeline.switching.optimize`) works on the durations
``δ_i = τ_i − τ_{i−1}`` (i = 1..m) with ``Σ δ_i = tf − t0``. A mode at duration zero is an active
bound; the free durations span a *face*. Here: times from durations and back, the face's basis,
the derivatives in durations, the Newton decrement and the fraction of a step that keeps every
duration non-negative (eqs. (N.1)-(N.3) and (N.9)-(N.11) of docs/method/trust-region.md).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray


def to_tau(delta: NDArray[np.float64], t0: float, tf: float) -> NDArray[np.float64]:
    """Switching times from durations (rounding of the cumulative sum kept inside [t0, tf])."""
    tau = np.maximum.accumulate(t0 + delta.cumsum()[:-1]) if delta.size > 1 else np.zeros(0)
    return np.minimum(np.maximum(tau, t0), tf)  # np.clip, without its dispatch


def face_basis(free: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Orthonormal basis (m, f − 1) of {p : Σp = 0, p_i = 0 for bound i}: the Helmert basis of the
    sum-zero subspace of the f free coordinates, column k ∝ (1, …, 1, −k, 0, …) (closed form, so
    the face does not depend on a factorization's rounding). Read-only: kept for the next call
    with the same free coordinates (an optimization stays on a face for many iterations)."""
    return _face_basis(np.asarray(free, dtype=bool).tobytes())


@functools.lru_cache(maxsize=32)
def _face_basis(free_bytes: bytes) -> NDArray[np.float64]:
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


class DurationDerivatives(NamedTuple):
    """Gradient (m,) and Hessian (m, m) of J in the durations."""

    gradient: NDArray[np.float64]
    hessian: NDArray[np.float64]


def duration_derivatives(
    grad: NDArray[np.float64], hess: NDArray[np.float64]
) -> DurationDerivatives:
    """Gradient (m,) and Hessian (m, m) in the durations δ from those in the times τ (m − 1).

    ``τ_k = t0 + Σ_{i ≤ k} δ_i``, so ``∂J/∂δ_i = Σ_{k ≥ i} ∂J/∂τ_k`` and
    ``∂²J/∂δ_i∂δ_j = Σ_{k ≥ i, l ≥ j} ∂²J/∂τ_k∂τ_l``: reversed cumulative sums, O(m²) rather than
    the O(m³) of the products with the map's matrix (the last duration does not move τ).
    """
    m = grad.size + 1
    g = np.zeros(m)
    Hd = np.zeros((m, m))
    if m > 1:
        # the methods rather than np.cumsum (the same accumulation without its dispatch)
        g[:-1] = grad[::-1].cumsum()[::-1]
        Hd[:-1, :-1] = hess[::-1, ::-1].cumsum(axis=0).cumsum(axis=1)[::-1, ::-1]
    return DurationDerivatives(g, Hd)


def newton_decrement(g: NDArray[np.float64], H: NDArray[np.float64]) -> float:
    """``½ gᵀH⁻¹g`` when H is positive definite, else infinity."""
    if g.size == 0:
        return 0.0
    try:
        c = np.linalg.cholesky(0.5 * (H + H.T))
    except np.linalg.LinAlgError:
        return float("inf")
    y = np.linalg.solve(c, g)
    return 0.5 * float(y @ y)


class FeasibleFraction(NamedTuple):
    """The fraction ``alpha`` of a step that keeps every duration ≥ 0, and the mode ``hit`` it
    closes (−1 for none)."""

    alpha: float
    hit: int


def feasible_fraction(
    delta: NDArray[np.float64], p: NDArray[np.float64], free: NDArray[np.bool_], tol: float
) -> FeasibleFraction:
    """``(α, i)``: the fraction of step p that keeps every duration ≥ 0 and the mode it closes
    (−1 for none). A step that leaves a free duration within ``tol`` (s) of zero closes it too,
    so that whether a mode closes does not hang on the last bits of a step landing on the
    bound."""
    alpha, hit = 1.0, -1
    for i in (free & (p < 0)).nonzero()[0]:
        a = -delta[i] / p[i]
        if a < alpha or (hit < 0 and delta[i] + p[i] <= tol):
            alpha, hit = float(min(a, 1.0)), int(i)
    return FeasibleFraction(alpha, hit)


def predicted_decrease(
    alpha: float, g: NDArray[np.float64], Hd: NDArray[np.float64], p: NDArray[np.float64]
) -> float:
    """The quadratic model's decrease ``−(α gᵀp + ½ α² pᵀHp)`` along the step ``α p``."""
    return -(alpha * float(g @ p) + 0.5 * alpha**2 * float(p @ Hd @ p))
