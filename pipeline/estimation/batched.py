"""Estimators as components: the interface every batched estimator implements, its single-run
form, and the filter's own model of the robot.

An estimator tracks, for every seed s of a batch, a state whose first three entries are the pose
``(x, y, θ)`` (m, m, rad; world frame) and its covariance. The engine
(:func:`pipeline.sim.epuck.batched.run_epuck`) drives it with three calls:

1. :meth:`BatchEstimator.predict` every control step, with the odometry of every seed: the
   commanded wheel travels ``d_l, d_r`` (m) the step counter reports;
2. :meth:`BatchEstimator.update` when some seeds detect a marking, for that subset only, with
   a scalar measurement of the pose: ``z`` (m), the prediction ``h(x̂)`` and its Jacobian
   ``H = ∂h/∂(x, y, θ)`` (k, 3) at the estimate, and the noise variance ``R`` (m²). Measurements
   are functions of the pose only (eqs. 5-7 moved to the detecting sensor,
   :func:`pipeline.sim.epuck.batched.edge_measurement`), so an estimator whose state carries more
   than the pose pads ``H`` with zeros;
3. reads of :attr:`BatchEstimator.pose` (the controller steers by it), of the pose covariance
   (for association, consistency and plots) and of :meth:`BatchEstimator.motion`, the step's
   ``(Δs, Δθ)`` as the estimator believes it happened (the side of a marking a sensor entered
   through comes from it).

Each estimator also has a single-run form (:class:`SingleEstimator`, one seed, filterpy or
plain numpy, written independently of the vectorized code); the tests run both engines on the
same seeds and require them to agree to 1e-9. Estimators are picked by name from
:mod:`pipeline.estimation.registry`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import ClassVar, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kernel_formulas import joseph_update, nees_adjugate
from .odometry_filters import Travel

Array = NDArray[np.float64]
Index = NDArray[np.intp]

#: The pose part of every estimator's state.
POSE_NAMES = ("x", "y", "theta")


@dataclass(frozen=True)
class EstimatorModel:
    """What the estimators assume about the robot (kept apart from the world's noise).

    Attributes
    ----------
    axle_length
        Nominal axle ``L`` (m): odometry turns wheel travels into ``Δθ = (d_r − d_l)/L``.
    wheel_variance
        ``q_f`` (m² per metre): the variance per distance travelled of each wheel's travel error
        that the pose-only filters assume. They cannot represent the systematic errors and
        cover them with this larger random term (``estimator.wheel_sigma``).
    heading_variance
        ``q_θ`` (rad² per metre of mean wheel travel): the heading random walk the pose-only
        filters add to their wheel term (eq. (C.7b) of docs/method/crossings.md;
        ``estimator.heading_variance``, 0 unless a scenario sets it).
    untuned_wheel_variance
        The wheel term (m² per metre) of the untuned, paper-like pose-only filter
        (``beam-updates-untuned``; ``estimator.untuned_wheel_sigma``), which has no heading
        random walk (:meth:`untuned`).
    calibrating_wheel_variance
        The same for the self-calibrating filter, whose state holds the systematic part: the
        cited random error only (``estimator.calibrating_wheel_sigma``).
    wheel_scale_sigma, axle_scale_sigma
        Prior standard deviations of the self-calibrating filter's wheel and axle ratios about
        their nominal value 1 (ratios, dimensionless).
    wheel_variance_per_second
        ``q_t`` (m² per second): a variance of each wheel's travel error that grows with time
        whatever the motion (odometry drift of a standing robot). Replay's noise models have it
        (``wheel_variance_per_second`` of a dataset's estimator); 0 in the simulation, whose
        wheel errors grow with the distance travelled only.
    scale_variance
        ``q_k`` (per metre of ``|Δs|``): the random walk of each of the self-calibrating
        filter's ratios (``scale_variance_per_metre`` of a dataset's estimator); 0 in the
        simulation, whose ratios are constants of the robot.
    """

    axle_length: float
    wheel_variance: float
    calibrating_wheel_variance: float = 0.0
    wheel_scale_sigma: float = 0.0
    axle_scale_sigma: float = 0.0
    heading_variance: float = 0.0
    untuned_wheel_variance: float = 0.0
    wheel_variance_per_second: float = 0.0
    scale_variance: float = 0.0

    def untuned(self) -> EstimatorModel:
        """The paper-like pose-only model of ``beam-updates-untuned``: the wheel term
        :attr:`untuned_wheel_variance` alone, no heading random walk."""
        return replace(self, wheel_variance=self.untuned_wheel_variance, heading_variance=0.0)


class BatchEstimator(ABC):
    """A filter advanced for many seeds at once (see the module docstring).

    Parameters
    ----------
    model
        The filter's model of the robot.
    pose
        Initial pose estimates (S, 3): m, m, rad.
    pose_covariance
        Initial pose covariance (3, 3), the same for every seed (m², m·rad, rad²).

    Attributes
    ----------
    name
        The registry name (a condition of the experiments).
    uses_detections
        Whether :meth:`update` is ever called (False: dead reckoning).
    replans
        Whether the controller re-plans its schedule after this estimator's updates
        (:mod:`pipeline.sim.epuck.replanning`).
    plan_ratios
        For a re-planning estimator, the wheel and axle ratios its re-plans predict with:
        ``"estimated"`` (the state's ratio estimates when it has them, else nominal),
        ``"nominal"`` (eq. (1)'s kinematics whatever the state holds) or ``"true"`` (each
        robot's true ratios: the ablation's oracle, :func:`pipeline.sim.epuck.batched.plan_state`).
    replan_once
        For a re-planning estimator: instead of re-planning after its updates, re-optimize the
        offline schedule's remaining switching times once, over the whole remaining horizon,
        at the end of the first loop (:meth:`pipeline.sim.epuck.replanning.Replanner.replan_once`).
    by_default
        Whether scenarios run it unless their conditions say otherwise (false: an extra that
        a scenario names, such as ``beam-updates-untuned``).
    state_names
        Names of the state's entries, the pose first.
    """

    name: ClassVar[str]
    uses_detections: ClassVar[bool] = True
    replans: ClassVar[bool] = False
    by_default: ClassVar[bool] = True
    plan_ratios: ClassVar[str] = "estimated"
    replan_once: ClassVar[bool] = False
    state_names: ClassVar[tuple[str, ...]] = POSE_NAMES

    @abstractmethod
    def __init__(self, model: EstimatorModel, pose: Array, pose_covariance: Array) -> None: ...

    @abstractmethod
    def predict(self, dl: Array, dr: Array) -> None:
        """Advance every seed by its odometry step: commanded wheel travels (S,), m."""

    @property
    @abstractmethod
    def pose(self) -> Array:
        """The pose estimates (S, 3); the engine reads but never writes them."""

    @abstractmethod
    def pose_covariance(self, idx: Index | None = None) -> Array:
        """Pose covariances (k, 3, 3) of seeds ``idx`` (all seeds when None)."""

    @abstractmethod
    def packed_pose_covariance(self) -> Array:
        """The six distinct entries (00, 01, 02, 11, 12, 22) of every seed's pose covariance,
        rows of a (6, S) array (the engine logs them every step)."""

    @abstractmethod
    def motion(self, idx: Index) -> Travel:
        """The distance and turn ``(Δs, Δθ)`` (m, rad; (k,)) of the last prediction of seeds
        ``idx``, as estimated."""

    @abstractmethod
    def update(self, idx: Index, z: Array, h: Array, H: Array, R: Array) -> tuple[Array, Array]:
        """Extended Kalman update of seeds ``idx`` (k,) by scalar measurements of the pose.

        Parameters
        ----------
        idx
            Seeds to update (distinct).
        z, h
            Measurements and their predictions at the current estimates (k,), m.
        H
            ``∂h/∂(x, y, θ)`` (k, 3).
        R
            Measurement noise variances (k,), m².

        Returns
        -------
        innovation, variance
            ``ν = z − h`` and its predicted variance ``S = H P Hᵀ + R`` (k,): the normalized
            innovation squared ``ν²/S`` is χ² with one degree of freedom for a consistent filter.
        """

    @property
    def state(self) -> Array:
        """The full state estimates (S, n), columns named by :attr:`state_names` (the pose,
        unless the estimator's state carries more than the pose)."""
        return self.pose

    @property
    @abstractmethod
    def state_variance(self) -> Array:
        """The diagonal of every seed's full covariance (S, n)."""

    @property
    @abstractmethod
    def covariance(self) -> Array:
        """Every seed's full covariance (S, n, n), rows and columns named by
        :attr:`state_names` (a copy)."""

    @abstractmethod
    def set_covariance(self, P: Array) -> None:
        """Replace every seed's full covariance by ``P`` (S, n, n), symmetric. The layout design
        (:mod:`pipeline.design.objective`) sets covariances to read the prediction's affine map
        and to apply updates along a planned path."""


class SingleEstimator(Protocol):
    """The single-run form of a :class:`BatchEstimator` (one seed, scalars and small
    matrices; the filterpy form :func:`pipeline.sim.epuck.filterpy_form.run_filterpy_form`
    drives it). Its constructor takes ``(model, pose (3,), pose_covariance (3, 3))``."""

    def predict(self, dl: float, dr: float) -> None:
        """One odometry step (commanded wheel travels, m)."""

    @property
    def pose(self) -> Array:
        """The pose estimate (3,)."""

    @property
    def pose_covariance(self) -> Array:
        """Its covariance (3, 3)."""

    @property
    def state(self) -> Array:
        """The full state (n,)."""

    def motion(self) -> tuple[float, float]:
        """``(Δs, Δθ)`` of the last prediction."""

    def update(self, line: ArrayLike, offset: ArrayLike, r: float, z: float) -> tuple[float, float]:
        """Update by a crossing of ``line`` (a, b, c; unit normal) seen by the sensor at
        ``offset`` (f, l) in the robot frame: ``h = a s_x + b s_y + c`` at the sensor, measured
        ``z`` with variance ``r``. Returns the innovation and its variance."""


class KalmanUpdate(NamedTuple):
    """The outcome of :func:`kalman_update` for a batch (k,)."""

    state: Array
    """The updated states (k, n)."""
    covariance: Array
    """The updated covariances (k, n, n)."""
    innovation: Array
    """``ν = z − h`` (k,)."""
    variance: Array
    """The innovation variance ``S = H P Hᵀ + R`` (k,)."""


def kalman_update(est: Array, P: Array, z: Array, h: Array, H: Array, R: Array) -> KalmanUpdate:
    """Scalar-measurement EKF update of a batch, Joseph form (as filterpy computes it; eq. (C.12) of
    docs/method/crossings.md).

    Parameters
    ----------
    est, P
        States (k, n) and covariances (k, n, n).
    z, h, R
        Measurements, their predictions and noise variances (k,).
    H
        Jacobians (k, n).

    Returns
    -------
    KalmanUpdate
        ``x + K ν`` with ``K = P Hᵀ / S``; ``(I − K H) P (I − K H)ᵀ + R K Kᵀ``; ``ν = z − h``;
        ``S = H P Hᵀ + R``: :func:`~pipeline.estimation.kernel_formulas.joseph_update` on the
        batch (the seeds as the trailing axis), whose sums run in a fixed order, so a seed's
        update does not depend on the other seeds of the batch.
    """
    k, n = est.shape
    x = np.array(est, dtype=float).T.copy()
    Pt = np.array(P, dtype=float).transpose(1, 2, 0).copy()
    nu, S = joseph_update(x, Pt, np.empty((3, n, n, k)), z, h, np.asarray(H).T, R)
    return KalmanUpdate(x.T, Pt.transpose(2, 0, 1), np.asarray(nu), np.asarray(S))


_FULL = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]])


def full_covariance(P6: Array) -> Array:
    """(6, n) distinct entries → (n, 3, 3) matrices."""
    return np.asarray(P6[_FULL].transpose(2, 0, 1))


def packed_covariance(P: Array) -> Array:
    """(n, 3, 3) matrices → (6, n) distinct entries."""
    return np.stack([P[:, 0, 0], P[:, 0, 1], P[:, 0, 2], P[:, 1, 1], P[:, 1, 2], P[:, 2, 2]])


def pose_nees(error: Array, P6: Array) -> Array:
    """Normalized estimation error squared ``eᵀ P⁻¹ e`` of pose errors (..., 3) under packed
    covariances (6, ...) (m, rad; the heading error wrapped to (−π, π] by the caller).

    For a consistent filter it is χ² with 3 degrees of freedom (:func:`nees_of`; eq. (E.1) of
    docs/method/consistency.md).
    """
    return nees_of(error[..., 0], error[..., 1], error[..., 2], P6)


def nees_of(ex: Array, ey: Array, et: Array, P6: Array) -> Array:
    """``eᵀ P⁻¹ e`` for error components ``ex``, ``ey`` (m), ``et`` (rad) of any one shape and
    packed covariances (6, that shape), written out with the adjugate of the symmetric 3 × 3
    matrix (no batched inverse)."""
    a, b, c, d, e, f = P6  # [[a b c] [b d e] [c e f]]
    return np.asarray(nees_adjugate(ex, ey, et, a, b, c, d, e, f))
