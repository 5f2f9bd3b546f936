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
the same per-seed generators (seeded from numpy's ``SeedSequence`` hash run on all seeds at once,
:mod:`~pipeline.sim.epuck.seeding`), drawn in Python a chunk of steps at a time
(:class:`~.compiled_draws._SeedDraws`).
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

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...estimation.kernels import KERNELS, kernel_of
from ...estimation.registry import estimator
from ..threads import available_threads
from .compiled_blocks import _Job, _run_blocks
from .compiled_draws import CHILDREN
from .compiled_events import EventLog, events_of, nis_of
from .compiled_layout import _Outputs, _parameters, _world
from .config import (
    EpuckConfig,
)
from .recording import EpuckRun
from .seeding import child_states

#: Seeds per block at most, the unit of work of a thread (any value gives the same runs).
BLOCK_SEEDS = 16
#: Blocks per thread at least (smaller blocks for smaller batches), so that the threads end
#: together.
BLOCKS_PER_THREAD = 4


def has_kernel(condition: str) -> bool:
    """Whether ``condition`` (a registry name) has a compiled kernel for the estimator the
    registry names (a condition registered anew with another class has none)."""
    return kernel_of(condition) is not None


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
        child_states(seeds, CHILDREN),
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
