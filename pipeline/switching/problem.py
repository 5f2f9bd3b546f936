"""What a switching-time problem fixes (paper sec. IV): the cost of eq. (16), the schedule whose
interior switching times are the unknowns (:class:`SwitchingProblem`), and the sampled x_d the
sec. IV-C heuristic builds a schedule for (:class:`TrackingProblem`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .modes import Mode

DesiredFunction = Callable[[float], NDArray[np.float64]]


@dataclass(frozen=True)
class QuadraticTracking:
    """The cost ``J = ∫ (x − x_d(t))ᵀ W (x − x_d(t)) dt`` (eq. 16 with the norm squared;
    eq. (T.2) of docs/method/switching.md).

    Attributes
    ----------
    weight
        W, shape (n, n), symmetric positive semi-definite (a 1-D array is taken as a diagonal).
    desired
        ``t ↦ x_d(t)``, shape (n,).
    samples
        Optional ``(t, x)``: x_d's samples, times (N,) s and states (N, n), when ``desired``
        interpolates them (:meth:`sampled`); such a cost takes the compiled path.
    """

    weight: NDArray[np.float64]
    desired: DesiredFunction
    samples: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    def matrix(self) -> NDArray[np.float64]:
        """W as an (n, n) array."""
        w = np.asarray(self.weight, dtype=float)
        return np.diag(w) if w.ndim == 1 else w

    @classmethod
    def sampled(cls, weight: ArrayLike, t: ArrayLike, x: ArrayLike) -> QuadraticTracking:
        """The cost with x_d given by samples ``t`` (N,) s and ``x`` (N, n), linearly
        interpolated and held constant outside (as
        :class:`pipeline.trajectories.SampledTrajectory`); such a cost takes the compiled path."""
        ts = np.ascontiguousarray(t, dtype=float).reshape(-1)
        xs = np.ascontiguousarray(x, dtype=float).reshape(ts.size, -1)

        def at(tt: float) -> NDArray[np.float64]:
            if tt <= ts[0]:
                return np.asarray(xs[0].copy())
            if tt >= ts[-1]:
                return np.asarray(xs[-1].copy())
            i = int(np.searchsorted(ts, tt, side="right")) - 1
            w = (tt - ts[i]) / (ts[i + 1] - ts[i])
            return np.asarray((1.0 - w) * xs[i] + w * xs[i + 1])

        return cls(np.asarray(weight, dtype=float), at, (ts, xs))

    @classmethod
    def constant(cls, weight: ArrayLike, target: ArrayLike) -> QuadraticTracking:
        """The cost with a constant x_d = ``target``."""
        return cls.sampled(weight, [0.0], np.asarray(target, dtype=float).reshape(1, -1))


def _state(x0: ArrayLike) -> NDArray[np.float64]:
    """``x0`` as a contiguous float vector (n,)."""
    x = np.ascontiguousarray(x0, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"x0 must be a non-empty state vector, got shape {x.shape}")
    return x


@dataclass(frozen=True)
class SwitchingProblem:
    """The fixed parts of a schedule whose m − 1 interior switching times τ are the unknowns:
    mode ``sequence[i]`` runs on ``[τ_i, τ_{i+1})`` (eq. 9) from ``x0`` at ``t0`` to ``tf``,
    under the cost J of eq. (16), squared.

    Attributes
    ----------
    modes
        The available modes.
    sequence
        Indices into ``modes``, one per segment (m ≥ 1 of them); stored as a tuple of ints.
    x0
        State at ``t0``, shape (n,); stored as a contiguous float array.
    t0, tf
        The horizon (s), ``t0 ≤ tf``.
    cost
        The tracking cost.

    Raises
    ------
    ValueError
        For an empty sequence, a mode index outside ``modes``, an ``x0`` that is not a vector,
        or ``tf < t0``.
    """

    modes: Sequence[Mode]
    sequence: Sequence[int]
    x0: NDArray[np.float64]
    t0: float
    tf: float
    cost: QuadraticTracking

    def __post_init__(self) -> None:
        sequence = tuple(map(int, self.sequence))
        if not sequence:
            raise ValueError("a schedule needs at least one mode")
        if min(sequence) < 0 or max(sequence) >= len(self.modes):
            raise ValueError(f"mode indices must be in [0, {len(self.modes)}), got {sequence}")
        if self.tf < self.t0:
            raise ValueError(f"the horizon must end after it starts, got [{self.t0}, {self.tf}]")
        object.__setattr__(self, "sequence", sequence)
        object.__setattr__(self, "x0", _state(self.x0))
        object.__setattr__(self, "t0", float(self.t0))
        object.__setattr__(self, "tf", float(self.tf))


@dataclass(frozen=True)
class TrackingProblem:
    """What the sec. IV-C heuristic builds a schedule for: the modes, the landmarks they chase,
    x_d sampled on the horizon ``[desired_t[0], desired_t[-1]]``, the start and the cost.

    Attributes
    ----------
    modes
        One chase mode per landmark, in landmark order.
    landmarks
        Landmark positions (k, 2), m (world frame).
    desired_t, desired_x
        x_d sampled: times (N,) s, increasing, and states (N, n).
    x0
        State at ``desired_t[0]``, shape (n,).
    cost
        The tracking cost (its x_d must agree with the samples).

    Raises
    ------
    ValueError
        For no samples, samples of mismatched lengths, or an ``x0`` that is not a vector.
    """

    modes: Sequence[Mode]
    landmarks: NDArray[np.float64]
    desired_t: NDArray[np.float64]
    desired_x: NDArray[np.float64]
    x0: NDArray[np.float64]
    cost: QuadraticTracking

    def __post_init__(self) -> None:
        t = np.asarray(self.desired_t, dtype=float).reshape(-1)
        x = np.asarray(self.desired_x, dtype=float)
        if t.size == 0 or x.ndim != 2 or x.shape[0] != t.size:
            raise ValueError(f"need x_d samples (N, n) at N times, got {x.shape} at {t.size}")
        landmarks = np.asarray(self.landmarks, dtype=float).reshape(-1, 2)
        object.__setattr__(self, "landmarks", landmarks)
        object.__setattr__(self, "desired_t", t)
        object.__setattr__(self, "desired_x", x)
        object.__setattr__(self, "x0", _state(self.x0))

    @property
    def t0(self) -> float:
        """Start of the horizon (s)."""
        return float(self.desired_t[0])

    @property
    def tf(self) -> float:
        """End of the horizon (s)."""
        return float(self.desired_t[-1])

    def switching(self, sequence: Sequence[int]) -> SwitchingProblem:
        """The switching-time problem of the mode sequence ``sequence`` on this horizon."""
        return SwitchingProblem(self.modes, sequence, self.x0, self.t0, self.tf, self.cost)
