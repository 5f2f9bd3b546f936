"""The trust-region subproblem ``min gᵀp + ½ pᵀHp, ‖p‖ ≤ Δ`` solved exactly ([15], sec. 4.3).

H may be indefinite. With ``H = Q Λ Qᵀ`` the solution is ``p(λ) = −(H + λI)⁻¹ g`` for the
``λ ≥ max(0, −λ_min)`` with ``‖p(λ)‖ = Δ`` (or λ = 0 if the Newton step is interior); in the
"hard case" (g orthogonal to the eigenvectors of λ_min) a multiple of such an eigenvector is added
to reach the boundary. Eqs. (N.5)-(N.8) of docs/method/trust-region.md.

Compiled (numba): the optimizer solves one subproblem per iteration on faces of one to a few
hundred variables, where numpy's dispatch on small arrays was most of the time. The compiled
code makes the same LAPACK and BLAS calls as numpy (``dsyevd`` for the eigendecomposition,
``ddot`` and ``dgemv`` for the products) and sums as numpy's pairwise summation does
(:func:`pairwise_sum`), so that a step does not depend on which of the two computed it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from ..numba_cache import use_numba_cache

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrustRegionStep:
    """The subproblem's solution ``p``, its multiplier λ, the model decrease and whether the step
    lies on the boundary."""

    p: Array
    lam: float
    predicted: float
    on_boundary: bool


#: g's share on the eigenspace of λ_min below which the subproblem is treated as the hard case.
HARD_CASE = 1e-8


@numba.njit(cache=True)
def _block(a: Array, lo: int, n: int) -> float:
    """numpy's sum of ``a[lo:lo + n]``, n ≤ 128: sequential below 8 terms, else eight
    interleaved partial sums and the rest."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r = a[lo : lo + 8].copy()
    i = 8
    while i < n - n % 8:
        for j in range(8):
            r[j] += a[lo + i + j]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    for k in range(i, n):
        res += a[lo + k]
    return float(res)


@numba.njit(cache=True)
def _half(n: int) -> int:
    """Where numpy's pairwise summation splits n > 128 terms: half, a multiple of 8."""
    return n // 2 - (n // 2) % 8


@numba.njit(cache=True)
def pairwise_sum(a: Array) -> float:
    """``a.sum()`` of a 1-D array to the bit: numpy's pairwise summation (blocks of at most
    128 terms, :func:`_block`, summed as a binary tree of halves, :func:`_half`), the tree
    walked with a stack of (start, length, partial sum of the left half) rather than by
    recursion, which numba's cache does not load."""
    v = np.ascontiguousarray(a)
    starts = np.empty(64, np.int64)
    lengths = np.empty(64, np.int64)
    lefts = np.zeros(64)
    has_left = np.zeros(64, np.bool_)  # whether the frame's left half is summed (in lefts)
    top = 0
    starts[0], lengths[0] = 0, v.size
    while True:
        if lengths[top] > 128:  # a fresh frame: descend into its left half
            starts[top + 1], lengths[top + 1] = starts[top], _half(lengths[top])
            top += 1
            has_left[top] = False
            continue
        result = _block(v, starts[top], lengths[top])
        while True:  # a subtree is summed: combine it with its parents
            if top == 0:
                return result
            top -= 1
            if not has_left[top]:  # it was the left half: the right half next
                lefts[top], has_left[top] = result, True
                n2 = _half(lengths[top])
                starts[top + 1], lengths[top + 1] = starts[top] + n2, lengths[top] - n2
                top += 1
                has_left[top] = False
                break
            result = lefts[top] + result


@numba.njit(cache=True)
def vector_norm(v: Array) -> float:
    """The Euclidean norm of a real vector: ``np.linalg.norm(v)`` to the bit (the same BLAS
    ``v·v`` and a correctly rounded square root)."""
    if v.size == 0:
        return 0.0
    w = np.ascontiguousarray(v)
    return float(np.sqrt(np.dot(w, w)))


@numba.njit(cache=True)
def matvec(A: Array, x: Array) -> Array:
    """``A @ x`` as numpy's ``matmul`` computes it: BLAS ``ddot`` when A has one row (numpy takes
    a 1 × n product for a dot product), else ``dgemv``."""
    if A.shape[0] == 1:
        return np.array([np.dot(np.ascontiguousarray(A[0]), x)])
    return A @ x


@numba.njit(cache=True)
def _hard_direction(V: Array, orient: Array, oriented: bool) -> Array:
    """A unit vector of the eigenspace spanned by the columns of V, fixed by the problem rather
    than by the eigensolver's arbitrary basis and signs: the projection of ``orient`` on it (if
    ``oriented``), or else its first basis vector with its largest component positive."""
    if oriented:
        u = V @ matvec(V.T, orient)
        nu = vector_norm(u)
        if nu > 1e-6 * vector_norm(orient):
            return u / nu
    v = V[:, 0].copy()
    return v if v[np.argmax(np.abs(v))] > 0 else -v


@numba.njit(cache=True)
def _model(g: Array, Hs: Array, p: Array) -> float:
    """The model ``gᵀp + ½ pᵀHp``."""
    return float(np.dot(g, p) + 0.5 * np.dot(p @ Hs, p))


@numba.njit(cache=True)
def _hard_case(
    g: Array,
    Hs: Array,
    evals: Array,
    Q: Array,
    gq: Array,
    radius: float,
    orient: Array,
    oriented: bool,
) -> tuple[bool, Array, float, float]:
    """The step of the hard case (or as good as): ``(applies, p, λ, predicted decrease)``."""
    n = g.size
    lmin = evals[0]
    scale = max(np.abs(evals).max(), 1e-300)
    lo = max(0.0, -lmin)
    small = np.abs(evals - lmin) <= 1e-10 * scale
    g_on_min = vector_norm(gq[small])
    none = (False, np.zeros(n), 0.0, 0.0)
    # the hard case, or as good as: g's share on that eigenspace is below HARD_CASE, or so small
    # that the multiplier it asks for, −λ_min + |g_min|/Δ, is −λ_min to rounding
    if not (
        g_on_min <= HARD_CASE * max(vector_norm(g), 1e-300) or g_on_min <= 1e-12 * scale * radius
    ):
        return none
    # hard case candidate: p(λ = −λ_min) with the small components removed
    pq = np.zeros(n)
    for i in range(n):
        if not small[i]:
            pq[i] = -gq[i] / (evals[i] + lo)
    norm = vector_norm(pq)
    if norm > radius:
        return none
    tau = np.sqrt(max(radius**2 - norm**2, 0.0))
    V = np.asfortranarray(Q[:, np.flatnonzero(small)])  # column order, as numpy's Q[:, small]
    if g_on_min > HARD_CASE * vector_norm(g):
        # g's share there is no rounding noise (only tiny): it says which way is down
        down = -(V @ matvec(V.T, g))
        direction = down / vector_norm(down)
    else:
        direction = _hard_direction(V, orient, oriented)
    p = Q @ pq + tau * direction
    return True, p, lo, -_model(g, Hs, p)


@numba.njit(cache=True)
def _secular(
    g: Array, Hs: Array, evals: Array, Q: Array, gq: Array, radius: float
) -> tuple[Array, float, float]:
    """The boundary step ``(p, λ, predicted decrease)``: the root of the secular equation
    φ(λ) = 1/Δ − 1/‖p(λ)‖ = 0 on (lo, hi]: φ decreases from 1/Δ (or a positive value) to
    negative; safeguarded Newton (Moré-Sorensen) with bisection."""
    lmin = evals[0]
    scale = max(np.abs(evals).max(), 1e-300)
    lo = max(0.0, -lmin)
    gnorm = vector_norm(g)
    left = lo
    # hi > lo by more than rounding, so that p(λ) stays finite on (lo, hi] (a tiny gradient
    # with negative curvature would otherwise put hi on the pole at −λ_min)
    hi = lo + max(gnorm / radius, 1e-12 * scale) + 1e-300
    while vector_norm(-(gq / (evals + hi))) > radius:  # guarantee φ(hi) ≤ 0
        hi = 2.0 * hi + 1e-300
    lam = hi
    gq2 = gq**2
    for _ in range(200):
        shifted = evals + lam
        pq = -(gq / shifted)  # p(λ) in the eigenbasis
        norm = vector_norm(pq)
        phi = 1.0 / radius - 1.0 / norm
        if abs(norm - radius) <= 1e-12 * radius:
            break
        if phi > 0:  # step longer than Δ: λ too small
            left = lam
        else:
            hi = lam
        dnorm = -pairwise_sum(gq2 / shifted**3.0) / norm  # d‖p‖/dλ (libm pow, as numpy)
        dphi = dnorm / norm**2
        newton = lam - phi / dphi if dphi != 0 else np.inf
        lam = newton if left < newton < hi else 0.5 * (left + hi)
        if hi - left <= 1e-15 * max(1.0, abs(hi)):
            break
    p = Q @ -(gq / (evals + lam))
    return p, lam, -_model(g, Hs, p)


@numba.njit(cache=True)
def subproblem(
    g: Array, H: Array, radius: float, orient: Array, oriented: bool
) -> tuple[Array, float, float, bool]:
    """:func:`solve_trust_region` as ``(p, λ, predicted decrease, on the boundary)``, for
    compiled callers; ``orient`` is used only if ``oriented``."""
    n = g.size
    if n == 0:
        return np.zeros(0), 0.0, 0.0, False
    Hs = 0.5 * (H + H.T)
    evals, Qf = np.linalg.eigh(Hs)
    Q = np.ascontiguousarray(Qf)
    gq = matvec(Q.T, g)
    scale = max(np.abs(evals).max(), 1e-300)
    if evals[0] > 1e-12 * scale:
        pq = -(gq / evals)
        if vector_norm(pq) <= radius:
            p = Q @ pq
            return p, 0.0, -_model(g, Hs, p), False
    hard, p, lam, pred = _hard_case(g, Hs, evals, Q, gq, radius, orient, oriented)
    if not hard:
        p, lam, pred = _secular(g, Hs, evals, Q, gq, radius)
    return p, lam, pred, True


def solve_trust_region(
    g: Array,
    H: Array,
    radius: float,
    *,
    orient: Array | None = None,
) -> TrustRegionStep:
    """Exact solution of the trust-region subproblem (dense, for a few hundred variables).

    In the hard case the step's component along the eigenspace of λ_min is any vector of that
    space of the right length; ``orient`` (a vector of the same space as g) picks it: the
    projection of ``orient`` on the eigenspace, so that the step does not depend on the signs
    and basis the eigensolver happens to return. g is taken to be in the hard case when its share
    on that eigenspace is below ``HARD_CASE`` (a choice of sign there changes the model value by
    no more than that share).
    """
    gv = np.ascontiguousarray(g, dtype=np.float64)
    Hm = np.ascontiguousarray(H, dtype=np.float64)
    o: Any = gv if orient is None else np.ascontiguousarray(orient, dtype=np.float64)
    p, lam, pred, boundary = subproblem(gv, Hm, float(radius), o, orient is not None)
    return TrustRegionStep(p, float(lam), float(pred), bool(boundary))
