"""What every executor shares: the batch of tasks it runs and the count of attempts per task.

An executor is a function ``run(batch)`` that calls ``batch.fn`` on every task of the batch,
``batch.deliver``-s each result in the calling process as tasks finish (in completion order),
and calls ``batch.attempts.start(i)`` before and ``batch.attempts.failed(i, exc)`` after each
failed attempt of task ``i`` (which raises :class:`TaskFailed` when no attempt is left).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Generic, TypeVar

from ..errors import StageError

if TYPE_CHECKING:
    from .executors import ExecutorSpec
    from .local_pool import Pools

T = TypeVar("T")
R = TypeVar("R")


class TaskFailed(StageError):
    """A task failed on every allowed attempt."""


@dataclass
class Attempts(Generic[T]):
    """Attempts so far of each task; ``retries`` further attempts after a first failure."""

    tasks: Sequence[T]
    describe: Callable[[T], str]
    retries: int

    def __post_init__(self) -> None:
        self.count = [0] * len(self.tasks)

    def start(self, i: int) -> None:
        """Count an attempt of task ``i``."""
        self.count[i] += 1

    def failed(self, i: int, exc: BaseException) -> None:
        """Raise :class:`TaskFailed` when task ``i`` has no attempts left."""
        if self.count[i] > self.retries:
            why = str(exc) or type(exc).__name__
            raise TaskFailed(
                f"{self.describe(self.tasks[i])} failed after {self.count[i]} attempts: "
                f"{type(exc).__name__}: {why} (completed chunks are kept; rerun to resume)"
            ) from None


@dataclass
class Batch(Generic[T, R]):
    """The tasks of one :func:`~pipeline.sweeps.executors.run_tasks` call and how to run them.

    Attributes
    ----------
    tasks
        The tasks (picklable for the executors that run them elsewhere).
    fn
        What runs one task (a module-level function, for the same reason).
    spec
        The executor's options.
    attempts
        Attempts so far of each task.
    deliver
        Receives ``(task, result)`` in the calling process.
    pools
        Local worker processes to reuse, or None (the executor starts its own).
    """

    tasks: Sequence[T]
    fn: Callable[[T], R]
    spec: ExecutorSpec
    attempts: Attempts[T]
    deliver: Callable[[T, R], None]
    pools: Pools | None = None
