"""The committed references of the default reproduction, and the check that a rerun matches
them.

``beamtrack check-reference --update`` writes, under ``results/reference/``:

``schedules/SCENARIO.json``
    The schedule each scenario's results were simulated under (the optimize artifact its
    newest simulate artifact read; for a scenario without one, its newest optimize artifact):
    method, sequence of landmark names, interior switching times (s) and cost J.
``epuck_summary.csv``, ``sweep_summary.csv``
    Per (scenario, condition) of every e-puck scenario, and per (sweep, point, condition): the
    number of seeds; the median of each metric of :data:`METRICS` with its percentile-bootstrap
    95 % interval (:func:`pipeline.sim.epuck_metrics.bootstrap_ci`, generators from a fixed
    :class:`numpy.random.SeedSequence`, so the files are deterministic); the fraction of runs
    lost with its Wilson 95 % interval (:func:`pipeline.sweeps.summary.wilson_interval`).
``epuck_runs.csv``
    The per-seed values of those metrics for the e-puck scenarios (800 rows; the sweeps'
    8400 are left out: the point of each sweep equal to its base scenario repeats that
    scenario's runs seed for seed, and the other points differ from it by large effects).

How a rerun is judged (:func:`check_reference`):

1. **Planning, first.** Every reference schedule must be found again: the same sequence, every
   switching time within :data:`TIME_TOL` (1e-6 s), the cost within the relative
   :data:`COST_RTOL` (1e-8). A difference is one line, ``planning changed: SCENARIO: ...``; the
   results are compared next all the same (a new schedule usually moves them too).
2. **Level, every metric.** The median (or the fraction lost) ``new`` of a rerun matches the
   reference's ``ref`` when ``|new - ref| <= Z * sqrt(se_ref**2 + se_new**2) + FLOOR``, each
   ``se`` its 95 % interval's width over 2 × 1.96. This is the test of two independent samples
   of one distribution: exact when the rerun's runs are new draws, conservative for a rerun on
   the same seeds.
3. **Paired, the e-puck scenarios.** A rerun on the reference's seeds draws the same random
   numbers (common random numbers), so the per-seed values can be compared run by run, which
   cancels most of the runs' variability. For each metric, two statistics of the per-seed
   values ``x`` (reference) and ``y`` (rerun) must be within ``Z * se + FLOOR`` of zero, ``se``
   from the bootstrap interval of each: the *per-seed change*, the median of ``y_i - x_i``,
   and the *spread change*, the median of ``|y_i - median(y)| - |x_i - median(x)|``. Under an
   unchanged model the pairs are exchangeable (identical on one machine; on another, equal to
   rounding except the runs whose last bits change their course, which become new draws of
   the same distribution), so both statistics are centred on zero.

The numbers:

- ``Z = 4``. About 520 comparisons are made at once (8 e-puck rows × 13, 84 sweep rows × 5).
  For independent samples of one distribution each difference over its standard error is
  about standard normal, and ``P(|N(0, 1)| > 4) = 6.3e-5``: by Bonferroni the chance that any
  of them fails by chance alone is at most 3.3 % (5 % would need z = 3.9). A rerun on the same
  seeds is strongly correlated with the reference, so the level check's independent-sample SE
  overstates the spread of its difference (it is exact only when every run diverges or the
  schedule changes) and its false alarms are far rarer than that; the paired checks estimate
  the spread of the difference itself, so for them the bound holds as stated.
- ``FLOOR = 1e-6`` in each metric's unit (m, detections, fraction): the tolerance when the
  statistical part is zero (a bit-identical rerun, or all seeds agree, as integer counts
  often do). It only has to absorb numerical differences that do not change a run's course:
  the reference files keep 10 significant digits (a rerun's values are rounded the same way
  before they are compared), and moving fig6's and fig7's initial pose by 1e-9 m changes no
  per-seed metric by more than 6e-10 m. One micrometre is far above both and far below any
  effect of interest.

What the checks see (measured with the committed schedules and noise model when this was
written; ``tests/stages/test_reference.py`` prints the lines of the current ones): 10 % more
random wheel noise (``noise.wheel_speed_sigma`` × 1.1) on the same seeds moves no median of
fig6 or fig7 by more than 0.7 of the level check's SE (the cited systematic wheel and axle
errors, the same in every seed, dominate the errors), so the level check cannot see it with
100 seeds, nor does the per-seed change (z ≤ 3.7: a run's random part grows, in either
direction). The spread change sees it: fig6's odometry-only final error +0.59 mm against a
tolerance of ±0.34 mm (z = 7.1), fig7's +0.66 mm against ±0.27 mm (z = 9.7), and three more
lines on fig7 (z = 5.0 to 5.8).
"""

from __future__ import annotations

import io
import json
import math
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..errors import StageError
from ..sim.epuck_metrics import bootstrap_ci
from ..sweeps.summary import Z95, wilson_interval
from .context import StageContext
from .epuck import ENGINE
from .optimize import STAGE as OPTIMIZE
from .simulate import STAGE as SIMULATE
from .simulate import load_schedule
from .sweep import STAGE as SWEEP
from .tables import read_table, table_bytes

REFERENCE_DIR = Path("results") / "reference"
REFERENCE = REFERENCE_DIR / "epuck_summary.csv"
RUNS_REFERENCE = REFERENCE_DIR / "epuck_runs.csv"
SWEEP_REFERENCE = REFERENCE_DIR / "sweep_summary.csv"
SCHEDULES = REFERENCE_DIR / "schedules"

#: Per-seed metrics whose medians are compared (columns of the e-puck runs table).
METRICS = ("estimate_rms_m", "estimate_final_m", "tracking_rms_m", "detected")
KEYS = ("scenario", "condition")
SWEEP_KEYS = ("sweep", "point", "condition")

#: Standard errors a difference may span (see the module docstring).
Z = 4.0
#: Absolute tolerance added to every statistical one, in the metric's unit.
FLOOR = 1e-6
#: Largest difference of a switching time (s), and relative difference of the cost J.
TIME_TOL = 1e-6
COST_RTOL = 1e-8
#: Entropy of the bootstrap generators; each statistic's spawn key is a CRC of its name.
ENTROPY = 0x5EF_B007


def generator(*labels: object) -> np.random.Generator:
    """The bootstrap generator of one statistic, fixed by its labels (row key, metric, kind).

    Independent of which other rows exist and of their order, so equal runs give equal files.
    """
    name = "/".join(str(v) for v in labels)
    return np.random.default_rng(
        np.random.SeedSequence(ENTROPY, spawn_key=(zlib.crc32(name.encode()),))
    )


def interval_se(low: float, high: float) -> float:
    """Standard error read from a 95 % interval: its width over ``2 × 1.96``."""
    return (high - low) / (2.0 * Z95)


def as_stored(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` as it reads back from a reference file (10 significant digits), so that values of
    a rerun are compared with the reference's after the same rounding."""
    return pd.read_csv(io.BytesIO(table_bytes(df)))


def _name(key: tuple[object, ...]) -> str:
    return " / ".join(str(k) for k in key)


# ---------------------------------------------------------------------------------- summaries
def summarize(runs: pd.DataFrame, keys: tuple[str, ...] = KEYS) -> pd.DataFrame:
    """Per group of ``keys``: seeds, fraction lost with its Wilson 95 % interval, and the median
    of each of :data:`METRICS` with its bootstrap 95 % interval.

    Parameters
    ----------
    runs
        One row per group and seed, with ``seed``, the columns of :data:`METRICS` and
        ``lost``.
    keys
        The columns that name a row (:data:`KEYS` or :data:`SWEEP_KEYS`).

    Returns
    -------
    pandas.DataFrame
        Columns ``keys``, ``seeds``, ``fraction_lost``, ``fraction_lost_ci95_low``,
        ``fraction_lost_ci95_high``, then per metric ``M_median``, ``M_ci95_low``,
        ``M_ci95_high``; values rounded as in the reference files.
    """
    rows: list[dict[str, object]] = []
    for key, g in runs.groupby(list(keys), sort=True):
        kt = key if isinstance(key, tuple) else (key,)
        g = g.sort_values("seed", kind="stable")  # the resamples do not depend on row order
        n = len(g)
        lost = int(g["lost"].astype(bool).sum())
        low, high = wilson_interval(lost, n)
        row: dict[str, object] = dict(zip(keys, kt, strict=True))
        row.update(
            seeds=n,
            fraction_lost=lost / n,
            fraction_lost_ci95_low=low,
            fraction_lost_ci95_high=high,
        )
        for m in METRICS:
            v = g[m].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            lo, hi = bootstrap_ci(v, generator(*kt, m))
            row[f"{m}_median"] = float(np.median(v)) if v.size else float("nan")
            row[f"{m}_ci95_low"] = lo
            row[f"{m}_ci95_high"] = hi
        rows.append(row)
    return as_stored(pd.DataFrame(rows))


def _check_columns(df: pd.DataFrame, columns: list[str], what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise StageError(
            f"{what}: no column {missing[0]} (an older format: rewrite it with --update)"
        )


def _summary_columns() -> list[str]:
    cols = ["seeds", "fraction_lost", "fraction_lost_ci95_low", "fraction_lost_ci95_high"]
    for m in METRICS:
        cols += [f"{m}_median", f"{m}_ci95_low", f"{m}_ci95_high"]
    return cols


def level_problem(
    name: str,
    column: str,
    new: tuple[float, float, float],
    ref: tuple[float, float, float],
) -> str | None:
    """The level rule for one value: ``None`` when the rerun matches, else the mismatch line.

    Parameters
    ----------
    name
        The row's name (``fig6 / beam-updates``).
    column
        The value's column (``estimate_rms_m_median``, ``fraction_lost``).
    new, ref
        ``(value, ci95_low, ci95_high)`` of the rerun and of the reference.

    Notes
    -----
    Two NaN values match (a metric undefined in both); one NaN value, or a NaN interval around a
    finite value (no tolerance can be formed), does not.
    """
    a, b = float(new[0]), float(ref[0])
    if math.isnan(a) and math.isnan(b):
        return None
    se = math.hypot(interval_se(new[1], new[2]), interval_se(ref[1], ref[2]))
    tol = Z * se + FLOOR
    if math.isnan(a) or math.isnan(b) or math.isnan(tol):
        why = "undefined" if math.isnan(a) or math.isnan(b) else "no interval to form a tolerance"
        return f"{name}: {column} {a:.6g} vs reference {b:.6g} ({why})"
    if abs(a - b) <= tol:
        return None
    return (
        f"{name}: {column} {a:.6g} vs reference {b:.6g} (difference {a - b:+.2g}, "
        f"tolerance ±{tol:.2g} = {Z:g}·SE {se:.2g} + {FLOOR:g})"
    )


def compare(
    current: pd.DataFrame, reference: pd.DataFrame, keys: tuple[str, ...] = KEYS
) -> list[str]:
    """The level check: one line per reference value the current summary does not match.

    Parameters
    ----------
    current, reference
        Tables of :func:`summarize` (the reference as read from its file).
    keys
        The columns that name a row.

    Returns
    -------
    list of str
        Mismatch lines: a row missing from ``current``, a different number of seeds, a value
        outside its tolerance (:func:`level_problem`).
    """
    _check_columns(reference, [*keys, *_summary_columns()], "reference summary")
    problems: list[str] = []
    cur = {tuple(r[k] for k in keys): r for _, r in current.iterrows()}
    values = [("fraction_lost", "fraction_lost")] + [(f"{m}_median", m) for m in METRICS]
    for _, ref in reference.iterrows():
        key = tuple(ref[k] for k in keys)
        name = _name(key)
        row = cur.get(key)
        if row is None:
            problems.append(f"{name}: missing from the current results")
            continue
        if int(row["seeds"]) != int(ref["seeds"]):
            problems.append(f"{name}: {int(row['seeds'])} seeds, reference has {int(ref['seeds'])}")
        for col, stem in values:
            line = level_problem(name, col, _triple(row, col, stem), _triple(ref, col, stem))
            if line is not None:
                problems.append(line)
    return problems


def _triple(row: pd.Series[Any], col: str, stem: str) -> tuple[float, float, float]:
    """``(value, ci95_low, ci95_high)`` of one value of a summary row."""
    return (float(row[col]), float(row[f"{stem}_ci95_low"]), float(row[f"{stem}_ci95_high"]))


# ------------------------------------------------------------------------------------ paired
def paired_problems(
    name: str,
    metric: str,
    new: NDArray[np.float64],
    ref: NDArray[np.float64],
) -> list[str]:
    """The paired checks of one metric on the same seeds: per-seed change and spread change.

    Parameters
    ----------
    name
        The row's name.
    metric
        The metric (a column of the runs table).
    new, ref
        Per-seed values of the rerun and of the reference, aligned by seed.

    Returns
    -------
    list of str
        Up to two mismatch lines; one when the two runs do not have the same seeds with a finite
        value (seeds non-finite in both are left out).
    """
    finite_new, finite_ref = np.isfinite(new), np.isfinite(ref)
    odd = int((finite_new != finite_ref).sum())
    if odd:
        return [f"{name}: {metric} finite in only one of the runs for {odd} of {new.size} seeds"]
    y, x = new[finite_new], ref[finite_ref]
    if x.size == 0:
        return []
    stats = (
        ("per-seed change", "", y - x),
        ("spread change", " of the change in |value - median|", spread_changes(y, x)),
    )
    problems = []
    for label, what, v in stats:
        lo, hi = bootstrap_ci(v, generator(name, metric, label))
        med, se = float(np.median(v)), interval_se(lo, hi)
        tol = Z * se + FLOOR
        if not abs(med) <= tol:
            problems.append(
                f"{name}: {metric} {label} {med:+.2g} (median over the reference's {v.size} "
                f"seeds{what}; tolerance ±{tol:.2g} = {Z:g}·SE {se:.2g} + {FLOOR:g})"
            )
    return problems


def spread_changes(new: NDArray[np.float64], ref: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per seed, the change of the absolute deviation from the median:
    ``|new_i - median(new)| - |ref_i - median(ref)|`` (positive where the runs spread more)."""
    return np.asarray(np.abs(new - np.median(new)) - np.abs(ref - np.median(ref)))


def compare_paired(
    current: pd.DataFrame, reference: pd.DataFrame, keys: tuple[str, ...] = KEYS
) -> list[str]:
    """The paired checks of every reference row that the current runs have on the same seeds.

    Parameters
    ----------
    current, reference
        Runs tables (one row per key and seed, the columns of :data:`METRICS`); the current one
        rounded as the reference file is.
    keys
        The columns that name a row.

    Returns
    -------
    list of str
        Mismatch lines of :func:`paired_problems`, and a line per row whose seeds differ from
        the reference's (rows missing altogether are left to :func:`compare`).
    """
    _check_columns(reference, [*keys, "seed", *METRICS], "reference runs")
    problems: list[str] = []
    groups = dict(iter(current.groupby(list(keys), sort=True)))
    for key, ref in reference.groupby(list(keys), sort=True):
        kt = key if isinstance(key, tuple) else (key,)
        name = _name(kt)
        cur = groups.get(key)
        if cur is None:
            continue
        x, y = ref.set_index("seed").sort_index(), cur.set_index("seed").sort_index()
        if not x.index.equals(y.index):
            problems.append(f"{name}: not the reference's seeds, no paired comparison")
            continue
        for m in METRICS:
            problems += paired_problems(
                name, m, y[m].to_numpy(dtype=float), x[m].to_numpy(dtype=float)
            )
    return problems


def compare_runs(
    current: pd.DataFrame,
    reference_summary: pd.DataFrame,
    reference_runs: pd.DataFrame | None = None,
    keys: tuple[str, ...] = KEYS,
) -> list[str]:
    """Both checks of a rerun: the level check of its summary, then (when the reference's
    per-seed values are given) the paired checks.

    Parameters
    ----------
    current
        The rerun's runs table (one row per key and seed), as :func:`as_stored` leaves it.
    reference_summary, reference_runs
        The reference's :func:`summarize` table and runs table, as read from their files.
    keys
        The columns that name a row.

    Returns
    -------
    list of str
        The mismatch lines (empty when the rerun matches).
    """
    problems = compare(summarize(current, keys), reference_summary, keys)
    if reference_runs is not None:
        problems += compare_paired(current, reference_runs, keys)
    return problems


# --------------------------------------------------------------------------------- schedules
def schedule_record(schedule: dict[str, Any]) -> dict[str, Any]:
    """What a reference schedule keeps of an optimize artifact's ``schedule.json``."""
    return {
        "method": schedule["method"],
        "modes": len(schedule["sequence"]),
        "sequence": list(schedule["sequence"]),
        "times": [float(t) for t in schedule["times"]],
        "cost": float(schedule["cost"]),
    }


def planning_problem(scenario: str, new: dict[str, Any], ref: dict[str, Any]) -> str | None:
    """``None`` when ``new`` is the reference schedule ``ref``, else one ``planning changed``
    line naming the first difference (sequence, then times, then cost) and the costs.

    Parameters
    ----------
    scenario
        The scenario's name.
    new, ref
        Records of :func:`schedule_record`.
    """
    sa, sb = list(new["sequence"]), list(ref["sequence"])
    ta, tb = np.asarray(new["times"], dtype=float), np.asarray(ref["times"], dtype=float)
    ja, jb = float(new["cost"]), float(ref["cost"])
    costs = f"cost J {ja:.10g} vs {jb:.10g}"
    if sa != sb:
        first = next((i for i, (p, q) in enumerate(zip(sa, sb, strict=False)) if p != q), None)
        i = min(len(sa), len(sb)) if first is None else first
        if len(sa) != len(sb):
            what = (
                f"{len(sa)} modes vs {len(sb)} in the reference (first difference at mode {i + 1})"
            )
        else:
            what = f"mode {i + 1} chases {sa[i]} vs {sb[i]} in the reference ({len(sa)} modes)"
        return f"planning changed: {scenario}: {what}; {costs}"
    dt = np.abs(ta - tb)
    if dt.size and not (dt.max() <= TIME_TOL):
        k = int(np.argmax(~(dt <= TIME_TOL)))
        return (
            f"planning changed: {scenario}: switching times differ by up to {dt.max():.2g} s "
            f"(tolerance {TIME_TOL:g} s; first at switch {k + 1}: {ta[k]:.9g} s vs {tb[k]:.9g} s "
            f"in the reference); {costs}"
        )
    rel = abs(ja - jb) / max(abs(jb), 1e-300)
    if not rel <= COST_RTOL:
        return (
            f"planning changed: {scenario}: {costs} in the reference (relative difference "
            f"{rel:.2g}, tolerance {COST_RTOL:g}); same sequence and times"
        )
    return None


def compare_schedules(
    current: dict[str, dict[str, Any]], reference: dict[str, dict[str, Any]]
) -> tuple[list[str], list[str]]:
    """``(planning changes, other problems)`` of the current schedules against the reference.

    A reference scenario without a current schedule is a problem of the second kind.
    """
    changes, problems = [], []
    for scen in sorted(reference):
        if scen not in current:
            problems.append(f"{scen}: no schedule in the current results")
            continue
        line = planning_problem(scen, current[scen], reference[scen])
        if line is not None:
            changes.append(line)
    return changes, problems


def current_schedules(ctx: StageContext) -> dict[str, dict[str, Any]]:
    """Scenario → :func:`schedule_record` of the schedule its results were simulated under:
    the optimize input of its newest simulate artifact, else its newest optimize artifact."""
    out: dict[str, dict[str, Any]] = {}
    root = ctx.store.root / OPTIMIZE
    names = sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
    for scen in names:
        key: str | None = None
        sim = ctx.store.latest(SIMULATE, scen)
        if sim is not None:
            key = ctx.store.manifest(SIMULATE, scen, sim)["inputs"].get(OPTIMIZE)
        if key is None or not ctx.store.exists(OPTIMIZE, scen, key):
            key = ctx.store.latest(OPTIMIZE, scen)
        if key is not None:
            out[scen] = schedule_record(load_schedule(ctx, scen, key))
    return out


def read_schedules(directory: Path) -> dict[str, dict[str, Any]]:
    """The reference schedules of ``directory`` (``SCENARIO.json`` each)."""
    if not directory.is_dir():
        raise StageError(f"{directory}: no reference schedules (write them with --update)")
    out: dict[str, dict[str, Any]] = {}
    for path in sorted(directory.glob("*.json")):
        try:
            value = json.loads(path.read_text())
            out[path.stem] = {k: value[k] for k in ("sequence", "times", "cost")}
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise StageError(f"{path}: cannot read reference schedule: {exc}") from None
    return out


def schedule_bytes(record: dict[str, Any]) -> bytes:
    """A reference schedule file: JSON, floats written to round-trip exactly."""
    return (json.dumps(record, indent=1) + "\n").encode()


# ------------------------------------------------------------------------------- current runs
_RUN_COLUMNS = ["seed", *METRICS, "lost"]


def current_runs(ctx: StageContext) -> pd.DataFrame:
    """The runs of every e-puck scenario's newest simulate artifact (the columns compared)."""
    root = ctx.store.root / SIMULATE
    frames = []
    for scen in sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        key = ctx.store.latest(SIMULATE, scen)
        if key is None:
            continue
        if ctx.store.manifest(SIMULATE, scen, key)["params"].get("engine") != ENGINE:
            continue
        runs = read_table(ctx.store.directory(SIMULATE, scen, key) / "runs.csv")
        frames.append(runs[[*KEYS, *_RUN_COLUMNS]])
    if not frames:
        raise StageError("no e-puck simulate artifacts to compare: run 'beamtrack reproduce'")
    return as_stored(pd.concat(frames, ignore_index=True))


def current_sweep_runs(ctx: StageContext) -> pd.DataFrame | None:
    """The runs of every sweep's newest artifact (None when there is none)."""
    root = ctx.store.root / SWEEP
    frames = []
    for name in sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        key = ctx.store.latest(SWEEP, name)
        if key is None:
            continue
        runs = read_table(ctx.store.directory(SWEEP, name, key) / "runs.csv")
        runs.insert(0, "sweep", name)
        frames.append(runs[[*SWEEP_KEYS, *_RUN_COLUMNS]])
    return as_stored(pd.concat(frames, ignore_index=True)) if frames else None


# ------------------------------------------------------------------------------------- check
@dataclass(frozen=True)
class ReferencePaths:
    """Where the reference files are (``sweep_summary`` None: leave the sweeps out)."""

    summary: Path = REFERENCE
    runs: Path = RUNS_REFERENCE
    sweep_summary: Path | None = SWEEP_REFERENCE
    schedules: Path = SCHEDULES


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
    _check_columns(table, columns, str(path))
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
    _write(paths.summary, table_bytes(summarize(runs, KEYS)), written)
    _write(paths.runs, table_bytes(runs), written)
    if paths.sweep_summary is not None:
        sweeps = current_sweep_runs(ctx)
        if sweeps is None:
            raise StageError("no sweep artifacts to write references of: run 'beamtrack reproduce'")
        _write(paths.sweep_summary, table_bytes(summarize(sweeps, SWEEP_KEYS)), written)
    paths.schedules.mkdir(parents=True, exist_ok=True)
    for old in paths.schedules.glob("*.json"):
        if old.stem not in schedules:
            old.unlink()
    for scen, record in schedules.items():
        _write(paths.schedules / f"{scen}.json", schedule_bytes(record), written)
    return written


def check_reference(
    ctx: StageContext, paths: ReferencePaths, update: bool = False
) -> ReferenceCheck:
    """Compare the current results with the committed references (or, with ``update``, rewrite
    them): the schedules first, then the e-puck scenarios (level and paired checks), then the
    sweeps (level check) when ``paths.sweep_summary`` is set.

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
    summary = _read_reference(paths.summary, [*KEYS, *_summary_columns()])
    runs = _read_reference(paths.runs, [*KEYS, "seed", *METRICS])
    problems += compare_runs(current_runs(ctx), summary, runs)
    if paths.sweep_summary is not None:
        sweeps = current_sweep_runs(ctx)
        if sweeps is None:
            raise StageError("no sweep artifacts to compare: run 'beamtrack reproduce'")
        sweep_summary = _read_reference(paths.sweep_summary, [*SWEEP_KEYS, *_summary_columns()])
        problems += compare_runs(sweeps, sweep_summary, None, SWEEP_KEYS)
    return ReferenceCheck(planning=planning, mismatches=problems)
