"""The e-puck experiment of sec. V compiled with numba: one seed's whole run in a fused step
loop, for the estimators that have a compiled kernel (:data:`pipeline.estimation.kernels.KERNELS`).

It runs the model of :func:`pipeline.sim.epuck.batched.run_epuck` (documented there: see its
module docstring) and returns the same :class:`~pipeline.sim.epuck.batched.EpuckRun`; the
tests hold both to 1e-9 and to identical counts and event logs. Per control step, in one compiled
loop: the chase law (eq. 17) from the estimate, integrated and saturated into wheel speeds
(:func:`~pipeline.robots.wheel_speeds`); the true motion with its random and systematic wheel
errors (:func:`~pipeline.sim.epuck.batched.true_travel`); the estimator's prediction; the ground
sensors against every marking (lines, segments, rays; entry thresholds, debounce, misses, false
detections); the association of anonymous detections
(:func:`~pipeline.sim.epuck.sensing.associate`); the edge measurement at the detecting sensor
(eqs. 5-7, :func:`~pipeline.sim.epuck.sensing.edge_measurement`); the update; and the errors
and NEES (:func:`~pipeline.estimation.batched.nees_of`) at the step. The loop is
:func:`pipeline.sim.epuck.compiled_step.advance`; this module draws the random numbers, lays
out the arrays and collects the result.

The random numbers are the draws of :class:`~pipeline.sim.epuck.config.SeedStreams`, bit for bit:
the same per-seed generators, drawn in Python a chunk of steps at a time (:class:`_SeedDraws`).
The entry normals are consumed as the run goes (a refill redraws all of a seed's columns); the
next block is always drawn ahead, and the loop stops after a step that used it so that Python
draws the one after. Each seed runs over all its steps at once, so small batches are as fast per
robot-step as large ones.

The seeds run in blocks (of at most :data:`BLOCK_SEEDS`, at least :data:`BLOCKS_PER_THREAD`
blocks per thread) on ``threads`` threads (default: every core the
process may run on, :func:`available_threads`): the step loop releases the GIL (``nogil``) and so
does numpy while it fills the draws, so the threads run side by side except for the Python
between the calls. A seed's run reads only its own streams and writes only its own rows (each
thread has its own scratch arrays), and the blocks' event logs are joined in seed order, so
the run is the same, bit for bit, on any number of threads.

The loop compiles once (about 7-10 s) into numba's on-disk cache; a fresh process then loads it
in a fraction of a second (the cache directory is named by the content of every module with
compiled code, :mod:`pipeline.numba_cache`, so an edit of the kernels recompiles it). Every
size (steps, markings, sensors, state) reaches it as an array shape and every parameter as an
array entry, so no scenario or estimator recompiles it.
"""

from __future__ import annotations

import queue
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...estimation.kernels import KERNELS, EstimatorKernel, KernelArrays, kernel_of, model_array
from ...estimation.registry import estimator
from ..threads import available_threads
from . import compiled_step as step
from . import config as epuck_config
from .batched import initial_estimate
from .compiled_events import EventLog, events_of, nis_of
from .config import (
    ENTRY_CLIP,
    ENTRY_DEPTH_MAX,
    EpuckConfig,
    substream,
)
from .recording import EpuckRun, state_nees_of, state_schedule
from .sensing import GRAZING_SIGMAS

#: Steps of random numbers drawn per chunk (any value gives the same draws).
CHUNK_STEPS = 8192
#: Seeds per block at most, the unit of work of a thread (any value gives the same runs).
BLOCK_SEEDS = 16
#: Blocks per thread at least (smaller blocks for smaller batches), so that the threads end
#: together.
BLOCKS_PER_THREAD = 4
#: Rows of a seed's event log between two drains.
EVENT_LOG = 1024
#: The :class:`EpuckRun` fields of the seeds' counters, by column (``DETECTED …`` of
#: :mod:`~pipeline.sim.epuck.compiled_step`).
COUNTERS = ("detected", "missed", "false_detections", "misassociated", "rejected", "grazing")


class _SeedDraws:
    """One seed's streams of :class:`~pipeline.sim.epuck.config.SeedStreams`, drawn in the same
    order: the motion stream (child 0: 3 initial normals, then 2 wheel normals per step), the
    sensing stream (child 1: M + 3 uniforms per step), the robot stream (child 2: 3 ratio normals,
    for a population) and the entry stream (child 3: blocks of ``ENTRY_BLOCK × M`` normals, the
    first two drawn here). Without misses and false detections (``sensing`` False) the uniforms
    are never read, and the sensing stream is not drawn at all."""

    def __init__(
        self, seed: np.random.SeedSequence, n_markings: int, population: bool, sensing: bool
    ) -> None:
        self.motion = np.random.default_rng(substream(seed, 0))
        self.sensing = np.random.default_rng(substream(seed, 1)) if sensing else None
        self.initial = self.motion.standard_normal(3)
        self.ratio_normals = (
            np.random.default_rng(substream(seed, 2)).standard_normal(3)
            if population
            else np.zeros(3)
        )
        self.entry = np.random.default_rng(substream(seed, 3))
        self.m = n_markings
        self.first_entries = self.entry_block()
        self.next_entries = self.entry_block()

    def steps(self, normals: NDArray[np.float64], uniforms: NDArray[np.float64]) -> None:
        """Fill ``normals`` (n, 2) and ``uniforms`` (n, M + 3) with the next n steps' draws."""
        self.motion.standard_normal(out=normals)
        if self.sensing is not None:
            self.sensing.random(out=uniforms)

    def entry_block(self) -> NDArray[np.float64]:
        """The next block of entry normals (ENTRY_BLOCK, M); the block size is read when drawn,
        as :class:`SeedStreams` reads it."""
        return self.entry.standard_normal((epuck_config.ENTRY_BLOCK, self.m))


def has_kernel(condition: str) -> bool:
    """Whether ``condition`` (a registry name) has a compiled kernel for the estimator the
    registry names (a condition registered anew with another class has none)."""
    return kernel_of(condition) is not None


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
    """A block of seeds' draws, true ratios, initial estimator arrays and first entry blocks and
    thresholds."""

    draws: list[_SeedDraws]
    ratios: NDArray[np.float64]
    kernels: list[KernelArrays]
    entries: NDArray[np.float64]
    thresholds: NDArray[np.float64]

    def seed(self, si: int, cfg: EpuckConfig, counts: NDArray[np.int64]) -> tuple[Any, ...]:
        """The ``seed`` tuple of :class:`~pipeline.sim.epuck.compiled_step.Loop` for seed
        ``si`` of the block, counting into ``counts`` (6,)."""
        M = cfg.n_markings
        return (
            np.array([*map(float, cfg.x0), cfg.v0, cfg.w0]),
            np.zeros(M, dtype=np.bool_),
            _f64(self.thresholds[si]),
            np.full(M, -np.inf),
            _f64(self.entries[si]),
            np.ones(M, dtype=np.int64),
            _f64(self.draws[si].next_entries),
            counts,
        )


def _start(
    cfg: EpuckConfig,
    seeds: list[np.random.SeedSequence],
    kernel: EstimatorKernel,
    work: NDArray[np.float64],
) -> _Start:
    """A block of seeds' streams, their first draws and initial state at once (as run_epuck
    does: every formula here is elementwise, so a seed's values do not depend on the block);
    the update's scratch ``work`` (3, n, n) is shared by the block's seeds."""
    S, M = len(seeds), cfg.n_markings
    sensing = cfg.miss_probability > 0.0 or cfg.false_rate > 0.0
    draws = [_SeedDraws(seed, M, cfg.population, sensing) for seed in seeds]
    ratios = np.stack(cfg.robot_ratios(_rows([d.ratio_normals for d in draws], 3)), axis=1)
    est0, p0 = initial_estimate(cfg, _rows([d.initial for d in draws], 3))
    model = kernel.model(cfg.estimator_model())
    s0, P0 = kernel.initial(model, est0, p0)
    model_row = _f64(model_array(model))
    kernels = [KernelArrays(model_row, _f64(x), _f64(P0), np.zeros(2), work) for x in s0]
    first = np.array([d.first_entries for d in draws]).reshape(S, epuck_config.ENTRY_BLOCK, M)
    thr0 = cfg.entry_thresholds(first[:, 0]).reshape(S, M)
    return _Start(draws, ratios, kernels, first, thr0)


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


class _Workspace(NamedTuple):
    """One thread's scratch arrays, reused seed after seed: the step draws (chunk, 2) and
    (chunk, M + 3), the event log and ``scratch`` of :class:`~pipeline.sim.epuck.compiled_step.
    Loop`, and the update's ``work`` (3, n, n)."""

    normals: NDArray[np.float64]
    uniforms: NDArray[np.float64]
    log: tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]
    scratch: tuple[NDArray[Any], ...]
    work: NDArray[np.float64]


@dataclass(frozen=True)
class _Job:
    """What every block of seeds of one run shares (read only, except each seed's own rows of
    ``res``): the configuration, the seeds, the kernel and the compiled loop's fixed arrays."""

    cfg: EpuckConfig
    seeds: list[np.random.SeedSequence]
    kernel: EstimatorKernel
    updates: bool
    n_state: int
    par: NDArray[np.float64]
    world: tuple[NDArray[Any], ...]
    res: _Outputs
    ratios: NDArray[np.float64]
    wanted: frozenset[int]

    @property
    def advance(self) -> Any:
        """The step loop of the kernel's definitions
        (:func:`~pipeline.sim.epuck.compiled_step.advance_for`)."""
        return step.advance_for(self.kernel.definitions)

    def workspace(self) -> _Workspace:
        """Fresh scratch arrays for one thread."""
        cfg, n = self.cfg, self.n_state
        N, M = cfg.n_steps, cfg.n_markings
        chunk = min(CHUNK_STEPS, max(N, 1))
        ns = cfg.params.sensor_offsets().shape[0]
        log = (
            np.empty((EVENT_LOG + M + 1, 7), dtype=np.int64),
            np.empty(EVENT_LOG + M + 1),
            np.zeros(1, dtype=np.int64),
        )
        scratch = (
            np.empty((3, ns)),
            np.empty((3, M + 1), dtype=np.int64),
            np.zeros(M, dtype=np.bool_),
            np.zeros(n),
        )
        return _Workspace(
            np.empty((chunk, 2)), np.empty((chunk, M + 3)), log, scratch, np.empty((3, n, n))
        )

    def run_block(self, block: range, ws: _Workspace) -> _Block:
        """Run the seeds of ``block`` (positions in :attr:`seeds`) one after the other on the
        scratch ``ws``, writing their rows of :attr:`res` and :attr:`ratios`; returns their
        event logs (in seed order) and recorded trajectories."""
        cfg, res, N = self.cfg, self.res, self.cfg.n_steps
        start = _start(cfg, self.seeds[block.start : block.stop], self.kernel, ws.work)
        self.ratios[block.start : block.stop] = start.ratios
        out = _Block([], {})
        no_rec = np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 6))
        for bi, si in enumerate(block):
            rec = si in self.wanted
            rec_arrays = (
                (np.empty((N + 1, 3)), np.empty((N + 1, 3)), np.empty((N + 1, 6)))
                if rec
                else no_rec
            )
            flags = _flags(
                labelled=cfg.labelled, updates=self.updates, code=self.kernel.code, record=rec
            )
            draws = (start.ratios[bi], ws.normals, ws.uniforms)
            seed, outs = start.seed(bi, cfg, res.counts[si]), res.of_seed(si, rec_arrays)
            loop = step.Loop(
                self.par,
                flags,
                self.world,
                draws,
                start.kernels[bi],
                seed,
                ws.log,
                outs,
                ws.scratch,
            )
            _run_seed(self.advance, loop, start.draws[bi], si, N, out.logs)
            if rec:
                out.recorded[si] = dict(
                    zip(("truth", "estimate", "covariance"), rec_arrays, strict=True)
                )
        return out


class _Block(NamedTuple):
    """What a block of seeds gives besides its rows of the outputs: the event logs as drained
    (seed by seed) and the recorded seeds' trajectories."""

    logs: list[EventLog]
    recorded: dict[int, dict[str, Any]]


def _run_seed(
    advance: Any, loop: step.Loop, streams: _SeedDraws, si: int, N: int, logs: list[EventLog]
) -> None:
    """Advance seed ``si`` (its draws from ``streams``) over all ``N`` steps by the step loop
    ``advance`` (:func:`~pipeline.sim.epuck.compiled_step.advance_for`), appending its drained
    event logs to ``logs``."""
    normals, uniforms = loop.draws[1], loop.draws[2]
    ev_i, ev_f, ev_n = loop.log
    chunk = normals.shape[0]
    k, end, c0 = 0, 0, 0
    while True:
        if k == end and k < N:  # the next chunk of the seed's step draws
            c0, end = k, min(k + chunk, N)
            streams.steps(normals[: end - k], uniforms[: end - k])
        k, why = advance(k, end, c0, loop)
        if why & step.REFILL:  # the loop used the block drawn ahead: draw the next one
            loop.seed[6][:] = streams.entry_block()
        if ev_n[0] and (why & step.LOG_FULL or k >= N):
            logs.append((si, ev_i[: ev_n[0]].copy(), ev_f[: ev_n[0]].copy()))
            ev_n[0] = 0
        if k >= N:
            break


def _run_blocks(job: _Job, blocks: list[range], threads: int) -> list[_Block]:
    """Every block, on ``threads`` threads (each with its own scratch) or in this thread; the
    blocks' results in block order, whichever thread ran which."""
    n = min(threads, len(blocks))
    if n <= 1:
        ws = job.workspace()
        return [job.run_block(b, ws) for b in blocks]
    spaces: queue.SimpleQueue[_Workspace] = queue.SimpleQueue()
    for _ in range(n):
        spaces.put(job.workspace())

    def run(block: range) -> _Block:
        ws = spaces.get()  # one of the n, free: n threads hold at most n at once
        try:
            return job.run_block(block, ws)
        finally:
            spaces.put(ws)

    with ThreadPoolExecutor(max_workers=n, thread_name_prefix="epuck-compiled") as pool:
        return list(pool.map(run, blocks))


def run_epuck_compiled(
    cfg: EpuckConfig,
    seeds: list[np.random.SeedSequence],
    condition: str,
    record: tuple[int, ...] = (),
    *,
    threads: int | None = None,
) -> EpuckRun:
    """Run the estimator called ``condition`` on every seed, compiled; the same result as
    :func:`~pipeline.sim.epuck.batched.run_epuck` (to rounding: the tests hold it to 1e-9), and
    the same bits whatever ``threads``.

    Parameters
    ----------
    cfg
        The world, robot, noise, sensor, estimator model and schedule.
    seeds
        One seed sequence per trial (its own random streams, as :class:`SeedStreams` draws them).
    condition
        An estimator with a compiled kernel (:func:`has_kernel`).
    record
        Positions in ``seeds`` whose whole trajectories and events are kept.
    threads
        Threads that run blocks of seeds side by side (default: the cores the process may run
        on, :func:`available_threads`; 1 runs in the calling thread).

    Raises
    ------
    ValueError
        For an unknown condition, one without a compiled kernel, or fewer than one thread.
    """
    entry = estimator(condition)
    if not has_kernel(condition):
        raise ValueError(
            f"condition {condition!r} has no compiled kernel (compiled: {', '.join(KERNELS)}); "
            "run it on the numpy implementation"
        )
    n_threads = available_threads() if threads is None else threads
    if n_threads < 1:
        raise ValueError(f"threads must be at least 1, not {n_threads}")
    kernel = kernel_of(condition)
    assert kernel is not None
    S, N = len(seeds), cfg.n_steps
    names = entry.batched.state_names
    res = _Outputs.empty(seeds=S, n_steps=N, dt=cfg.dt, n_state=len(names))
    job = _Job(
        cfg,
        list(seeds),
        kernel,
        entry.batched.uses_detections,
        len(names),
        _parameters(cfg),
        _world(cfg),
        res,
        np.empty((S, 3)),
        frozenset(record),
    )
    size = max(1, min(BLOCK_SEEDS, -(-S // (BLOCKS_PER_THREAD * n_threads))))
    blocks = [range(a, min(a + size, S)) for a in range(0, S, size)]
    done = _run_blocks(job, blocks, n_threads)
    logs = [log for b in done for log in b.logs]
    recorded = {i: rec for b in done for i, rec in b.recorded.items()}
    return _result(condition, cfg, res, job.ratios, names, logs, recorded, set(record))


def _result(
    condition: str,
    cfg: EpuckConfig,
    res: _Outputs,
    ratios: NDArray[np.float64],
    names: tuple[str, ...],
    logs: list[EventLog],
    recorded: dict[int, dict[str, Any]],
    wanted: set[int],
) -> EpuckRun:
    """The :class:`EpuckRun` of the seeds' outputs and event logs."""
    updates = nis_of(logs, cfg.n_markings)
    events = events_of(logs, wanted, cfg.dt)
    run = EpuckRun(
        condition,
        np.arange(cfg.n_steps + 1, dtype=np.float64) * cfg.dt,
        **res.run_fields(ratios, names),
        replans=np.zeros(res.counts.shape[0], dtype=np.int64),
        ratios=ratios,
        nis=updates.nis,
        nis_seed=updates.seed,
        nis_step=updates.step,
        state_names=names,
    )
    for i, data in recorded.items():
        run.recorded[i] = {**data, "events": events.get(i, [])}
    return run
