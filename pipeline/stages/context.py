"""What every stage needs: the artifact store, options, and a way to talk to the user."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..artifacts import ArtifactStore, artifact_key


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


@dataclass
class StageContext:
    """Options shared by the stages of one command.

    Attributes
    ----------
    store
        Where artifacts are read and written.
    force
        Recompute even when an artifact with the same key exists.
    echo
        Receives one-line status messages (stderr by default).
    progress
        Receives ``(description, completed, total)`` during long work (a progress bar).
    """

    store: ArtifactStore
    force: bool = False
    echo: Callable[[str], None] = field(default=_stderr)
    progress: Callable[[str, int, int], None] | None = None

    def report_progress(self, description: str, completed: int, total: int) -> None:
        """Tell the user how far long work has come (a no-op without a progress display)."""
        if self.progress is not None:
            self.progress(description, completed, total)


@dataclass(frozen=True)
class StageResult:
    """The artifact a stage produced or found."""

    stage: str
    scenario: str
    key: str
    path: Path
    skipped: bool


@contextlib.contextmanager
def claim(
    ctx: StageContext, stage: str, scenario: str, inputs: dict[str, str], params: dict[str, Any]
) -> Iterator[tuple[str, StageResult | None]]:
    """The key for these inputs and, when it is stored (and ``force`` is off), its result.

    When the artifact is missing the block runs holding the key's lock, so a second identical
    command waits for the first and then finds the artifact instead of computing it again.
    """
    key = artifact_key(stage, inputs, params)
    found = _stored(ctx, stage, scenario, key)
    if found is not None:
        yield key, found
        return

    def waiting() -> None:
        ctx.echo(f"{stage} {scenario}: waiting for another process computing {key[:12]}")

    with ctx.store.lock(stage, scenario, key, on_wait=waiting):
        yield key, _stored(ctx, stage, scenario, key)


def _stored(ctx: StageContext, stage: str, scenario: str, key: str) -> StageResult | None:
    store = ctx.store
    if ctx.force or not store.exists(stage, scenario, key):
        return None
    store.mark_latest(stage, scenario, key)
    ctx.echo(f"{stage} {scenario}: up to date ({key[:12]}), skipped")
    return StageResult(stage, scenario, key, store.directory(stage, scenario, key), True)


def done(ctx: StageContext, stage: str, scenario: str, key: str, path: Path) -> StageResult:
    """Report a freshly written artifact."""
    ctx.echo(f"{stage} {scenario}: wrote {path}")
    return StageResult(stage, scenario, key, path, False)
