"""Run independent tasks serially, in local processes, or on a dask.distributed cluster.

Every executor calls ``on_result(task, result)`` in the calling process as tasks finish (in
completion order), retries a task that raises up to ``retries`` more times, and then raises
:class:`TaskFailed` naming it; results already delivered stay delivered. A local worker process
that dies (killed, out of memory) breaks the pool: the pool is restarted and the tasks it was
running count one failed attempt each.

A :class:`Pools` passed to :func:`run_tasks` keeps the local worker processes alive from one
call to the next (``make reproduce`` runs every sweep on the same two workers instead of
starting and importing fresh ones for each).
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import signal
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any, Generic, TypeVar

from ..errors import InputError, StageError

T = TypeVar("T")
R = TypeVar("R")

EXECUTORS: tuple[str, ...] = ("serial", "processes", "dask")


class TaskFailed(StageError):
    """A task failed on every allowed attempt."""


@dataclass(frozen=True)
class ExecutorSpec:
    """How to run tasks.

    Attributes
    ----------
    kind
        ``serial`` (this process), ``processes`` (a local pool of ``workers`` processes) or
        ``dask`` (a ``LocalCluster`` of ``workers`` processes, or the cluster at ``scheduler``).
    workers
        Worker processes (ignored by ``serial`` and by ``dask`` with a ``scheduler``).
    scheduler
        Address of a running dask.distributed scheduler (``tcp://host:8786``), or None.
    retries
        Further attempts after a task's first failure.
    """

    kind: str = "processes"
    workers: int = 2
    scheduler: str | None = None
    retries: int = 2

    def __post_init__(self) -> None:
        if self.kind not in EXECUTORS:
            raise InputError("--executor", "<value>", f"must be one of {', '.join(EXECUTORS)}")
        if self.workers < 1:
            raise InputError("--workers", "<value>", "must be at least 1")
        if self.retries < 0:
            raise InputError("--retries", "<value>", "must not be negative")
        if self.scheduler is not None and self.kind != "dask":
            raise InputError("--scheduler", "<value>", "needs --executor dask")


@dataclass
class _Attempts(Generic[T]):
    tasks: Sequence[T]
    describe: Callable[[T], str]
    retries: int

    def __post_init__(self) -> None:
        self.count = [0] * len(self.tasks)

    def start(self, i: int) -> None:
        self.count[i] += 1

    def failed(self, i: int, exc: BaseException) -> None:
        """Raise :class:`TaskFailed` when task ``i`` has no attempts left."""
        if self.count[i] > self.retries:
            why = str(exc) or type(exc).__name__
            raise TaskFailed(
                f"{self.describe(self.tasks[i])} failed after {self.count[i]} attempts: "
                f"{type(exc).__name__}: {why} (completed chunks are kept; rerun to resume)"
            ) from None


class Pools:
    """Local process pools kept between calls of :func:`run_tasks`, one per number of workers;
    a context manager that shuts them down on exit."""

    def __init__(self) -> None:
        self._pools: dict[int, ProcessPoolExecutor] = {}

    def get(self, workers: int) -> ProcessPoolExecutor:
        """The pool of ``workers`` processes (started on first use)."""
        if workers not in self._pools:
            self._pools[workers] = _new_pool(workers)
        return self._pools[workers]

    def replace(self, workers: int) -> ProcessPoolExecutor:
        """Shut down the (broken) pool of ``workers`` processes and start a new one."""
        old = self._pools.pop(workers, None)
        if old is not None:
            old.shutdown(wait=True, cancel_futures=True)
        return self.get(workers)

    def terminate(self) -> None:
        """Stop every worker process now (Ctrl-C)."""
        for pool in self._pools.values():
            _terminate(pool)

    def close(self) -> None:
        """Shut every pool down."""
        for pool in self._pools.values():
            pool.shutdown(wait=True, cancel_futures=True)
        self._pools.clear()

    def __enter__(self) -> Pools:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _new_pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=get_context("spawn"), initializer=_ignore_interrupts
    )


def run_tasks(
    tasks: Sequence[T],
    fn: Callable[[T], R],
    spec: ExecutorSpec,
    on_result: Callable[[T, R], None],
    describe: Callable[[T], str] = repr,
    pools: Pools | None = None,
) -> None:
    """Run ``fn`` on every task with the executor ``spec``; see the module docstring. Local
    processes come from ``pools`` when given (and stay alive), else from a pool of this call."""
    if not tasks:
        return
    attempts = _Attempts(tasks, describe, spec.retries)
    if spec.kind == "serial":
        _serial(tasks, fn, attempts, on_result)
    elif spec.kind == "processes":
        if pools is None:
            with Pools() as own:
                _processes(tasks, fn, spec.workers, attempts, on_result, own)
        else:
            _processes(tasks, fn, spec.workers, attempts, on_result, pools)
    else:
        _dask(tasks, fn, spec, attempts, on_result)


def _serial(
    tasks: Sequence[T],
    fn: Callable[[T], R],
    attempts: _Attempts[T],
    on_result: Callable[[T, R], None],
) -> None:
    for i, task in enumerate(tasks):
        while True:
            attempts.start(i)
            try:
                result = fn(task)
            except Exception as exc:
                attempts.failed(i, exc)
                continue
            on_result(task, result)
            break


def _processes(
    tasks: Sequence[T],
    fn: Callable[[T], R],
    workers: int,
    attempts: _Attempts[T],
    on_result: Callable[[T, R], None],
    pools: Pools,
) -> None:
    """At most ``workers`` tasks in flight, so a broken pool names the tasks it was running."""
    pending = list(range(len(tasks)))[::-1]  # a stack: pop() gives tasks in order
    pool = pools.get(workers)
    running: dict[Future[R], int] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                i = pending.pop()
                attempts.start(i)
                running[pool.submit(fn, tasks[i])] = i
            finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
            broken = False
            for fut in finished:
                i = running.pop(fut)
                exc = fut.exception()
                if exc is None:
                    on_result(tasks[i], fut.result())
                    continue
                broken = broken or isinstance(exc, BrokenProcessPool)
                try:
                    attempts.failed(i, exc)
                except TaskFailed:
                    _drain(running, tasks, on_result)
                    raise
                pending.append(i)
            if broken:  # every other task in flight died with the pool
                for fut, i in list(running.items()):
                    fut.cancel()
                    attempts.failed(i, BrokenProcessPool("a worker process died"))
                    pending.append(i)
                running.clear()
                pool = pools.replace(workers)
    except KeyboardInterrupt:  # Ctrl-C: stop the workers now rather than after their chunks
        pools.terminate()
        raise
    except BaseException:  # the pool may hold tasks of this call still running: start afresh
        pools.replace(workers)
        raise


def _ignore_interrupts() -> None:
    """Worker initializer: Ctrl-C is the parent's to handle (it stops the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Terminate a pool's worker processes (the executor has no public way to)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for proc in processes:
        with contextlib.suppress(OSError, AttributeError):
            proc.terminate()
    for proc in processes:
        with contextlib.suppress(OSError, AttributeError, AssertionError):
            proc.join(timeout=5)


def _drain(
    running: dict[Future[R], int], tasks: Sequence[T], on_result: Callable[[T, R], None]
) -> None:
    """Deliver what the tasks still in flight return (before giving up on another one)."""
    for fut in list(running):
        i = running.pop(fut)
        try:
            result = fut.result()
        except Exception:  # a failure here is not the one being reported
            continue
        on_result(tasks[i], result)


def _dask_client(spec: ExecutorSpec) -> Any:
    try:
        distributed: Any = importlib.import_module("distributed")
    except ImportError:
        raise StageError(
            "--executor dask needs dask.distributed: pip install 'beamtrack[dask]'"
        ) from None
    if spec.scheduler is not None:
        try:
            return distributed.Client(spec.scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise StageError(f"cannot reach the dask scheduler {spec.scheduler}: {exc}") from None
    cluster = distributed.LocalCluster(
        n_workers=spec.workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    return distributed.Client(cluster)


def _dask(
    tasks: Sequence[T],
    fn: Callable[[T], R],
    spec: ExecutorSpec,
    attempts: _Attempts[T],
    on_result: Callable[[T, R], None],
) -> None:
    as_completed = importlib.import_module("distributed").as_completed
    client = _dask_client(spec)
    try:
        index: dict[str, int] = {}

        def submit(i: int) -> Any:
            attempts.start(i)
            fut = client.submit(fn, tasks[i], pure=False)
            index[fut.key] = i
            return fut

        queue = as_completed([submit(i) for i in range(len(tasks))])
        for fut in queue:
            i = index.pop(fut.key)
            if fut.status == "finished":
                on_result(tasks[i], fut.result())
                continue
            exc = fut.exception()
            attempts.failed(i, exc if isinstance(exc, BaseException) else RuntimeError(str(exc)))
            queue.add(submit(i))
    finally:
        cluster = getattr(client, "cluster", None)
        client.close()
        if cluster is not None and spec.scheduler is None:
            cluster.close()
