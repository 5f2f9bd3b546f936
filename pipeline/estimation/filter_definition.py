"""A filter written once: its prediction and its update as formulas on one seed's arrays, from
which the batched numpy form and the compiled kernel are both derived.

A :class:`FilterDefinition` holds a filter's state layout (:attr:`~FilterDefinition.state_names`,
the pose ``(x, y, θ)`` first: m, m, rad, world frame), its initial state, its prediction (the
motion model and its process noise: a :func:`~pipeline.estimation.kernel_formulas.formula` that
changes :class:`KernelArrays` in place) and how its covariance is kept symmetric after the
update (:attr:`~FilterDefinition.settle`). The update itself is the same for every filter: the
scalar measurement of the pose (eqs. 5-7 at the sensor), its Jacobian ``∂h/∂(x, y, θ)`` padded
with zeros beyond the pose, by the Joseph form of
:func:`~pipeline.estimation.kernel_formulas.joseph_update` (eq. (C.12) of
docs/method/crossings.md), written there once.

**One seed's arrays, or many.** Every formula indexes its arrays by the state's entries only:
``x[i]``, ``P[i, j]``. numba compiles it for one seed, where ``x`` is (n,) and ``P`` (n, n)
(:mod:`pipeline.estimation.kernels`); numpy evaluates the same function on arrays with the seeds
as a trailing axis, ``x`` (n, S) and ``P`` (n, n, S), where ``x[i]`` and ``P[i, j]`` are the
(S,) rows of every seed (:class:`DefinedFilter`, the batched form). Both run the same IEEE
operations in the same order, so the two forms give the same bits. Replay calls the same
functions on one recorded run's ``x`` (n,) and ``P`` (n, n) (:class:`SingleRun`), with the
terms of a recorded run's noise model (:data:`MODEL_WHEEL_TIME_VARIANCE`,
:data:`MODEL_SCALE_VARIANCE`) that are zero in the simulation.

Adding a filter is one module (its definition and a :class:`DefinedFilter` subclass naming it,
with its single-run cross-check) and one line of :data:`pipeline.estimation.registry.ENTRIES`:
the simulation's engines and replay's recorded runs are then all advanced by its formulas.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .batched import Array, BatchEstimator, EstimatorModel, Index
from .kernel_formulas import T, formula, joseph_update
from .odometry_filters import Travel

#: Entries of the model array (:func:`model_array`).
MODEL_AXLE, MODEL_WHEEL_VARIANCE, MODEL_CALIBRATING_VARIANCE, MODEL_HEADING_VARIANCE = 0, 1, 2, 3
#: Entries of the model array for the noise of recorded runs (zero in the simulation): the
#: per-second wheel variance ``q_t``, the ratios' random walk ``q_k`` and the duration ``Δt`` of
#: the step being predicted (set before each prediction by :class:`SingleRun`).
MODEL_WHEEL_TIME_VARIANCE, MODEL_SCALE_VARIANCE, MODEL_STEP_SECONDS = 4, 5, 6


def model_array(model: EstimatorModel) -> Array:
    """The estimator model as the formulas read it: ``(L (m), q_f, q_c (m² per metre),
    q_θ (rad² per metre), q_t (m² per second), q_k (per metre), Δt (s))``, ``Δt = 0`` (a
    caller whose wheel noise has a per-second term sets it at each prediction)."""
    return np.array(
        [
            model.axle_length,
            model.wheel_variance,
            model.calibrating_wheel_variance,
            model.heading_variance,
            model.wheel_variance_per_second,
            model.scale_variance,
            0.0,
        ]
    )


@formula
def time_variance(model: Any) -> T:
    """The variance (m²) each wheel's travel gains over the step being predicted whatever the
    motion, ``q_t Δt`` (:data:`MODEL_WHEEL_TIME_VARIANCE` × :data:`MODEL_STEP_SECONDS`; zero in
    the simulation, whose wheel errors grow with the distance only)."""
    return model[MODEL_WHEEL_TIME_VARIANCE] * model[MODEL_STEP_SECONDS]


class KernelArrays(NamedTuple):
    """The arrays a filter's formulas change in place: one seed's (compiled) or every seed's,
    the seeds as the trailing axis (numpy).

    Attributes
    ----------
    model
        The estimator model (:func:`model_array`).
    x
        The state (n,) or (n, S), the pose ``(x, y, θ)`` first (m, m, rad, world frame).
    P
        Its covariance (n, n) or (n, n, S).
    motion
        The step's estimated ``(Δs, Δθ)`` (m, rad), (2,) or (2, S), set by the prediction.
    work
        Scratch (3, n, n) or (3, n, n, S) of the update.
    """

    model: Any
    x: Any
    P: Any
    motion: Any
    work: Any


@formula
def move(x: Any, motion: Any, ds: T, dth: T, c: T, s: T) -> None:
    """The pose ``x[:3]`` moved by ``Δs`` (m) along the midpoint heading of cosine ``c`` and sine
    ``s`` and turned by ``Δθ`` (rad), in place; ``motion`` receives (Δs, Δθ)."""
    x[0] = x[0] + ds * c
    x[1] = x[1] + ds * s
    x[2] = x[2] + dth
    motion[0] = ds
    motion[1] = dth


@formula
def symmetrize(P: Any, n: int) -> None:
    """``P ← (P + Pᵀ)/2`` in place over the first ``n`` rows and columns."""
    for i in range(n):
        for j in range(i):
            m = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = m
            P[j, i] = m


@formula
def copy_upper(P: Any, n: int) -> None:
    """``P``'s lower triangle set from its upper one, in place, over the first ``n`` rows."""
    for i in range(n):
        for j in range(i):
            P[i, j] = P[j, i]


#: ``(model, poses (S, 3), pose covariance (3, 3)) → (states (S, n), covariance (n, n))``.
Initial = Callable[[EstimatorModel, Array, Array], tuple[Array, Array]]


def pose_initial(model: EstimatorModel, pose: Array, pose_covariance: Array) -> tuple[Array, Array]:
    """The initial state of a filter over the pose alone: the pose estimates (S, 3) and their
    covariance (3, 3)."""
    return np.array(pose, dtype=float).reshape(-1, 3), np.array(pose_covariance, dtype=float)


@dataclass(frozen=True)
class FilterDefinition:
    """A filter's formulas, written once (see the module docstring).

    Attributes
    ----------
    name
        What the definition is called (kernels and messages name it; the registry names the
        conditions that use it).
    state_names
        The state's entries, the pose ``(x, y, θ)`` first.
    predict
        ``predict(arrays, d_l, d_r)``: the prediction from the commanded wheel travels
        ``d_l, d_r`` (m), in place on :class:`KernelArrays`, leaving the step's estimated
        ``(Δs, Δθ)`` in ``arrays.motion``: a :func:`~pipeline.estimation.kernel_formulas.formula`.
    settle
        ``settle(P)``: the covariance made symmetric after the Joseph update, in place
        (a formula).
    initial
        The initial states and covariance from the pose prior (:data:`Initial`).
    compiled
        Whether the compiled engine runs it (False: the filter's formulas use what numba does not
        compile; the engine then warns or refuses, never falls back silently).
    """

    name: str
    state_names: tuple[str, ...]
    predict: Callable[..., None]
    settle: Callable[[Any], None]
    initial: Initial = pose_initial
    compiled: bool = True

    @property
    def n(self) -> int:
        """The state's size."""
        return len(self.state_names)

    def update(self, arrays: KernelArrays, z: T, h: T, H: Any, R: T) -> tuple[T, T]:
        """:func:`~pipeline.estimation.kernel_formulas.joseph_update`, then :attr:`settle`
        (numpy's form; the compiled one is made by :mod:`pipeline.estimation.kernels`)."""
        nu, S = joseph_update(arrays.x, arrays.P, arrays.work, z, h, H, R)
        self.settle(arrays.P)
        return nu, S


class DefinedFilter(BatchEstimator):
    """The batched numpy form of a :class:`FilterDefinition`: every seed's state (n, S) and
    covariance (n, n, S), the seeds as the trailing axis, advanced by the definition's own
    formulas.

    ``x`` (n, S) and ``cov`` (n, n, S) hold them; :attr:`P` and :attr:`state` are views of
    them in the seeds-first layout (S, n, n) and (S, n). A subclass names its
    :attr:`definition` in its own body; it is then the filter the compiled
    engine runs too (:func:`pipeline.estimation.kernels.kernel_of`). A subclass that inherits
    the definition without naming it (a re-planning estimator, say, which adds Python between the
    steps) is another filter: it has no compiled form unless it names the definition itself.

    Attributes
    ----------
    definition
        The filter's formulas.
    """

    definition: ClassVar[FilterDefinition]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """A subclass that names a definition takes its state's names from it."""
        super().__init_subclass__(**kwargs)
        if "definition" in vars(cls):
            cls.state_names = cls.definition.state_names

    @staticmethod
    def own_model(model: EstimatorModel) -> EstimatorModel:
        """The filter's own model from the scenario's (the model itself unless a subclass
        changes it: :meth:`EstimatorModel.untuned` for ``beam-updates-untuned``)."""
        return model

    def __init__(self, model: EstimatorModel, pose: Array, pose_covariance: Array) -> None:
        self.model = self.own_model(model)
        d = self.definition
        s0, P0 = d.initial(self.model, pose, pose_covariance)
        S = s0.shape[0]
        self.x = np.ascontiguousarray(np.asarray(s0, dtype=float).T)
        self.cov = np.ascontiguousarray(np.repeat(np.asarray(P0, dtype=float)[:, :, None], S, 2))
        self._motion = np.zeros((2, S))
        self._model_row = model_array(self.model)

    def predict(self, dl: Array, dr: Array) -> None:
        arrays = KernelArrays(self._model_row, self.x, self.cov, self._motion, None)
        self.definition.predict(arrays, np.asarray(dl, dtype=float), np.asarray(dr, dtype=float))

    @property
    def P(self) -> Array:
        """Every seed's covariance (S, n, n), a view of :attr:`cov` (n, n, S)."""
        return np.asarray(self.cov.transpose(2, 0, 1))

    @property
    def pose(self) -> Array:
        return np.asarray(self.x[:3].T)

    @property
    def state(self) -> Array:
        return np.asarray(self.x.T)

    def pose_covariance(self, idx: Index | None = None) -> Array:
        P = self.cov[:3, :3] if idx is None else self.cov[:3, :3, idx]
        return np.ascontiguousarray(P.transpose(2, 0, 1))

    def packed_pose_covariance(self) -> Array:
        C = self.cov
        return np.stack([C[0, 0], C[0, 1], C[0, 2], C[1, 1], C[1, 2], C[2, 2]])

    def motion(self, idx: Index) -> Travel:
        return Travel(self._motion[0, idx], self._motion[1, idx])

    def update(self, idx: Index, z: Array, h: Array, H: Array, R: Array) -> tuple[Array, Array]:
        n, k = self.x.shape[0], idx.size
        Hn = np.zeros((n, k))
        Hn[:3] = np.asarray(H).T
        x, P = self.x[:, idx], self.cov[:, :, idx]
        arrays = KernelArrays(self._model_row, x, P, None, np.empty((3, n, n, k)))
        nu, S = self.definition.update(arrays, z, h, Hn, R)
        self.x[:, idx], self.cov[:, :, idx] = x, P
        return nu, S

    @property
    def state_variance(self) -> Array:
        return np.stack([self.cov[i, i] for i in range(self.x.shape[0])], axis=1)

    @property
    def covariance(self) -> Array:
        return np.array(self.cov.transpose(2, 0, 1))

    def set_covariance(self, P: Array) -> None:
        self.cov = np.ascontiguousarray(np.asarray(P, dtype=float).transpose(1, 2, 0))


class SingleRun:
    """One recorded run through a :class:`FilterDefinition`: the form replay runs.

    The state ``x`` (n,) and covariance ``P`` (n, n) of the one run are one seed's arrays, the
    layout the compiled kernel gives its formulas; the definition's own
    :attr:`~FilterDefinition.predict` and :meth:`~FilterDefinition.update` change them in
    place, called on them directly (numpy evaluates the formulas on the entries one at a time),
    so a recorded run is advanced by the same formulas as the simulation's seeds, in the same
    order. The model may carry the terms of a recorded run's noise (``q_t``, ``q_k``:
    :class:`~pipeline.estimation.batched.EstimatorModel`), which are zero in the simulation.

    Parameters
    ----------
    definition
        The filter's formulas.
    model
        Its model (the wheel variances, the axle, ...).
    state, covariance
        The initial state (n,) (pose first: m, m, rad, world frame) and covariance (n, n).
    """

    def __init__(
        self, definition: FilterDefinition, model: EstimatorModel, state: Array, covariance: Array
    ) -> None:
        n = definition.n
        self.definition = definition
        self.model = model_array(model)
        self.x = np.array(state, dtype=float).reshape(n)
        self.P = np.array(covariance, dtype=float).reshape(n, n)
        self.motion = np.zeros(2)
        self._work = np.empty((3, n, n))
        self._H = np.zeros(n)

    @classmethod
    def initial(
        cls, definition: FilterDefinition, model: EstimatorModel, pose: Array, pose_cov: Array
    ) -> SingleRun:
        """The run from the definition's initial state for the pose prior ``pose`` (3,) and
        ``pose_cov`` (3, 3) (:attr:`FilterDefinition.initial`)."""
        s0, P0 = definition.initial(model, np.asarray(pose, dtype=float)[None], pose_cov)
        return cls(definition, model, s0[0], P0)

    def predict(self, dl: float, dr: float, dt: float = 0.0) -> None:
        """The prediction by the wheel travels ``dl``, ``dr`` (m) over ``dt`` seconds (the
        duration only the per-second wheel variance reads), in place; :attr:`motion`
        receives the step's estimated ``(Δs, Δθ)`` (m, rad)."""
        self.model[MODEL_STEP_SECONDS] = dt
        arrays = KernelArrays(self.model, self.x, self.P, self.motion, None)
        self.definition.predict(arrays, float(dl), float(dr))

    def update(self, z: float, h: float, H: Array, R: float) -> tuple[float, float]:
        """The definition's update (the Joseph form, then its settling) by the scalar
        measurement ``z`` (m) of prediction ``h`` and Jacobian ``H`` (its first entries; zeros
        beyond), variance ``R`` (m²), in place; the innovation ``ν = z − h`` (m) and its
        variance ``S`` (m²)."""
        Hn = self._H
        Hn[:] = 0.0
        Hv = np.asarray(H, dtype=float).reshape(-1)
        Hn[: Hv.shape[0]] = Hv
        arrays = KernelArrays(self.model, self.x, self.P, None, self._work)
        nu, S = self.definition.update(arrays, float(z), float(h), Hn, float(R))
        return float(nu), float(S)
