"""The seeds of a compiled e-puck run (:mod:`pipeline.sim.epuck.compiled`) in blocks on threads.

A block of seeds runs one seed after the other on one thread's scratch arrays; a seed runs
over all its steps by calls of the step loop, drawing its next chunk of step draws and entry
block between calls and draining its event log. The step loop and numpy release the GIL, so
the threads run side by side; a seed reads only its own streams and writes only its own rows,
so the run is the same, bit for bit, on any number of threads."""

from __future__ import annotations

import queue
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...estimation.kernels import EstimatorKernel
from . import compiled_step as step
from .compiled_draws import _SeedDraws
from .compiled_events import EventLog
from .compiled_layout import _flags, _Outputs, _start
from .config import (
    EpuckConfig,
)

#: Steps of random numbers drawn per chunk (any value gives the same draws).
CHUNK_STEPS = 8192


#: Rows of a seed's event log between two drains.
EVENT_LOG = 1024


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
    ``res``): the configuration, the seeds' children's state words (S, 4, 4:
    :func:`~pipeline.sim.epuck.seeding.child_states` of :data:`~.compiled_draws.CHILDREN`), the
    kernel and the compiled loop's fixed arrays."""

    cfg: EpuckConfig
    words: NDArray[np.uint64]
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
        """Run the seeds of ``block`` (positions in :attr:`words`) one after the other on the
        scratch ``ws``, writing their rows of :attr:`res` and :attr:`ratios`; returns their
        event logs (in seed order) and recorded trajectories."""
        cfg, res, N = self.cfg, self.res, self.cfg.n_steps
        start = _start(cfg, self.words[block.start : block.stop], self.kernel, ws.work)
        self.ratios[block.start : block.stop] = start.ratios
        out = _Block([], {})
        no_rec = np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 6))
        flags = [
            _flags(labelled=cfg.labelled, updates=self.updates, code=self.kernel.code, record=r)
            for r in (False, True)
        ]
        for bi, si in enumerate(block):
            rec = si in self.wanted
            rec_arrays = (
                (np.empty((N + 1, 3)), np.empty((N + 1, 3)), np.empty((N + 1, 6)))
                if rec
                else no_rec
            )
            draws = (start.ratios[bi], ws.normals, ws.uniforms)
            seed, outs = start.seed(bi, res.counts[si]), res.of_seed(si, rec_arrays)
            loop = step.Loop(
                self.par,
                flags[rec],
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
