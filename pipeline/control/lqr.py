"""LQR for the linearized landmark-chasing model, paper eqs. (10)-(14).

Linearized about "heading at the landmark" with the landmark at the origin and the robot on the
positive x axis, the state ``z = (d, v, φ, ω)`` is distance to the landmark (m), forward speed
(m/s), bearing of the landmark relative to the heading ``φ = β − θ`` (rad) and turn rate (rad/s).
Then ``ḋ = −v``, ``v̇ = u^v``, ``φ̇ = −ω``, ``ω̇ = u^θ``: two double integrators (eqs. (P.1)-(P.5)
of docs/method/chase.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp


def chase_linear_model() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(A, B)`` of eqs. (10)-(11), with the row of ``A`` that the printed equation lacks restored.

    ``A`` is 4×4 with rows ``(0,−1,0,0)`` (ḋ = −v), ``(0,0,0,0)`` (v̇ = u^v),
    ``(0,0,0,−1)`` (φ̇ = −ω) and ``(0,0,0,0)`` (ω̇ = u^θ); ``B`` is 4×2.
    """
    a = np.zeros((4, 4))
    a[0, 1] = -1.0
    a[2, 3] = -1.0
    b = np.zeros((4, 2))
    b[1, 0] = 1.0
    b[3, 1] = 1.0
    return a, b


class LqrSolution(NamedTuple):
    """The LQR gain K (m, n) of ``u = −K z`` and the Riccati solution P (n, n)."""

    gain: NDArray[np.float64]
    riccati: NDArray[np.float64]


class RiccatiSolution(NamedTuple):
    """Times-to-go ``t₂ − t`` (s) and P at each, shape (len(times), n, n)."""

    times_to_go: NDArray[np.float64]
    riccati: NDArray[np.float64]


def lqr_gain(a: ArrayLike, b: ArrayLike, q: ArrayLike, r: ArrayLike) -> LqrSolution:
    """Infinite-horizon LQR: ``(K, P)`` with ``u = −K z``, P from the algebraic Riccati equation.

    This is the ``t₂ → ∞`` limit of eq. (13), ``AᵀP + PA − PBR⁻¹BᵀP + Q = 0`` (eq. (P.4) of
    docs/method/chase.md).
    """
    a_, b_, q_, r_ = (np.asarray(m, dtype=float) for m in (a, b, q, r))
    p = scipy.linalg.solve_continuous_are(a_, b_, q_, r_)
    k = np.linalg.solve(r_, b_.T @ p)
    return LqrSolution(k, p)


def finite_horizon_riccati(
    a: ArrayLike,
    b: ArrayLike,
    q: ArrayLike,
    r: ArrayLike,
    p2: ArrayLike,
    *,
    horizon: float,
    times: ArrayLike | None = None,
) -> RiccatiSolution:
    """Integrate the Riccati equation (13) backwards from ``P(t₂) = P₂``.

    The paper prints eq. (13) with ``+PBR⁻¹BᵀP``; the correct Riccati equation has a minus sign:
    ``−Ṗ = AᵀP + PA − PBR⁻¹BᵀP + Q`` (eq. (P.3) of docs/method/chase.md).

    Parameters
    ----------
    horizon
        ``t₂ − t₁`` (s).
    times
        Times-to-go ``t₂ − t`` (s) at which to return P; defaults to ``[horizon]``.

    Returns
    -------
    (times_to_go, P)
        P has shape (len(times), n, n); the gain is ``K(t) = R⁻¹BᵀP(t)`` (eq. 14).
    """
    a_, b_, q_, r_, p2_ = (np.asarray(m, dtype=float) for m in (a, b, q, r, p2))
    n = a_.shape[0]
    rinv_bt = np.linalg.solve(r_, b_.T)
    ts = np.asarray([horizon] if times is None else times, dtype=float)

    def rhs(_s: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        p = y.reshape(n, n)
        dp = a_.T @ p + p @ a_ - p @ b_ @ rinv_bt @ p + q_  # dP/ds with s = t2 - t
        return np.asarray(0.5 * (dp + dp.T)).reshape(-1)

    sol = solve_ivp(rhs, (0.0, float(ts.max())), p2_.reshape(-1), t_eval=ts, rtol=1e-10, atol=1e-12)
    return RiccatiSolution(ts, sol.y.T.reshape(-1, n, n))
