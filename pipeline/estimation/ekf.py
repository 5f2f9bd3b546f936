"""A recursive estimator for a moving robot: odometry prediction, an update at every crossing.

State ``s = (x, y, θ)`` (m, m, rad, world frame) with covariance ``P``. Odometry gives, per step,
the travelled distance ``Δs`` (m) and heading change ``Δθ`` (rad) in the robot frame; the
prediction is the midpoint rule

    x⁺ = x + Δs cos(θ + Δθ/2),  y⁺ = y + Δs sin(θ + Δθ/2),  θ⁺ = θ + Δθ,

with process noise from the variances of ``Δs`` and ``Δθ`` propagated through its Jacobian. A
crossing of the beam ``a·x + b·y + c = 0`` seen by a sensor at ``(f, l)`` in the robot frame (f
forward, l to the left; the e-puck's ground sensors sit ~30 mm ahead of the axle) is the
measurement ``h(s) = a·(x + f cos θ − l sin θ) + b·(y + f sin θ + l cos θ) + c = 0`` (eqs. 5-6
moved to the sensor), processed by the extended Kalman update (eq. 7 generalized). Eqs. (C.5)-(C.10)
and (C.12) of docs/method/crossings.md derive all three.

The functions here are the numpy implementation; :class:`FilterpyBeamEKF` is the same estimator
built on filterpy's ``ExtendedKalmanFilter``, and the tests check that the two agree.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray


class PoseEstimate(NamedTuple):
    """A pose estimate ``(x, y, θ)`` (m, m, rad, world frame) and its covariance."""

    #: Estimate (3,).
    s: NDArray[np.float64]
    #: Covariance (3, 3).
    P: NDArray[np.float64]


class BeamMeasurement(NamedTuple):
    """The crossing measurement ``h(s)`` (m for a normalized line) and its gradient."""

    h: float
    #: ``∂h/∂s`` (3,).
    jacobian: NDArray[np.float64]


def odometry_predict(
    s: ArrayLike, P: ArrayLike, ds: float, dth: float, *, var_ds: float, var_dth: float
) -> PoseEstimate:
    """Propagate ``(s, P)`` by one odometry increment (see the module docstring).

    ``ds`` (m) and ``dth`` (rad) are the increment, ``var_ds`` (m²) and ``var_dth`` (rad²) their
    variances.
    """
    st = np.asarray(s, dtype=float)
    cov = np.asarray(P, dtype=float)
    th_m = st[2] + 0.5 * dth
    c, sn = np.cos(th_m), np.sin(th_m)
    new = st + np.array([ds * c, ds * sn, dth])
    F = np.array([[1.0, 0.0, -ds * sn], [0.0, 1.0, ds * c], [0.0, 0.0, 1.0]])
    G = np.array([[c, -0.5 * ds * sn], [sn, 0.5 * ds * c], [0.0, 1.0]])
    Q = G @ np.diag([var_ds, var_dth]) @ G.T
    return PoseEstimate(new, F @ cov @ F.T + Q)


def beam_measurement(
    s: ArrayLike, line: ArrayLike, offset: ArrayLike = (0.0, 0.0)
) -> BeamMeasurement:
    """``(h(s), ∂h/∂s)`` of a crossing seen at sensor ``offset = (f, l)`` (m, robot frame)."""
    st = np.asarray(s, dtype=float)
    a, b, c = np.asarray(line, dtype=float)
    f, lat = np.asarray(offset, dtype=float)
    ct, snt = np.cos(st[2]), np.sin(st[2])
    sx = st[0] + f * ct - lat * snt
    sy = st[1] + f * snt + lat * ct
    h = a * sx + b * sy + c
    dh = np.array([a, b, a * (-f * snt - lat * ct) + b * (f * ct - lat * snt)])
    return BeamMeasurement(float(h), dh)


def ekf_beam_update(
    s: ArrayLike, P: ArrayLike, line: ArrayLike, offset: ArrayLike, *, r: float
) -> PoseEstimate:
    """Extended Kalman update at a crossing (measurement ``z = 0``, variance ``r``, m²)."""
    st = np.asarray(s, dtype=float)
    cov = np.asarray(P, dtype=float)
    h, H = beam_measurement(st, line, offset)
    PH = cov @ H
    S = float(H @ PH) + r
    K = PH / S
    new = st + K * (0.0 - h)
    I_KH = np.eye(3) - np.outer(K, H)
    return PoseEstimate(new, I_KH @ cov @ I_KH.T + r * np.outer(K, K))


class FilterpyBeamEKF:
    """The same estimator on filterpy's ``ExtendedKalmanFilter`` (the cross-check of the numpy one).

    Parameters
    ----------
    s0, P0
        Initial estimate (3,) and covariance (3, 3).
    """

    def __init__(self, s0: ArrayLike, P0: ArrayLike) -> None:
        from filterpy.kalman import ExtendedKalmanFilter  # scipy.stats, matplotlib: on use

        self.ekf = ExtendedKalmanFilter(dim_x=3, dim_z=1)
        self.ekf.x = np.asarray(s0, dtype=float).reshape(3, 1).copy()
        self.ekf.P = np.asarray(P0, dtype=float).copy()

    @property
    def s(self) -> NDArray[np.float64]:
        """Current estimate (3,)."""
        return np.asarray(self.ekf.x, dtype=float).reshape(3)

    @property
    def P(self) -> NDArray[np.float64]:
        """Current covariance (3, 3)."""
        return np.asarray(self.ekf.P, dtype=float)

    def predict(
        self,
        ds: float,
        dth: float,
        *,
        var_ds: float,
        var_dth: float,
        noise_cov: NDArray[np.float64] | None = None,
    ) -> None:
        """Odometry prediction (filterpy's ``predict_x`` overridden by the midpoint model).

        ``noise_cov`` (2, 2), when given, is the full covariance of (Δs, Δθ) and replaces the
        two variances.
        """
        st = self.s
        th_m = st[2] + 0.5 * dth
        c, sn = np.cos(th_m), np.sin(th_m)
        F = np.array([[1.0, 0.0, -ds * sn], [0.0, 1.0, ds * c], [0.0, 0.0, 1.0]])
        G = np.array([[c, -0.5 * ds * sn], [sn, 0.5 * ds * c], [0.0, 1.0]])
        cov = np.diag([var_ds, var_dth]) if noise_cov is None else np.asarray(noise_cov)
        self.ekf.F = F
        self.ekf.Q = G @ cov @ G.T
        self.ekf.x = (st + np.array([ds * c, ds * sn, dth])).reshape(3, 1)
        self.ekf.predict_x = lambda u=0: None  # the state was advanced above
        self.ekf.predict()

    def update(self, line: ArrayLike, offset: ArrayLike, *, r: float, z: float = 0.0) -> None:
        """Beam-crossing update through ``ExtendedKalmanFilter.update`` (measurement ``z``)."""

        def hx(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.array([[beam_measurement(x.reshape(3), line, offset)[0]]])

        def hjac(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return beam_measurement(x.reshape(3), line, offset)[1].reshape(1, 3)

        self.ekf.update(np.array([[z]]), hjac, hx, R=np.array([[r]]))
