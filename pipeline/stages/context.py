"""What every stage needs: the artifact store, options, and a way to talk to the user."""

from __future__ import annotations

import sys
from collections.abc import Callable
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


def existing(
    ctx: StageContext, stage: str, scenario: str, inputs: dict[str, str], params: dict[str, Any]
) -> tuple[str, StageResult | None]:
    """The key for these inputs, and the stored result when it exists and ``force`` is off."""
    key = artifact_key(stage, inputs, params)
    store = ctx.store
    if store.exists(stage, scenario, key) and not ctx.force:
        from ..artifacts.store import LATEST, atomic_write_bytes

        atomic_write_bytes(store.root / stage / scenario / LATEST, (key + "\n").encode())
        ctx.echo(f"{stage} {scenario}: up to date ({key[:12]}), skipped")
        return key, StageResult(stage, scenario, key, store.directory(stage, scenario, key), True)
    return key, None


def done(ctx: StageContext, stage: str, scenario: str, key: str, path: Path) -> StageResult:
    """Report a freshly written artifact."""
    ctx.echo(f"{stage} {scenario}: wrote {path}")
    return StageResult(stage, scenario, key, path, False)
