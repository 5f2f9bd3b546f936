"""``self-calibrating``: the extended Kalman filter whose state adds the wheel and axle ratios to
the pose (Martinelli, Tomatis and Siegwart, "Simultaneous localization and odometry self
calibration for mobile robot", Autonomous Robots 22, 2007; eqs. (S.2)-(S.8) of
docs/method/self-calibrating.md), batched and single-run.

**State** ``s = (x, y, θ, k_l, k_r, k_b)``: the pose (m, m, rad; world frame) and the ratios of
the true to the nominal left and right wheel travel and axle length (dimensionless), which the
step counter cannot see. The ratios are constants of the robot (no process noise in the
simulation; a recorded run's noise model may give them a random walk,
:data:`~pipeline.estimation.filter_definition.MODEL_SCALE_VARIANCE`).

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

from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .batched import POSE_NAMES, Array, EstimatorModel
from .ekf import beam_measurement
from .filter_definition import (
    MODEL_AXLE,
    MODEL_CALIBRATING_VARIANCE,
    MODEL_SCALE_VARIANCE,
    DefinedFilter,
    FilterDefinition,
    KernelArrays,
    move,
    symmetrize,
    time_variance,
)
from .kernel_formulas import T, formula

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


@formula
def calibrating_predict(arrays: KernelArrays, dl: T, dr: T) -> None:
    """The prediction of the module docstring, in place on one seed's arrays or every seed's
    (:mod:`pipeline.estimation.filter_definition`).

    ``F P Fᵀ`` with ``F = I + E`` is applied term by term: ``F P`` a column at a time and then
    ``(F P) Fᵀ`` a row at a time, in place. E's rows are 0-2 and its columns 2-5, and the
    entries that read row (column) 2 come before those that change it, so every entry receives
    the terms of ``E P`` and ``(F P) Eᵀ`` in one fixed order. The process noise
    ``(M D_w) diag(q|d_l|, q|d_r|) (M D_w)ᵀ`` (``q = q_c``, m² per metre) is added to the pose
    block and the covariance symmetrized; ``motion`` receives (Δs, Δθ) (m, rad). A recorded
    run's noise model adds ``q_t Δt`` to each wheel's variance and a random walk ``q_k |Δs|`` to
    each ratio's (:data:`~pipeline.estimation.filter_definition.MODEL_WHEEL_TIME_VARIANCE`,
    :data:`~pipeline.estimation.filter_definition.MODEL_SCALE_VARIANCE`; both 0 in the
    simulation, where adding them leaves every bit as it was).
    """
    model, x, P = arrays.model, arrays.x, arrays.P
    L, q = model[MODEL_AXLE], model[MODEL_CALIBRATING_VARIANCE]
    kl, kr, kb = x[3], x[4], x[5]
    kbL = kb * L
    ds = 0.5 * (kl * dl + kr * dr)
    dth = (kr * dr - kl * dl) / kbL
    th_m = x[2] + 0.5 * dth
    c, sn = np.cos(th_m), np.sin(th_m)
    hs, hc = 0.5 * ds * sn, 0.5 * ds * c  # M = [[c, −hs], [sn, hc], [0, 1]]
    t_l, t_r, t_b = -dl / kbL, dr / kbL, -dth / kb  # D_k's second row
    e02, e12 = -ds * sn, ds * c
    e03, e04, e05 = c * 0.5 * dl - hs * t_l, c * 0.5 * dr - hs * t_r, -hs * t_b
    e13, e14, e15 = sn * 0.5 * dl + hc * t_l, sn * 0.5 * dr + hc * t_r, hc * t_b
    for col in range(6):  # F P: rows 0-2 change
        P[0, col] += e02 * P[2, col]
        P[1, col] += e12 * P[2, col]
        P[0, col] += e03 * P[3, col]
        P[0, col] += e04 * P[4, col]
        P[0, col] += e05 * P[5, col]
        P[1, col] += e13 * P[3, col]
        P[1, col] += e14 * P[4, col]
        P[1, col] += e15 * P[5, col]
        P[2, col] += t_l * P[3, col]
        P[2, col] += t_r * P[4, col]
        P[2, col] += t_b * P[5, col]
    for row in range(6):  # (F P) Fᵀ: columns 0-2 change
        P[row, 0] += e02 * P[row, 2]
        P[row, 1] += e12 * P[row, 2]
        P[row, 0] += e03 * P[row, 3]
        P[row, 0] += e04 * P[row, 4]
        P[row, 0] += e05 * P[row, 5]
        P[row, 1] += e13 * P[row, 3]
        P[row, 1] += e14 * P[row, 4]
        P[row, 1] += e15 * P[row, 5]
        P[row, 2] += t_l * P[row, 3]
        P[row, 2] += t_r * P[row, 4]
        P[row, 2] += t_b * P[row, 5]
    w = time_variance(model)
    wl, wr = q * abs(dl) + w, q * abs(dr) + w
    a_l, a_r = -kl / kbL, kr / kbL
    g0 = (c * 0.5 * kl - hs * a_l, sn * 0.5 * kl + hc * a_l, a_l)  # G = M D_w, by columns
    g1 = (c * 0.5 * kr - hs * a_r, sn * 0.5 * kr + hc * a_r, a_r)
    for i in range(3):
        for j in range(3):
            P[i, j] += g0[i] * g0[j] * wl + g1[i] * g1[j] * wr
    qk = model[MODEL_SCALE_VARIANCE] * abs(ds)  # the ratios' random walk (0 in the simulation)
    for i in range(3, 6):
        P[i, i] += qk
    symmetrize(P, 6)
    move(x, arrays.motion, ds, dth, c, sn)


@formula
def calibrating_settle(P: Any) -> None:
    """The covariance after an update made symmetric as ``(P + Pᵀ)/2`` (``H`` is zero on the
    ratios: they move through their correlation with the pose)."""
    symmetrize(P, 6)


#: The six-state filter of the module docstring.
SELF_CALIBRATING = FilterDefinition(
    "self-calibrating",
    POSE_NAMES + RATIO_NAMES,
    calibrating_predict,
    calibrating_settle,
    initial_state,
)


class SelfCalibratingEKF(DefinedFilter):
    """The six-state filter of the module docstring for a batch of seeds
    (:data:`SELF_CALIBRATING`)."""

    name: ClassVar[str] = "self-calibrating"
    definition = SELF_CALIBRATING

    @property
    def s(self) -> Array:
        """The states (S, 6), a view (the ratios may be set through it)."""
        return np.asarray(self.x.T)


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
