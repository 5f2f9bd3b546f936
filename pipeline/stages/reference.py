"""The committed reference summary of the default e-puck reproduction, and the check that a
rerun matches it.

``results/reference/epuck_summary.csv`` holds, per (scenario, condition), the headline metrics
of the newest simulate artifacts when it was written. A rerun matches when every metric is
within ``REL_TOL`` relative or ``ABS_TOL`` absolute (metres or radians; counts as given) and the
fraction lost within ``LOST_TOL``: the runs are seeded, so on the same platform they agree
exactly; the tolerances absorb floating-point differences between platforms and libraries.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import StageError
from .context import StageContext
from .epuck import ENGINE
from .simulate import STAGE as SIMULATE
from .tables import read_table, table_bytes

REFERENCE = Path("results") / "reference" / "epuck_summary.csv"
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


def compare(current: pd.DataFrame, reference: pd.DataFrame) -> list[str]:
    """One line per reference row that the current results do not match."""
    problems = []
    cur = current.set_index(["scenario", "condition"])
    for _, ref in reference.iterrows():
        key = (ref["scenario"], ref["condition"])
        if key not in cur.index:
            problems.append(f"{key[0]} / {key[1]}: missing from the current results")
            continue
        row = cur.loc[key]
        if int(row["seeds"]) != int(ref["seeds"]):
            problems.append(
                f"{key[0]} / {key[1]}: {int(row['seeds'])} seeds, reference has {int(ref['seeds'])}"
            )
        if abs(float(row["fraction_lost"]) - float(ref["fraction_lost"])) > LOST_TOL:
            problems.append(
                f"{key[0]} / {key[1]}: fraction_lost {row['fraction_lost']:.3f} "
                f"vs reference {ref['fraction_lost']:.3f}"
            )
        for col in COLUMNS:
            a, b = float(row[col]), float(ref[col])
            if not (np.isclose(a, b, rtol=REL_TOL, atol=ABS_TOL) or (np.isnan(a) and np.isnan(b))):
                problems.append(f"{key[0]} / {key[1]}: {col} {a:.4g} vs reference {b:.4g}")
    return problems


def check_reference(ctx: StageContext, reference: Path, update: bool = False) -> list[str]:
    """Compare (or, with ``update``, rewrite) the committed reference summary."""
    current = current_summary(ctx)
    if update:
        reference.parent.mkdir(parents=True, exist_ok=True)
        reference.write_bytes(table_bytes(current))
        return []
    if not reference.is_file():
        raise StageError(f"{reference}: no reference summary (write one with --update)")
    return compare(current, read_table(reference))
