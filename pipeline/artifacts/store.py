"""Content-addressed, immutable artifacts under ``results/<stage>/<scenario>/<key>/``.

* The key is the SHA-256 of canonical JSON of the stage name, the input artifacts' keys, the
  stage's resolved parameters and the code version (:func:`artifact_key`).
* Files are written into a private staging directory, each to a temporary name, flushed, fsynced
  and ``os.replace``-d; ``manifest.json`` is written last; then the staging directory is renamed
  to its final name in one step. A directory without a manifest is incomplete and never read; a
  killed run leaves at most a staging directory, which the next run removes.
* ``results/<stage>/<scenario>/latest`` names the newest key.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import io
import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ..errors import StageError
from .files import (
    atomic_write_bytes,
    fsync_dir,
    pid_alive,
    sha256_file,
)
from .files import remove_stale_temporaries as remove_stale_temporaries
from .keys import is_key
from .provenance import code_version, environment, git_state

MANIFEST = "manifest.json"
LATEST = "latest"
STAGING_PREFIX = ".staging-"
LOCK_PREFIX = ".lock-"


@dataclass
class ArtifactWriter:
    """Collects the files of one artifact in its staging directory (see :meth:`ArtifactStore.
    open`)."""

    stage: str
    scenario: str
    key: str
    staging: Path
    final: Path
    started: str
    outputs: dict[str, dict[str, Any]] = field(default_factory=dict)
    t0: float = field(default_factory=time.perf_counter)

    def write_bytes(self, name: str, data: bytes) -> Path:
        """Add a file (``name`` may contain sub-directories)."""
        if name == MANIFEST:
            raise ValueError("manifest.json is written by commit()")
        target = self.staging / name
        target.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(target, data)
        self.outputs[name] = {"sha256": hashlib.sha256(data).hexdigest(), "size": len(data)}
        return target

    def write_text(self, name: str, text: str) -> Path:
        """Add a UTF-8 text file."""
        return self.write_bytes(name, text.encode("utf-8"))

    def write_json(self, name: str, value: Any) -> Path:
        """Add a JSON file (pretty, sorted keys, finite numbers only)."""
        text = json.dumps(value, indent=2, sort_keys=True, allow_nan=False) + "\n"
        return self.write_text(name, text)

    def write_figure(self, name: str, figure: Any) -> Path:
        """Add a matplotlib figure as PNG (metadata stripped so equal figures give equal bytes)."""
        buf = io.BytesIO()
        figure.savefig(buf, format="png", dpi=110, metadata={"Software": None})
        return self.write_bytes(name, buf.getvalue())


@dataclass(frozen=True)
class ArtifactInfo:
    """One artifact directory found in the store."""

    stage: str
    scenario: str
    key: str
    path: Path
    complete: bool
    manifest: dict[str, Any] | None


class ArtifactStore:
    """The results directory.

    Parameters
    ----------
    root
        The results directory (created on first write).
    argv
        The command line recorded in manifests.
    """

    def __init__(self, root: Path, argv: list[str] | None = None) -> None:
        self.root = Path(root)
        self.argv = list(argv if argv is not None else sys.argv)

    # ------------------------------------------------------------------ paths
    def directory(self, stage: str, scenario: str, key: str) -> Path:
        """Final directory of an artifact."""
        return self.root / stage / scenario / key

    def exists(self, stage: str, scenario: str, key: str) -> bool:
        """Whether a complete artifact (with manifest) is stored under this key."""
        return (self.directory(stage, scenario, key) / MANIFEST).is_file()

    def latest(self, stage: str, scenario: str) -> str | None:
        """The newest key of ``stage`` for ``scenario`` whose artifact is complete, if any."""
        marker = self.root / stage / scenario / LATEST
        try:
            key = marker.read_text().strip()
        except OSError:
            return None
        return key if key and self.exists(stage, scenario, key) else None

    def manifest(self, stage: str, scenario: str, key: str) -> dict[str, Any]:
        """The manifest of a complete artifact."""
        path = self.directory(stage, scenario, key) / MANIFEST
        try:
            value: dict[str, Any] = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise StageError(f"{path}: cannot read manifest: {exc}") from None
        return value

    # ------------------------------------------------------------------ writing
    def ensure_directory(self, stage: str, scenario: str) -> Path:
        """Create ``root/stage/scenario`` (the root itself only when its parent exists).

        Raises
        ------
        StageError
            When the results directory's parent is missing or the directory cannot be created.
        """
        parent = self.root / stage / scenario
        if not self.root.is_dir():
            up = self.root.absolute().parent
            if not up.is_dir():
                raise StageError(
                    f"cannot create the results directory {self.root}: "
                    f"its parent {up} does not exist"
                )
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StageError(f"cannot write to {parent}: {exc.strerror or exc}") from None
        return parent

    @contextlib.contextmanager
    def lock(
        self,
        stage: str,
        scenario: str,
        key: str,
        on_wait: Callable[[], None] | None = None,
    ) -> Iterator[None]:
        """Hold the exclusive lock of one artifact key (``flock`` on a hidden lock file).

        A second process asking for the same key waits (``on_wait`` is called once before it
        blocks) until the first leaves the block or dies; the kernel releases the lock of a
        killed process.
        """
        parent = self.ensure_directory(stage, scenario)
        path = parent / f"{LOCK_PREFIX}{key[:16]}"
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise StageError(f"cannot write to {parent}: {exc.strerror or exc}") from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    raise StageError(f"cannot lock {path}: {exc.strerror or exc}") from None
                if on_wait is not None:
                    on_wait()
                fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            with contextlib.suppress(OSError):
                fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)

    def mark_latest(self, stage: str, scenario: str, key: str) -> None:
        """Point ``latest`` at ``key`` (best effort: a read-only results directory keeps its
        marker)."""
        parent = self.root / stage / scenario
        remove_stale_temporaries(parent)
        with contextlib.suppress(OSError):
            atomic_write_bytes(parent / LATEST, (key + "\n").encode())

    @contextlib.contextmanager
    def open(self, stage: str, scenario: str, key: str) -> Iterator[ArtifactWriter]:
        """Stage a new artifact; call :meth:`commit` inside the block to publish it.

        Leaving the block without committing (an exception) removes the staging directory.
        """
        parent = self.ensure_directory(stage, scenario)
        try:
            self.clean_stale(parent)
            staging = parent / f"{STAGING_PREFIX}{key[:16]}-{os.getpid()}-{time.time_ns()}"
            staging.mkdir()
        except OSError as exc:
            raise StageError(f"cannot write to {parent}: {exc.strerror or exc}") from None
        started = datetime.now(UTC).isoformat(timespec="milliseconds")
        writer = ArtifactWriter(stage, scenario, key, staging, parent / key, started)
        try:
            yield writer
        except OSError as exc:
            shutil.rmtree(staging, ignore_errors=True)
            raise StageError(f"cannot write to {parent}: {exc.strerror or exc}") from None
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
        finally:
            if staging.exists():
                shutil.rmtree(staging, ignore_errors=True)

    def commit(
        self,
        writer: ArtifactWriter,
        *,
        params: dict[str, Any],
        inputs: dict[str, str],
        seed: int | None = None,
        extra: dict[str, Any] | None = None,
    ) -> Path:
        """Write the manifest, then publish the staging directory under its key."""
        finished = datetime.now(UTC).isoformat(timespec="milliseconds")
        manifest = {
            "format": 1,
            "stage": writer.stage,
            "scenario": writer.scenario,
            "key": writer.key,
            "argv": self.argv,
            "params": params,
            "inputs": inputs,
            "outputs": dict(sorted(writer.outputs.items())),
            "code_version": code_version(),
            "git": git_state(),
            "environment": environment(),
            "seed": seed,
            "started": writer.started,
            "finished": finished,
            "wall_time_s": round(time.perf_counter() - writer.t0, 6),
            **(extra or {}),
        }
        text = json.dumps(manifest, indent=2, sort_keys=True, allow_nan=False) + "\n"
        atomic_write_bytes(writer.staging / MANIFEST, text.encode())
        fsync_dir(writer.staging)
        final = writer.final
        try:
            if final.exists() and not (final / MANIFEST).is_file():
                shutil.rmtree(final)  # an incomplete directory: never read, safe to replace
            os.rename(writer.staging, final)
        except OSError:
            if not (final / MANIFEST).is_file():  # lost a race only if the winner is complete
                raise
        fsync_dir(final.parent)
        atomic_write_bytes(final.parent / LATEST, (writer.key + "\n").encode())
        return final

    def clean_stale(self, parent: Path) -> list[Path]:
        """Remove staging directories of dead processes and artifact dirs without manifest."""
        removed: list[Path] = []
        if not parent.is_dir():
            return removed
        removed += remove_stale_temporaries(parent)
        removed += remove_stale_temporaries(self.root)
        for entry in parent.iterdir():
            if not entry.is_dir():
                continue
            if entry.name.startswith(STAGING_PREFIX):
                parts = entry.name[len(STAGING_PREFIX) :].split("-")
                pid = int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else -1
                if pid > 0 and pid_alive(pid) and pid != os.getpid():
                    continue
                if pid == os.getpid():
                    continue
            elif (entry / MANIFEST).is_file():
                continue
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
        return removed

    # ------------------------------------------------------------------ reading
    def names(self, stage: str, *, complete: bool = True) -> list[str]:
        """The scenario (dataset, sweep, group) names of ``stage``, sorted.

        Parameters
        ----------
        stage
            The stage directory under the results directory.
        complete
            Only names whose ``latest`` marker points at a complete artifact (default); with
            False every name the stage has a directory for, finished or not.
        """
        parent = self.root / stage
        if not parent.is_dir():
            return []
        found = sorted(p.name for p in parent.iterdir() if p.is_dir())
        return [n for n in found if not complete or self.latest(stage, n) is not None]

    def iter_artifacts(self) -> list[ArtifactInfo]:
        """Every artifact directory (complete or not), sorted by stage, scenario and time.

        Only directories named like a key are artifacts: other directories under the results
        directory (``results/reference``, ``results/bench``) are not walked into.
        """
        out: list[ArtifactInfo] = []
        if not self.root.is_dir():
            return out
        for stage_dir in sorted(p for p in self.root.iterdir() if p.is_dir()):
            for name in self.names(stage_dir.name, complete=False):
                out += self._artifacts_of(stage_dir.name, name)
        out.sort(key=lambda a: (a.stage, a.scenario, (a.manifest or {}).get("finished", "")))
        return out

    def _artifacts_of(self, stage: str, scenario: str) -> list[ArtifactInfo]:
        """The artifact directories of one scenario of one stage (sorted by key)."""
        parent = self.root / stage / scenario
        out = []
        for art in sorted(p for p in parent.iterdir() if p.is_dir() and is_key(p.name)):
            manifest = _read_manifest(art / MANIFEST)
            out.append(ArtifactInfo(stage, scenario, art.name, art, manifest is not None, manifest))
        return out

    def verify(self) -> list[str]:
        """Re-hash every file against its manifest; one line per problem found."""
        problems: list[str] = []
        for art in self.iter_artifacts():
            rel = art.path.relative_to(self.root)
            if not art.complete or art.manifest is None:
                problems.append(f"{rel}: incomplete (no readable manifest)")
                continue
            outputs: dict[str, Any] = art.manifest.get("outputs", {})
            for name, meta in outputs.items():
                path = art.path / name
                if not path.is_file():
                    problems.append(f"{rel}/{name}: missing")
                    continue
                size = path.stat().st_size
                if size != meta.get("size"):
                    problems.append(f"{rel}/{name}: size {size} != {meta.get('size')}")
                elif sha256_file(path) != meta.get("sha256"):
                    problems.append(f"{rel}/{name}: SHA-256 mismatch")
            listed = set(outputs) | {MANIFEST}
            for path in art.path.rglob("*"):
                if path.is_file() and path.relative_to(art.path).as_posix() not in listed:
                    problems.append(f"{rel}/{path.relative_to(art.path)}: not in the manifest")
        return problems


def _read_manifest(path: Path) -> dict[str, Any] | None:
    """A manifest's content, or None when it is missing or unreadable."""
    if not path.is_file():
        return None
    try:
        value: dict[str, Any] = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return value
