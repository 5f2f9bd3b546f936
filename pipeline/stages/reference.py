"""The committed reference summaries of the default reproduction, and the check that a rerun
matches them.

``results/reference/epuck_summary.csv`` holds, per (scenario, condition), the headline metrics
of the newest simulate artifacts when it was written; ``results/reference/sweep_summary.csv``
the same per (sweep, point, condition) for the newest sweep artifacts. A rerun matches when
every metric is within ``REL_TOL`` relative or ``ABS_TOL`` absolute (metres or radians; counts
as given) and the fraction lost within ``LOST_TOL``: the runs are seeded, so on the same
platform they agree exactly; the tolerances absorb floating-point differences between
platforms and libraries.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import StageError
from .context import StageContext
from .epuck import ENGINE
from .simulate import STAGE as SIMULATE
from .sweep import STAGE as SWEEP
from .tables import read_table, table_bytes

REFERENCE = Path("results") / "reference" / "epuck_summary.csv"
SWEEP_REFERENCE = Path("results") / "reference" / "sweep_summary.csv"
SWEEP_COLUMNS = ("estimate_rms_m_median", "estimate_final_m_median", "detected_mean")
COLUMNS = (
    "estimate_rms_m_median",
    "estimate_final_m_median",
    "tracking_rms_m_median",
    "detected_median",
)
REL_TOL, ABS_TOL, LOST_TOL = 0.10, 0.002, 0.10


def current_summary(ctx: StageContext) -> pd.DataFrame:
    """The headline rows of every e-puck scenario's newest simulate artifact."""
    root = ctx.store.root / SIMULATE
    frames = []
    for scen in sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        key = ctx.store.latest(SIMULATE, scen)
        if key is None:
            continue
        if ctx.store.manifest(SIMULATE, scen, key)["params"].get("engine") != ENGINE:
            continue
        s = read_table(ctx.store.directory(SIMULATE, scen, key) / "summary.csv")
        s = s[~s["condition"].str.startswith("paired")]
        frames.append(s[["scenario", "condition", "seeds", "fraction_lost", *COLUMNS]])
    if not frames:
        raise StageError("no e-puck simulate artifacts to compare: run 'beamtrack reproduce'")
    return pd.concat(frames, ignore_index=True)


def current_sweep_summary(ctx: StageContext) -> pd.DataFrame | None:
    """The headline rows of every sweep's newest artifact (None when there is none)."""
    root = ctx.store.root / SWEEP
    frames = []
    for name in sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        key = ctx.store.latest(SWEEP, name)
        if key is None:
            continue
        s = read_table(ctx.store.directory(SWEEP, name, key) / "summary.csv")
        s.insert(0, "sweep", name)
        frames.append(s[["sweep", "point", "condition", "seeds", "fraction_lost", *SWEEP_COLUMNS]])
    return pd.concat(frames, ignore_index=True) if frames else None


def compare(
    current: pd.DataFrame,
    reference: pd.DataFrame,
    keys: tuple[str, ...] = ("scenario", "condition"),
    columns: tuple[str, ...] = COLUMNS,
) -> list[str]:
    """One line per reference row that the current results do not match."""
    problems = []
    cur = current.set_index(list(keys))
    for _, ref in reference.iterrows():
        key = tuple(ref[k] for k in keys)
        name = " / ".join(str(k) for k in key)
        if key not in cur.index:
            problems.append(f"{name}: missing from the current results")
            continue
        row = cur.loc[key]
        if int(row["seeds"]) != int(ref["seeds"]):
            problems.append(f"{name}: {int(row['seeds'])} seeds, reference has {int(ref['seeds'])}")
        if abs(float(row["fraction_lost"]) - float(ref["fraction_lost"])) > LOST_TOL:
            problems.append(
                f"{name}: fraction_lost {row['fraction_lost']:.3f} "
                f"vs reference {ref['fraction_lost']:.3f}"
            )
        for col in columns:
            a, b = float(row[col]), float(ref[col])
            if not (np.isclose(a, b, rtol=REL_TOL, atol=ABS_TOL) or (np.isnan(a) and np.isnan(b))):
                problems.append(f"{name}: {col} {a:.4g} vs reference {b:.4g}")
    return problems


def check_reference(
    ctx: StageContext,
    reference: Path,
    update: bool = False,
    sweep_reference: Path | None = None,
) -> list[str]:
    """Compare (or, with ``update``, rewrite) the committed reference summaries: the e-puck
    scenarios', and the sweeps' when ``sweep_reference`` is given."""
    current = current_summary(ctx)
    sweeps = current_sweep_summary(ctx) if sweep_reference is not None else None
    if update:
        reference.parent.mkdir(parents=True, exist_ok=True)
        reference.write_bytes(table_bytes(current))
        if sweep_reference is not None and sweeps is not None:
            sweep_reference.parent.mkdir(parents=True, exist_ok=True)
            sweep_reference.write_bytes(table_bytes(sweeps))
        return []
    if not reference.is_file():
        raise StageError(f"{reference}: no reference summary (write one with --update)")
    problems = compare(current, read_table(reference))
    if sweep_reference is not None:
        if not sweep_reference.is_file():
            raise StageError(f"{sweep_reference}: no reference summary (write one with --update)")
        if sweeps is None:
            raise StageError("no sweep artifacts to compare: run 'beamtrack reproduce'")
        problems += compare(
            sweeps,
            read_table(sweep_reference),
            keys=("sweep", "point", "condition"),
            columns=SWEEP_COLUMNS,
        )
    return problems
