"""The trust-region subproblem ``min gᵀp + ½ pᵀHp, ‖p‖ ≤ Δ`` solved exactly ([15], sec. 4.3).

H may be indefinite. With ``H = Q Λ Qᵀ`` the solution is ``p(λ) = −(H + λI)⁻¹ g`` for the
``λ ≥ max(0, −λ_min)`` with ``‖p(λ)‖ = Δ`` (or λ = 0 if the Newton step is interior); in the
"hard case" (g orthogonal to the eigenvectors of λ_min) a multiple of such an eigenvector is added
to reach the boundary. Eqs. (N.5)-(N.8) of docs/method/trust-region.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class TrustRegionStep:
    """The subproblem's solution ``p``, its multiplier λ, the model decrease and whether the step
    lies on the boundary."""

    p: NDArray[np.float64]
    lam: float
    predicted: float
    on_boundary: bool


#: g's share on the eigenspace of λ_min below which the subproblem is treated as the hard case.
HARD_CASE = 1e-8


def vector_norm(v: NDArray[np.float64]) -> float:
    """The Euclidean norm of a real vector: ``np.linalg.norm(v)`` to the bit (the same ``v·v``
    and a correctly rounded square root) without its dispatch, which is most of the time of the
    subproblem's iteration on a few hundred variables or fewer."""
    if not v.flags.c_contiguous:
        v = v.ravel(order="K")
    return math.sqrt(float(v.dot(v)))


def _hard_direction(
    V: NDArray[np.float64], orient: NDArray[np.float64] | None
) -> NDArray[np.float64]:
    """A unit vector of the eigenspace spanned by the columns of V, fixed by the problem rather
    than by the eigensolver's arbitrary basis and signs: the projection of ``orient`` on it, or
    else its first basis vector with its largest component positive."""
    if orient is not None:
        u = V @ (V.T @ orient)
        nu = vector_norm(u)
        if nu > 1e-6 * vector_norm(orient):
            return np.asarray(u / nu)
    v = V[:, 0]
    return np.asarray(v if v[int(np.argmax(np.abs(v)))] > 0 else -v)


class _Spectrum(NamedTuple):
    """The symmetric part of H, its eigenvalues (ascending) and eigenvectors, g in that basis,
    the smallest eigenvalue and the scale of the spectrum."""

    Hs: NDArray[np.float64]
    evals: NDArray[np.float64]
    Q: NDArray[np.float64]
    gq: NDArray[np.float64]
    lmin: float
    scale: float


def _spectrum(g: NDArray[np.float64], H: NDArray[np.float64]) -> _Spectrum:
    Hs = 0.5 * (H + H.T)
    evals, Q = np.linalg.eigh(Hs)
    gq = Q.T @ g
    lmin = float(evals[0])
    scale = max(float(np.abs(evals).max()), 1e-300)
    return _Spectrum(Hs, evals, Q, gq, lmin, scale)


def _model(g: NDArray[np.float64], Hs: NDArray[np.float64], p: NDArray[np.float64]) -> float:
    """The model ``gᵀp + ½ pᵀHp``."""
    return float(g @ p + 0.5 * p @ Hs @ p)


def _step(sp: _Spectrum, lam: float) -> NDArray[np.float64]:
    """``p(λ) = −(H + λI)⁻¹ g`` in the eigenbasis."""
    return np.asarray(-(sp.gq / (sp.evals + lam)))


def _hard_case(
    g: NDArray[np.float64],
    sp: _Spectrum,
    radius: float,
    orient: NDArray[np.float64] | None,
) -> TrustRegionStep | None:
    """The step of the hard case (or as good as), or None when it does not apply."""
    n = g.size
    lo = max(0.0, -sp.lmin)
    small = np.abs(sp.evals - sp.lmin) <= 1e-10 * sp.scale
    g_on_min = vector_norm(sp.gq[small])
    # the hard case, or as good as: g's share on that eigenspace is below HARD_CASE, or so small
    # that the multiplier it asks for, −λ_min + |g_min|/Δ, is −λ_min to rounding
    if not (
        g_on_min <= HARD_CASE * max(vector_norm(g), 1e-300)
        or (g_on_min <= 1e-12 * sp.scale * radius)
    ):
        return None
    # hard case candidate: p(λ = −λ_min) with the small components removed
    pq = np.zeros(n)
    rest = ~small
    pq[rest] = -sp.gq[rest] / (sp.evals[rest] + lo)
    norm = vector_norm(pq)
    if norm > radius:
        return None
    tau = np.sqrt(max(radius**2 - norm**2, 0.0))
    V = sp.Q[:, small]
    if g_on_min > HARD_CASE * vector_norm(g):
        # g's share there is no rounding noise (only tiny): it says which way is down
        down = -(V @ (V.T @ g))
        direction = down / vector_norm(down)
    else:
        direction = _hard_direction(V, orient)
    p = sp.Q @ pq + tau * direction
    return TrustRegionStep(p, lo, -_model(g, sp.Hs, p), True)


def _secular(g: NDArray[np.float64], sp: _Spectrum, radius: float) -> TrustRegionStep:
    """The boundary step: the root of the secular equation φ(λ) = 1/Δ − 1/‖p(λ)‖ = 0 on
    (lo, hi]: φ decreases from 1/Δ (or a positive value) to negative; safeguarded Newton
    (Moré-Sorensen) with bisection."""
    lo = max(0.0, -sp.lmin)
    gnorm = vector_norm(g)
    left = lo
    # hi > lo by more than rounding, so that p(λ) stays finite on (lo, hi] (a tiny gradient
    # with negative curvature would otherwise put hi on the pole at −λ_min)
    hi = lo + max(gnorm / radius, 1e-12 * sp.scale) + 1e-300
    while vector_norm(_step(sp, hi)) > radius:  # guarantee φ(hi) ≤ 0
        hi = 2.0 * hi + 1e-300
    lam = hi
    gq2 = sp.gq**2
    for _ in range(200):
        shifted = sp.evals + lam
        pq = -(sp.gq / shifted)  # _step(sp, lam)
        norm = math.sqrt(float(pq.dot(pq)))
        phi = 1.0 / radius - 1.0 / norm
        if abs(norm - radius) <= 1e-12 * radius:
            break
        if phi > 0:  # step longer than Δ: λ too small
            left = lam
        else:
            hi = lam
        dnorm = -float((gq2 / shifted**3).sum()) / norm  # d‖p‖/dλ
        dphi = dnorm / norm**2
        newton = lam - phi / dphi if dphi != 0 else np.inf
        lam = newton if left < newton < hi else 0.5 * (left + hi)
        if hi - left <= 1e-15 * max(1.0, abs(hi)):
            break
    p = sp.Q @ _step(sp, lam)
    return TrustRegionStep(p, lam, -_model(g, sp.Hs, p), True)


def solve_trust_region(
    g: NDArray[np.float64],
    H: NDArray[np.float64],
    radius: float,
    *,
    orient: NDArray[np.float64] | None = None,
) -> TrustRegionStep:
    """Exact solution of the trust-region subproblem (dense, for a few hundred variables).

    In the hard case the step's component along the eigenspace of λ_min is any vector of that
    space of the right length; ``orient`` (a vector of the same space as g) picks it: the
    projection of ``orient`` on the eigenspace, so that the step does not depend on the signs
    and basis the eigensolver happens to return. g is taken to be in the hard case when its share
    on that eigenspace is below ``HARD_CASE`` (a choice of sign there changes the model value by
    no more than that share).
    """
    if g.size == 0:
        return TrustRegionStep(np.zeros(0), 0.0, 0.0, False)
    sp = _spectrum(g, H)
    if sp.lmin > 1e-12 * sp.scale:
        pq = _step(sp, 0.0)
        if vector_norm(pq) <= radius:
            p = sp.Q @ pq
            return TrustRegionStep(p, 0.0, -_model(g, sp.Hs, p), False)
    hard = _hard_case(g, sp, radius, orient)
    return hard if hard is not None else _secular(g, sp, radius)
