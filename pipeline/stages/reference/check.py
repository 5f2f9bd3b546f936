"""``beamtrack check-reference``: compare the current results with the committed reference
files, or (``--update``) rewrite them from the current results."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ...errors import StageError
from ..context import StageContext
from ..defaults import REFERENCE as REFERENCE
from ..defaults import REFERENCE_DIR as REFERENCE_DIR
from ..defaults import RUNS_REFERENCE as RUNS_REFERENCE
from ..defaults import SCHEDULES as SCHEDULES
from ..defaults import SWEEP_REFERENCE as SWEEP_REFERENCE
from ..tables import read_table, table_bytes
from .comparison import compare_runs
from .current import current_runs, current_schedules, current_sweep_runs
from .schedules import compare_schedules, read_schedules, schedule_bytes
from .statistics import KEYS, METRICS, SWEEP_KEYS, check_columns, summarize, summary_columns
from .tuning import tuning_problems


@dataclass(frozen=True)
class ReferencePaths:
    """Where the reference files are (``sweep_summary`` None: leave the sweeps out), and the
    scenario directory whose files must carry the tuning sweeps' choices (None: leave the
    tuning check out; :mod:`.tuning`)."""

    summary: Path = REFERENCE
    runs: Path = RUNS_REFERENCE
    sweep_summary: Path | None = SWEEP_REFERENCE
    schedules: Path = SCHEDULES
    scenarios: Path | None = None


@dataclass(frozen=True)
class ReferenceCheck:
    """What :func:`check_reference` found (or, with ``update``, wrote).

    Attributes
    ----------
    planning
        ``planning changed: ...`` lines, one per scenario whose schedule differs.
    mismatches
        Every other problem, one line each (missing rows, seeds, values outside tolerance).
    written
        The files written by an update.
    """

    planning: list[str] = field(default_factory=list)
    mismatches: list[str] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """No planning change and no mismatch."""
        return not self.planning and not self.mismatches


def _read_reference(path: Path, columns: list[str]) -> pd.DataFrame:
    table = read_table(path)
    check_columns(table, columns, str(path))
    return table


def _write(path: Path, data: bytes, written: list[Path]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    written.append(path)


def update_reference(ctx: StageContext, paths: ReferencePaths) -> list[Path]:
    """Rewrite every reference file from the current results; the files written.

    Schedule files of scenarios no longer in the results are removed.
    """
    written: list[Path] = []
    schedules = current_schedules(ctx)
    runs = current_runs(ctx)
    _write(paths.summary, table_bytes(summarize(runs, keys=KEYS)), written)
    _write(paths.runs, table_bytes(runs), written)
    if paths.sweep_summary is not None:
        sweeps = current_sweep_runs(ctx)
        if sweeps is None:
            raise StageError("no sweep artifacts to write references of: run 'beamtrack reproduce'")
        _write(paths.sweep_summary, table_bytes(summarize(sweeps, keys=SWEEP_KEYS)), written)
    paths.schedules.mkdir(parents=True, exist_ok=True)
    for old in paths.schedules.glob("*.json"):
        if old.stem not in schedules:
            old.unlink()
    for scen, record in schedules.items():
        _write(paths.schedules / f"{scen}.json", schedule_bytes(record), written)
    return written


def check_reference(
    ctx: StageContext, paths: ReferencePaths, *, update: bool = False
) -> ReferenceCheck:
    """Compare the current results with the committed references (or, with ``update``, rewrite
    them): the schedules first, then the e-puck scenarios (level and paired checks), then the
    sweeps (level check) when ``paths.sweep_summary`` is set, then (``paths.scenarios`` set)
    that each scenario file carries its tuning sweep's choice (:mod:`.tuning`).

    Raises
    ------
    StageError
        When a reference file or the current artifacts to compare are missing or unreadable.
    """
    if update:
        return ReferenceCheck(written=update_reference(ctx, paths))
    for path in (paths.summary, paths.runs, paths.sweep_summary):
        if path is not None and not path.is_file():
            raise StageError(f"{path}: no reference file (write the references with --update)")
    planning, problems = compare_schedules(current_schedules(ctx), read_schedules(paths.schedules))
    summary = _read_reference(paths.summary, [*KEYS, *summary_columns()])
    runs = _read_reference(paths.runs, [*KEYS, "seed", *METRICS])
    problems += compare_runs(current_runs(ctx), summary, runs)
    if paths.sweep_summary is not None:
        sweeps = current_sweep_runs(ctx)
        if sweeps is None:
            raise StageError("no sweep artifacts to compare: run 'beamtrack reproduce'")
        sweep_summary = _read_reference(paths.sweep_summary, [*SWEEP_KEYS, *summary_columns()])
        problems += compare_runs(sweeps, sweep_summary, None, keys=SWEEP_KEYS)
    if paths.scenarios is not None:
        problems += tuning_problems(ctx.store, paths.scenarios)
    return ReferenceCheck(planning=planning, mismatches=problems)
