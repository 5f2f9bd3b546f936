"""The pose-only estimators: dead reckoning (``odometry-only``) and the extended Kalman filter
over ``(x, y, θ)`` updated at every crossing (``beam-updates``), batched and single-run.

**Prediction** (both). Odometry reports the commanded wheel travels ``d_l, d_r`` (m); with the
nominal axle ``L``, ``Δs = (d_l + d_r)/2`` and ``Δθ = (d_r − d_l)/L``, and the midpoint rule

    x⁺ = x + Δs cos θ_m,   y⁺ = y + Δs sin θ_m,   θ⁺ = θ + Δθ,   θ_m = θ + Δθ/2.

The filter's process noise has two terms, both per distance travelled and so independent of the
step ``dt``. The wheel model (:attr:`EstimatorModel.wheel_variance`, ``q_f``, m² per metre) gives
each wheel's travel an independent error of variance ``q_l = q_f |d_l|``, ``q_r = q_f |d_r|``,
so ``Var Δs = (q_l + q_r)/4``, ``Var Δθ = (q_l + q_r)/L²``, ``Cov(Δs, Δθ) = (q_r − q_l)/(2L)``;
a heading random walk (:attr:`EstimatorModel.heading_variance`, ``q_θ``, rad² per metre) adds
``q_θ (|d_l| + |d_r|)/2`` to ``Var Δθ`` (eq. (C.7b)), the room a pose-only filter gives the
systematic heading drift it cannot represent. The pair is tuned by a declared rule
(:mod:`pipeline.sweeps.tuning`; docs/method/consistency.md). Σ is propagated as
``P⁺ = F P Fᵀ + G Σ Gᵀ`` with ``F = ∂(x⁺, y⁺, θ⁺)/∂(x, y, θ)`` and
``G = ∂(x⁺, y⁺, θ⁺)/∂(Δs, Δθ)`` (:func:`predict_covariance6`; eqs. (C.4)-(C.8) of
docs/method/crossings.md). Dead reckoning propagates the covariance too (it is what its NEES
is measured against) and never updates.

**Update** (``beam-updates``): the scalar extended Kalman update of eq. (7) generalized
(:func:`pipeline.estimation.filter_definition.joseph_update`, Joseph form, eq. (C.12) of
docs/method/crossings.md) by the measurement the engine
gives: that the detecting sensor is on the edge of the marking it entered (eqs. 5-6 moved to the
sensor, :func:`pipeline.sim.epuck.batched.edge_measurement`).

Both are written once, as the formulas of :data:`POSE_FILTER` (:func:`pose_predict`, the
Joseph update of :mod:`pipeline.estimation.filter_definition`): numpy runs them on every seed at
once (:class:`~pipeline.estimation.filter_definition.DefinedFilter`), the compiled engine on one
seed (:mod:`pipeline.estimation.kernels`), with the same bits.

The single-run form (:class:`FilterpyPoseFilter`) runs filterpy's
``ExtendedKalmanFilter`` (:class:`pipeline.estimation.ekf.FilterpyBeamEKF`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .batched import POSE_NAMES, Array, EstimatorModel, Index
from .ekf import FilterpyBeamEKF
from .filter_definition import (
    MODEL_AXLE,
    MODEL_HEADING_VARIANCE,
    MODEL_WHEEL_VARIANCE,
    DefinedFilter,
    FilterDefinition,
    KernelArrays,
    copy_upper,
    move,
    time_variance,
)
from .kernel_formulas import T, formula, midpoint_covariance, wheel_noise_entries


def wheel_noise_covariance(dl: Array, dr: Array, axle: float, q: float, qh: float = 0.0) -> Array:
    """The covariance (S, 2, 2) of ``(Δs, Δθ)`` for wheel travels ``dl``, ``dr`` (m, (S,)):
    independent wheel errors of variance ``q |d|`` (``q`` in m² per metre, ``axle`` in m) and a
    heading random walk of ``qh`` rad² per metre of mean wheel travel (eqs. (C.7)-(C.7b) of
    docs/method/crossings.md)."""
    sss, sst, stt = wheel_noise_entries(dl, dr, axle, q, qh)
    out = np.empty((dl.shape[0], 2, 2))
    out[:, 0, 0] = sss
    out[:, 1, 1] = stt
    out[:, 0, 1] = out[:, 1, 0] = sst
    return out


def predict_covariance6(
    P6: Array, c: Array, s: Array, ds: Array, sss: Array, sst: Array, stt: Array
) -> Array:
    """``F P Fᵀ + G Σ Gᵀ`` of the midpoint odometry model for a batch of covariances stored as
    their six distinct entries (00, 01, 02, 11, 12, 22), rows of a (6, S) array.

    ``F = I + α e₀e₂ᵀ + β e₁e₂ᵀ`` with ``α = −Δs sin θ_m``, ``β = Δs cos θ_m``;
    ``G = [[cos θ_m, α/2], [sin θ_m, β/2], [0, 1]]``; ``c``, ``s`` are cos and sin of the midpoint
    heading θ_m = θ + Δθ/2 (θ before the step); ``sss, sst, stt`` the entries of Σ, the
    covariance of (Δs, Δθ) (m², m·rad, rad²).
    """
    p00, p01, p02, p11, p12, p22 = P6
    out = np.empty_like(P6)
    out[0], out[1], out[2], out[3], out[4], out[5] = midpoint_covariance(
        p00, p01, p02, p11, p12, p22, c, s, ds, sss, sst, stt
    )
    return out


@formula
def pose_predict(arrays: KernelArrays, dl: T, dr: T) -> None:
    """The midpoint odometry prediction of the pose-only filters, in place (module docstring).

    ``Δs = (d_l + d_r)/2``, ``Δθ = (d_r − d_l)/L``, ``x⁺ = x + Δs cos θ_m``,
    ``y⁺ = y + Δs sin θ_m``, ``θ⁺ = θ + Δθ`` with ``θ_m = θ + Δθ/2``, and
    ``P⁺ = F P Fᵀ + G Σ Gᵀ`` (:func:`predict_covariance6`), Σ the covariance of (Δs, Δθ) from
    independent wheel errors of variance ``q_f |d|`` (m² per metre) and the heading random walk
    ``q_θ (|d_l| + |d_r|)/2`` (rad² per metre; eqs. (C.7)-(C.7b) of docs/method/crossings.md),
    plus a recorded run's time-driven wheel variance ``q_t Δt`` (m², eq. (C.7c); 0 in the
    simulation: :func:`~pipeline.estimation.filter_definition.time_variance`). ``x`` the pose,
    ``P`` its symmetric covariance; ``motion`` receives (Δs, Δθ).
    """
    model, x, P = arrays.model, arrays.x, arrays.P
    L, q, qh = model[MODEL_AXLE], model[MODEL_WHEEL_VARIANCE], model[MODEL_HEADING_VARIANCE]
    ds, dth = 0.5 * (dl + dr), (dr - dl) / L
    th_m = x[2] + 0.5 * dth
    c, s = np.cos(th_m), np.sin(th_m)
    sss, sst, stt = wheel_noise_entries(dl, dr, L, q, qh, time_variance(model))
    p00, p01, p02, p11, p12, p22 = midpoint_covariance(
        P[0, 0], P[0, 1], P[0, 2], P[1, 1], P[1, 2], P[2, 2], c, s, ds, sss, sst, stt
    )
    P[0, 0], P[1, 1], P[2, 2] = p00, p11, p22
    P[0, 1] = p01
    P[1, 0] = p01
    P[0, 2] = p02
    P[2, 0] = p02
    P[1, 2] = p12
    P[2, 1] = p12
    move(x, arrays.motion, ds, dth, c, s)


@formula
def pose_settle(P: Any) -> None:
    """The pose covariance after an update: its lower triangle from its upper one (the six
    distinct entries the prediction reads)."""
    copy_upper(P, 3)


#: The pose-only filter: the midpoint prediction and the Joseph update by every crossing.
POSE_FILTER = FilterDefinition("pose", POSE_NAMES, pose_predict, pose_settle)


class DeadReckoning(DefinedFilter):
    """``odometry-only``: the midpoint odometry of every seed, its covariance propagated by the
    filter's wheel model; detections are ignored."""

    name: ClassVar[str] = "odometry-only"
    uses_detections: ClassVar[bool] = False
    definition = POSE_FILTER

    def update(self, idx: Index, z: Array, h: Array, H: Array, R: Array) -> tuple[Array, Array]:
        raise TypeError("odometry-only does not use detections")


class BeamEKF(DefinedFilter):
    """``beam-updates``: the extended Kalman filter over ``(x, y, θ)`` with an update at every
    detection (see the module docstring)."""

    name: ClassVar[str] = "beam-updates"
    definition = POSE_FILTER


class UntunedBeamEKF(BeamEKF):
    """``beam-updates-untuned``: the beam-update filter with the untuned, paper-like process
    noise (:meth:`EstimatorModel.untuned`: the wheel term ``estimator.untuned_wheel_sigma``
    alone, no heading random walk). It is kept as a labelled extra condition beside the tuned
    ``beam-updates``, the baseline of every comparison."""

    name: ClassVar[str] = "beam-updates-untuned"
    by_default: ClassVar[bool] = False
    definition = POSE_FILTER

    @staticmethod
    def own_model(model: EstimatorModel) -> EstimatorModel:
        return model.untuned()


class FilterpyPoseFilter:
    """Single-run form of both pose-only filters on filterpy's ``ExtendedKalmanFilter``.

    Parameters
    ----------
    model
        The filter's model.
    pose, pose_covariance
        Initial estimate (3,) and covariance (3, 3).
    """

    def __init__(self, model: EstimatorModel, pose: Array, pose_covariance: Array) -> None:
        self.model = model
        self.ekf = FilterpyBeamEKF(pose, pose_covariance)
        self._motion = (0.0, 0.0)

    def predict(self, dl: float, dr: float) -> None:
        L = self.model.axle_length
        ds, dth = 0.5 * (dl + dr), (dr - dl) / L
        m = self.model
        cov = wheel_noise_covariance(
            np.array([dl]), np.array([dr]), L, m.wheel_variance, m.heading_variance
        )
        self.ekf.predict(ds, dth, var_ds=0.0, var_dth=0.0, noise_cov=cov[0])
        self._motion = (ds, dth)

    @property
    def pose(self) -> Array:
        return self.ekf.s

    @property
    def pose_covariance(self) -> Array:
        return self.ekf.P

    @property
    def state(self) -> Array:
        return self.ekf.s

    def motion(self) -> tuple[float, float]:
        return self._motion

    def update(self, line: ArrayLike, offset: ArrayLike, r: float, z: float) -> tuple[float, float]:
        self.ekf.update(line, offset, r=r, z=z)
        return float(self.ekf.ekf.y[0, 0]), float(self.ekf.ekf.S[0, 0])


def filterpy_untuned(
    model: EstimatorModel, pose: Array, pose_covariance: Array
) -> FilterpyPoseFilter:
    """The single-run form of ``beam-updates-untuned``: :class:`FilterpyPoseFilter` on
    :meth:`EstimatorModel.untuned`."""
    return FilterpyPoseFilter(model.untuned(), pose, pose_covariance)
