"""The Kalman-filter view of a beam crossing, paper sec. III-C, eqs. (4)-(7).

Crossing the beam ``a·x + b·y + c = 0`` is the linear measurement ``z = H q = −c`` with
``H = [a b]`` (eqs. 5-6), whatever the crossing point. (The paper's text says ``z_i = c_i`` in one
place; eq. (5) and the update of eq. (7) need ``z_i = −c_i``.) Eqs. (C.1)-(C.3) of
docs/method/crossings.md.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray


def project_onto_line(q: ArrayLike, line: ArrayLike) -> NDArray[np.float64]:
    """Eq. (4): the closest point of the line ``(a, b, c)`` to ``q`` (m); eq. (C.2) of
    docs/method/crossings.md.

    ``q⁺ = (1/(a² + b²)) ([[b², −ab], [−ab, a²]] q − [ac, bc])``.
    """
    a, b, c = np.asarray(line, dtype=float)
    qq = np.asarray(q, dtype=float)
    m = np.array([[b * b, -a * b], [-a * b, a * a]])
    return np.asarray((m @ qq - np.array([a * c, b * c])) / (a * a + b * b))


def eq7_update(q: ArrayLike, line: ArrayLike, sigma_r2: float) -> NDArray[np.float64]:
    """Eq. (7): the update with ``P = σ_P² I`` and ``R = σ_P² σ_R²``, for any σ_P (eq. (C.3) of
    docs/method/crossings.md).

    ``q⁺ = q + [a, b] (−c − a qx − b qy) / (a² + b² + σ_R²)``.
    """
    a, b, c = np.asarray(line, dtype=float)
    qq = np.asarray(q, dtype=float)
    return np.asarray(
        qq + np.array([a, b]) * (-c - a * qq[0] - b * qq[1]) / (a * a + b * b + sigma_r2)
    )


class PositionEstimate(NamedTuple):
    """A position estimate (m, world frame) and its covariance."""

    #: Estimate (2,), m.
    x: NDArray[np.float64]
    #: Covariance (2, 2), m².
    P: NDArray[np.float64]


def beam_update(x: ArrayLike, P: ArrayLike, line: ArrayLike, *, r: float) -> PositionEstimate:
    """Kalman update of a position estimate at a crossing of ``line`` (eqs. 5-7), by filterpy.

    Parameters
    ----------
    x
        Position estimate (2,), m.
    P
        Its covariance (2, 2), m².
    line
        ``(a, b, c)`` of the crossed beam, used as given (not normalized).
    r
        Variance of the measurement ``a·x + b·y`` (in the line's units squared; m² for a normalized
        line). ``P = σ_P² I``, ``r = σ_P² σ_R²`` gives eq. (7).

    Returns
    -------
    PositionEstimate
        Posterior estimate ``x`` (2,) and covariance ``P`` (2, 2) (Joseph form, as filterpy
        computes it; eq. (C.12) of docs/method/crossings.md).
    """
    a, b, c = (float(v) for v in np.asarray(line, dtype=float))
    from filterpy.kalman import KalmanFilter  # scipy.stats, matplotlib: on use

    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.x = np.asarray(x, dtype=float).reshape(2, 1).copy()
    kf.P = np.asarray(P, dtype=float).reshape(2, 2).copy()
    kf.H = np.array([[a, b]])
    kf.R = np.array([[float(r)]])
    kf.update(np.array([[-c]]))
    return PositionEstimate(np.asarray(kf.x, dtype=float).reshape(2), np.asarray(kf.P, dtype=float))
