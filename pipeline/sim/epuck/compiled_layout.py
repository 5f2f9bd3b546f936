"""The arrays of the compiled e-puck run (:mod:`pipeline.sim.epuck.compiled`) as the step loop
:func:`~pipeline.sim.epuck.compiled_step.advance` reads and writes them: the model's scalars
and flags, the world's markings and schedule, a block of seeds' first draws and initial
state, and the outputs over all seeds with their conversion to the fields of
:class:`~pipeline.sim.epuck.recording.EpuckRun`. Every size reaches the loop as an array shape
and every parameter as an array entry, so no scenario or estimator recompiles it."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...estimation.kernels import EstimatorKernel, KernelArrays, model_array
from . import compiled_step as step
from . import config as epuck_config
from .batched import initial_estimate
from .compiled_draws import _SeedDraws
from .config import (
    ENTRY_CLIP,
    ENTRY_DEPTH_MAX,
    EpuckConfig,
)
from .recording import state_nees_of, state_schedule
from .sensing import GRAZING_SIGMAS

#: The :class:`EpuckRun` fields of the seeds' counters, by column (``DETECTED …`` of
#: :mod:`~pipeline.sim.epuck.compiled_step`).
COUNTERS = ("detected", "missed", "false_detections", "misassociated", "rejected", "grazing")


def _parameters(cfg: EpuckConfig) -> NDArray[np.float64]:
    """The scalars of the model, in the order of the ``DT …`` indices of
    :mod:`~pipeline.sim.epuck.compiled_step`."""
    prm = cfg.params
    return np.array(
        [
            cfg.dt,
            prm.axle_length,
            prm.max_wheel_speed,
            cfg.wheel_variance,
            cfg.cos_power,
            cfg.fade,
            cfg.width,
            cfg.debounce,
            cfg.miss_probability,
            cfg.false_rate,
            cfg.sensor_sigma,
            cfg.entry_reach(),
            cfg.gate,
            GRAZING_SIGMAS,
            ENTRY_CLIP,
            ENTRY_DEPTH_MAX,
        ],
        dtype=np.float64,
    )


def _rows(values: list[NDArray[np.float64]], n: int) -> NDArray[np.float64]:
    """Per-seed vectors as rows of an (S, n) array (also for no seeds)."""
    return np.array(values, dtype=np.float64).reshape(-1, n)


def _flags(*, labelled: bool, updates: bool, code: int, record: bool) -> NDArray[np.int64]:
    """The flag array of :func:`~pipeline.sim.epuck.compiled_step.advance`."""
    out = np.zeros(4, dtype=np.int64)
    out[step.LABELLED], out[step.UPDATES] = labelled, updates
    out[step.CODE], out[step.RECORD] = code, record
    return out


def _f64(a: Any) -> NDArray[np.float64]:
    """A writable C-contiguous copy (one compiled signature whatever the input's flags)."""
    return np.array(a, dtype=np.float64, order="C")


def _i64(a: Any) -> NDArray[np.int64]:
    """A writable C-contiguous copy, of integers."""
    return np.array(a, dtype=np.int64, order="C")


@dataclass
class _Outputs:
    """The run's arrays over all seeds, filled seed by seed: the :class:`EpuckRun` fields of
    their names, the counters (S, 6) (:data:`COUNTERS`) and the state slot of each step."""

    position_error: NDArray[np.float64]
    heading_error: NDArray[np.float64]
    tracking_error: NDArray[np.float64]
    nees: NDArray[np.float64]
    state: NDArray[np.float64]
    state_variance: NDArray[np.float64]
    state_covariance: NDArray[np.float64]
    state_pose_error: NDArray[np.float64]
    counts: NDArray[np.int64]
    state_steps: NDArray[np.int64]
    slot: NDArray[np.int64]

    @classmethod
    def empty(cls, *, seeds: int, n_steps: int, dt: float, n_state: int) -> _Outputs:
        """Arrays for ``seeds`` seeds over ``n_steps`` steps of ``dt`` (s), ``n_state`` states."""
        S, N = seeds, n_steps
        state_steps = state_schedule(dt, N)
        slot = np.full(N + 1, -1, dtype=np.int64)
        slot[state_steps] = np.arange(state_steps.size)
        samples = (S, state_steps.size, n_state)
        return cls(
            np.empty((S, N + 1)),
            np.empty((S, N + 1)),
            np.empty((S, N + 1)),
            np.empty((S, N + 1)),
            np.empty(samples),
            np.empty(samples),
            np.empty((*samples, n_state)),
            np.empty((S, state_steps.size, 3)),
            np.zeros((S, 6), dtype=np.int64),
            state_steps,
            slot,
        )

    def of_seed(self, si: int, rec: tuple[NDArray[np.float64], ...]) -> tuple[Any, ...]:
        """The ``out`` tuple of :func:`~pipeline.sim.epuck.compiled_step.advance` for seed
        ``si`` with its recorded arrays ``rec``."""
        errors = (self.position_error, self.heading_error, self.tracking_error, self.nees)
        states = (self.state, self.state_variance, self.state_covariance, self.state_pose_error)
        return (self.slot, *(a[si] for a in errors), *(a[si] for a in states), *rec)

    def run_fields(self, ratios: NDArray[np.float64], names: tuple[str, ...]) -> dict[str, Any]:
        """The arrays as the :class:`EpuckRun` fields of their names, the counters by
        :data:`COUNTERS`, and the full-state NEES of the seeds of true ``ratios`` (S, 3) for
        an estimator of state ``names`` (:func:`~pipeline.sim.epuck.recording.state_nees_of`)."""
        own = ("counts", "slot", "state_covariance", "state_pose_error")
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in own}
        counters = {name: self.counts[:, i].copy() for i, name in enumerate(COUNTERS)}
        full = state_nees_of(
            self.state, self.state_covariance, self.state_pose_error, ratios, names
        )
        return arrays | counters | {"state_nees": full}


class _Start(NamedTuple):
    """A block of seeds' draws, true ratios and initial estimator arrays, and the rest of their
    state laid out for the block at once (a seed's rows are views: :meth:`seed`): true pose and
    speeds (S, 5), passes (S, M), entry thresholds (S, M), last detections (S, M), first entry
    blocks (S, ENTRY_BLOCK, M) and their next entries (S, M)."""

    draws: list[_SeedDraws]
    ratios: NDArray[np.float64]
    kernels: list[KernelArrays]
    dynamics: NDArray[np.float64]
    passing: NDArray[np.bool_]
    thresholds: NDArray[np.float64]
    last_detection: NDArray[np.float64]
    entries: NDArray[np.float64]
    next_entry: NDArray[np.int64]

    def seed(self, si: int, counts: NDArray[np.int64]) -> tuple[Any, ...]:
        """The ``seed`` tuple of :class:`~pipeline.sim.epuck.compiled_step.Loop` for seed
        ``si`` of the block, counting into ``counts`` (6,)."""
        return (
            self.dynamics[si],
            self.passing[si],
            self.thresholds[si],
            self.last_detection[si],
            self.entries[si],
            self.next_entry[si],
            self.draws[si].next_entries,
            counts,
        )


def _start(
    cfg: EpuckConfig,
    words: NDArray[np.uint64],
    kernel: EstimatorKernel,
    work: NDArray[np.float64],
) -> _Start:
    """A block of seeds' streams (their children's state words ``words`` (S, 4, 4),
    :class:`~.compiled_draws._SeedDraws`), their first draws and initial state at once (as
    run_epuck does: every formula here is elementwise, so a seed's values do not depend on the
    block); the update's scratch ``work`` (3, n, n) is shared by the block's seeds."""
    S, M = len(words), cfg.n_markings
    sensing = cfg.miss_probability > 0.0 or cfg.false_rate > 0.0
    draws = [_SeedDraws(w, M, cfg.population, sensing) for w in words]
    ratios = np.stack(cfg.robot_ratios(_rows([d.ratio_normals for d in draws], 3)), axis=1)
    est0, p0 = initial_estimate(cfg, _rows([d.initial for d in draws], 3))
    model = kernel.model(cfg.estimator_model())
    s0, P0 = kernel.initial(model, est0, p0)
    model_row = _f64(model_array(model))
    kernels = [KernelArrays(model_row, _f64(x), _f64(P0), np.zeros(2), work) for x in s0]
    first = np.array([d.first_entries for d in draws]).reshape(S, epuck_config.ENTRY_BLOCK, M)
    thr0 = _f64(cfg.entry_thresholds(first[:, 0]).reshape(S, M))
    dynamics = np.empty((S, 5))
    dynamics[:] = [*map(float, cfg.x0), cfg.v0, cfg.w0]
    return _Start(
        draws,
        ratios,
        kernels,
        dynamics,
        np.zeros((S, M), dtype=np.bool_),
        thr0,
        np.full((S, M), -np.inf),
        first,
        np.ones((S, M), dtype=np.int64),
    )


def _world(cfg: EpuckConfig) -> tuple[NDArray[Any], ...]:
    """The ``world`` tuple of :class:`~pipeline.sim.epuck.compiled_step.Loop`."""
    N, marks = cfg.n_steps, cfg.markings
    return (
        _f64(cfg.landmarks),
        _f64(cfg.gain),
        _i64(cfg.mode_of_step[:N]),
        _f64(cfg.desired[: N + 1]),
        _f64(marks.lines),
        _i64(marks.kind),
        _f64(marks.start),
        _f64(marks.direction),
        _f64(marks.length),
        _f64(cfg.params.sensor_offsets()),
    )
