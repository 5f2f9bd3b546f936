"""``self-calibrating``: the extended Kalman filter whose state adds the wheel and axle ratios to
the pose (Martinelli, Tomatis and Siegwart, "Simultaneous localization and odometry self
calibration for mobile robot", Autonomous Robots 22, 2007; eqs. (S.2)-(S.8) of
docs/method/self-calibrating.md), batched and single-run.

**State** ``s = (x, y, θ, k_l, k_r, k_b)``: the pose (m, m, rad; world frame) and the ratios of
the true to the nominal left and right wheel travel and axle length (dimensionless), which the
step counter cannot see. The ratios are constants of the robot (no process noise).

**Prior.** The pose's as for the other filters; the ratios start at their nominal value 1 with
standard deviations from the cited calibration's spread (:class:`EstimatorModel`; eq. (S.8) of
docs/method/self-calibrating.md): the e-puck calibration the scenarios cite found wheel
diameters of 41.6 and 40.4 mm against 41 mm nominal (±1.46 %) and an effective axle 3 mm wider
than the nominal 53 mm (5.66 %), so ``σ(k_l) = σ(k_r) = 0.0146`` and ``σ(k_b) = 0.0566`` by
default (``estimator.wheel_scale_sigma``, ``estimator.axle_scale_sigma``). That robot is then one
standard deviation from nominal in every ratio.

**Prediction** from the commanded wheel travels ``d_l, d_r`` (m) and the nominal axle ``L``:

    Δs = (k_l d_l + k_r d_r)/2,   Δθ = (k_r d_r − k_l d_l)/(k_b L),   θ_m = θ + Δθ/2,
    x⁺ = x + Δs cos θ_m,   y⁺ = y + Δs sin θ_m,   θ⁺ = θ + Δθ,   k⁺ = k.

With ``M = ∂(x⁺, y⁺, θ⁺)/∂(Δs, Δθ) = [[cos θ_m, −Δs sin θ_m / 2], [sin θ_m, Δs cos θ_m / 2],
[0, 1]]``, the Jacobian is ``F = [[F_pp, M D_k], [0, I]]`` with ``F_pp = I + Δs(−sin θ_m e₀ +
cos θ_m e₁)e₂ᵀ`` and ``D_k = ∂(Δs, Δθ)/∂(k_l, k_r, k_b) = [[d_l/2, d_r/2, 0], [−d_l, d_r,
−Δθ L]/(k_b L)]`` (eqs. (S.4)-(S.6) of docs/method/self-calibrating.md). Each wheel's travel
has an independent error of variance ``q |d|`` (``q`` =
:attr:`EstimatorModel.calibrating_wheel_variance`, m² per metre: the cited random error only,
since the systematic part is in the state), entering through
``D_w = ∂(Δs, Δθ)/∂(d_l, d_r) = [[k_l/2, k_r/2], [−k_l, k_r]/(k_b L)]``:
``P⁺ = F P Fᵀ + (M D_w) diag(q|d_l|, q|d_r|) (M D_w)ᵀ`` on the pose block.

**Update**: the scalar extended Kalman update (Joseph form) by a measurement of the pose, its
Jacobian padded with zeros for the ratios (eqs. 5-7 at the sensor); the ratios move through their
correlation with the pose.

**Observability.** The update measures positions only. Scaling all three ratios together scales
``Δs`` and leaves ``Δθ`` unchanged, so the wheels' scale against the axle shows in the heading,
and the overall scale only through distances between fixes; the axle ratio enters through
``∂Δθ/∂k_b = −Δθ/k_b``, so it needs turning; and a fix constrains one direction (the marking's
normal), so fixes in two directions are needed. On a path of constant curvature only two
combinations of the three ratios affect the motion at all (docs/method/self-calibrating.md,
"What is observable").
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .batched import POSE_NAMES, Array, BatchEstimator, EstimatorModel, Index, kalman_update
from .ekf import beam_measurement
from .odometry_filters import Travel

RATIO_NAMES = ("k_l", "k_r", "k_b")


class InitialState(NamedTuple):
    """The filter's initial states ``state`` (S, 6) and their covariance ``covariance`` (6, 6)."""

    state: Array
    covariance: Array


def initial_state(model: EstimatorModel, pose: Array, pose_covariance: Array) -> InitialState:
    """``(s₀ (S, 6), P₀ (6, 6))``: the pose estimates, nominal ratios, and the block-diagonal
    prior of the module docstring."""
    est = np.asarray(pose, dtype=float).reshape(-1, 3)
    s0 = np.hstack([est, np.ones((est.shape[0], 3))])
    P0 = np.zeros((6, 6))
    P0[:3, :3] = pose_covariance
    w, b = model.wheel_scale_sigma, model.axle_scale_sigma
    P0[3:, 3:] = np.diag([w * w, w * w, b * b])
    return InitialState(s0, P0)


class SelfCalibratingEKF(BatchEstimator):
    """The six-state filter of the module docstring for a batch of seeds (full (S, 6, 6)
    covariances; the prediction's products written with the Jacobian's structure)."""

    name: ClassVar[str] = "self-calibrating"
    state_names: ClassVar[tuple[str, ...]] = POSE_NAMES + RATIO_NAMES

    def __init__(self, model: EstimatorModel, pose: Array, pose_covariance: Array) -> None:
        self.model = model
        self.s, P0 = initial_state(model, pose, pose_covariance)
        n = self.s.shape[0]
        self.P = np.tile(P0, (n, 1, 1))
        self._ds = np.zeros(n)
        self._dth = np.zeros(n)

    def predict(self, dl: Array, dr: Array) -> None:
        L, q = self.model.axle_length, self.model.calibrating_wheel_variance
        s = self.s
        kl, kr, kb = s[:, 3], s[:, 4], s[:, 5]
        kbL = kb * L
        ds = 0.5 * (kl * dl + kr * dr)
        dth = (kr * dr - kl * dl) / kbL
        th_m = s[:, 2] + 0.5 * dth
        c, sn = np.cos(th_m), np.sin(th_m)
        hs, hc = 0.5 * ds * sn, 0.5 * ds * c  # M = [[c, −hs], [sn, hc], [0, 1]]
        # D_k rows: ∂Δs/∂k = (dl/2, dr/2, 0), ∂Δθ/∂k = (−dl, dr, −Δθ L)/(k_b L)
        t_l, t_r, t_b = -dl / kbL, dr / kbL, -dth / kb
        # F = I + E, E's non-zero entries: (0, 2), (1, 2), and columns 3-5 of rows 0-2
        E = {
            (0, 2): -ds * sn,
            (1, 2): ds * c,
            (0, 3): c * 0.5 * dl - hs * t_l,
            (0, 4): c * 0.5 * dr - hs * t_r,
            (0, 5): -hs * t_b,
            (1, 3): sn * 0.5 * dl + hc * t_l,
            (1, 4): sn * 0.5 * dr + hc * t_r,
            (1, 5): hc * t_b,
            (2, 3): t_l,
            (2, 4): t_r,
            (2, 5): t_b,
        }
        # F P Fᵀ term by term in a fixed order (no alignment-dependent sums: a seed's result
        # does not depend on its batch), first F P by rows, then (F P) Fᵀ by columns
        P0 = self.P
        FP = P0.copy()
        for (i, j), e in E.items():
            FP[:, i, :] += e[:, None] * P0[:, j, :]
        P = FP.copy()
        for (i, j), e in E.items():
            P[:, :, i] += e[:, None] * FP[:, :, j]
        # process noise on the pose block: G = M D_w, D_w = [[kl/2, kr/2], [−kl, kr]/(k_b L)]
        wl, wr = q * np.abs(dl), q * np.abs(dr)
        a_l, a_r = -kl / kbL, kr / kbL
        G = (
            (c * 0.5 * kl - hs * a_l, c * 0.5 * kr - hs * a_r),
            (sn * 0.5 * kl + hc * a_l, sn * 0.5 * kr + hc * a_r),
            (a_l, a_r),
        )
        for i in range(3):
            for j in range(3):
                P[:, i, j] += G[i][0] * G[j][0] * wl + G[i][1] * G[j][1] * wr
        self.P = 0.5 * (P + P.transpose(0, 2, 1))  # exactly symmetric (rounding apart)
        new = s.copy()
        new[:, 0] += ds * c
        new[:, 1] += ds * sn
        new[:, 2] += dth
        self.s = new
        self._ds, self._dth = ds, dth

    @property
    def pose(self) -> Array:
        return self.s[:, :3]

    def pose_covariance(self, idx: Index | None = None) -> Array:
        P = self.P if idx is None else self.P[idx]
        return np.asarray(P[:, :3, :3])

    def packed_pose_covariance(self) -> Array:
        P = self.P
        return np.stack([P[:, 0, 0], P[:, 0, 1], P[:, 0, 2], P[:, 1, 1], P[:, 1, 2], P[:, 2, 2]])

    def motion(self, idx: Index) -> Travel:
        return Travel(self._ds[idx], self._dth[idx])

    def update(self, idx: Index, z: Array, h: Array, H: Array, R: Array) -> tuple[Array, Array]:
        H6 = np.zeros((idx.size, 6))
        H6[:, :3] = H
        new, P, nu, S = kalman_update(self.s[idx], self.P[idx], z, h, H6, R)
        self.s[idx] = new
        self.P[idx] = 0.5 * (P + P.transpose(0, 2, 1))
        return nu, S

    @property
    def state(self) -> Array:
        return self.s

    @property
    def state_variance(self) -> Array:
        return np.asarray(np.diagonal(self.P, axis1=1, axis2=2))

    @property
    def covariance(self) -> Array:
        return np.array(self.P)

    def set_covariance(self, P: Array) -> None:
        self.P = np.array(P, dtype=float)


class FilterpySelfCalibrating:
    """Single-run form on filterpy's ``ExtendedKalmanFilter`` (dim_x = 6): the Jacobians of
    the module docstring built as explicit matrices, ``predict`` and ``update`` by filterpy."""

    def __init__(self, model: EstimatorModel, pose: Array, pose_covariance: Array) -> None:
        self.model = model
        s0, P0 = initial_state(model, pose, pose_covariance)
        from filterpy.kalman import ExtendedKalmanFilter  # scipy.stats, matplotlib: on use

        self.ekf = ExtendedKalmanFilter(dim_x=6, dim_z=1)
        self.ekf.x = s0[0].reshape(6, 1)
        self.ekf.P = P0
        self._motion = (0.0, 0.0)

    def predict(self, dl: float, dr: float) -> None:
        L, q = self.model.axle_length, self.model.calibrating_wheel_variance
        x, y, th, kl, kr, kb = (float(v) for v in self.ekf.x.reshape(6))
        ds = 0.5 * (kl * dl + kr * dr)
        dth = (kr * dr - kl * dl) / (kb * L)
        th_m = th + 0.5 * dth
        c, sn = np.cos(th_m), np.sin(th_m)
        M = np.array([[c, -0.5 * ds * sn], [sn, 0.5 * ds * c], [0.0, 1.0]])
        Dk = np.array([[0.5 * dl, 0.5 * dr, 0.0], [-dl / (kb * L), dr / (kb * L), -dth / kb]])
        Dw = np.array([[0.5 * kl, 0.5 * kr], [-kl / (kb * L), kr / (kb * L)]])
        F = np.eye(6)
        F[0, 2] = -ds * sn
        F[1, 2] = ds * c
        F[:3, 3:] = M @ Dk
        G = M @ Dw
        Q = np.zeros((6, 6))
        Q[:3, :3] = G @ np.diag([q * abs(dl), q * abs(dr)]) @ G.T
        self.ekf.F = F
        self.ekf.Q = Q
        self.ekf.x = np.array([x + ds * c, y + ds * sn, th + dth, kl, kr, kb]).reshape(6, 1)
        self.ekf.predict_x = lambda u=0: None  # the state was advanced above
        self.ekf.predict()
        self._motion = (ds, dth)

    @property
    def pose(self) -> Array:
        return np.asarray(self.ekf.x, dtype=float).reshape(6)[:3]

    @property
    def pose_covariance(self) -> Array:
        return np.asarray(self.ekf.P, dtype=float)[:3, :3]

    @property
    def state(self) -> Array:
        return np.asarray(self.ekf.x, dtype=float).reshape(6)

    def motion(self) -> tuple[float, float]:
        return self._motion

    def update(self, line: ArrayLike, offset: ArrayLike, r: float, z: float) -> tuple[float, float]:
        def hx(x: Array) -> Array:
            return np.array([[beam_measurement(x.reshape(6)[:3], line, offset)[0]]])

        def hjac(x: Array) -> Array:
            H = np.zeros((1, 6))
            H[0, :3] = beam_measurement(x.reshape(6)[:3], line, offset)[1]
            return H

        self.ekf.update(np.array([[z]]), hjac, hx, R=np.array([[r]]))
        return float(self.ekf.y[0, 0]), float(self.ekf.S[0, 0])
