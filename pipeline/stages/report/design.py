"""The report's section on layout design (beyond the paper): for every scenario with a design
over several numbers of markings, the K each filter needs for each goal, the Monte Carlo RMS of
the designed layouts against K, and each designed layout against the scenario's own, robot by
robot (the paired differences of every K's ``paired.csv``)."""

from __future__ import annotations

import pandas as pd

from ...plots.design import markings_figure
from .. import names
from ..context import StageContext
from ..tables import read_table
from .section import FoundSection, Section

DESIGN_TEXT = (
    "Layouts of K markings designed for each filter by its own expected covariance along the "
    "planned path, validated by Monte Carlo on robots from the prior with seeds of their own "
    "(docs/guide/design.md). `design_NAME_needed`: the smallest K whose designed layout meets "
    "each goal by the upper end of its 95 % interval (empty: no K of the request does). "
    "`design_NAME_paired`: each designed layout against the scenario's, per filter run "
    "(`rms_gain` = scenario's RMS − designed RMS, m, mean paired difference and its t "
    "interval; positive: the designed layout is better)."
)


def design_section(ctx: StageContext) -> FoundSection | None:
    """Every design over several K (the newest ``design-sweep`` artifact of each scenario) and
    the design artifacts it names; None when there is none."""
    store = ctx.store
    found = {n: store.latest(names.DESIGN_SWEEP, n) for n in store.names(names.DESIGN_SWEEP)}
    sweeps = {n: k for n, k in found.items() if k is not None}
    if not sweeps:
        return None
    sec = Section("Where to put the markings: layout design (beyond the paper)")
    sec.text.append(DESIGN_TEXT)
    keys: dict[str, str] = {}
    for name, key in sweeps.items():
        directory = store.directory(names.DESIGN_SWEEP, name, key)
        manifest = store.manifest(names.DESIGN_SWEEP, name, key)
        markings = read_table(directory / "markings.csv")
        sec.tables[f"design_{name}_needed"] = read_table(directory / "needed.csv")
        sec.tables[f"design_{name}_markings"] = markings
        paired = []
        for k in manifest["inputs"].values():
            (count,) = store.manifest(names.DESIGN, name, k)["params"]["markings"]  # this K
            table = read_table(store.directory(names.DESIGN, name, k) / "paired.csv")
            rows = table[table["against"] == "scenario"]
            paired.append(rows.assign(markings=int(count))[["markings", *rows.columns]])
        if paired:
            sec.tables[f"design_{name}_paired"] = pd.concat(paired, ignore_index=True)
        goals = tuple(float(g) for g in manifest["params"]["goals_m"])
        sec.figures[f"design_{name}_markings.png"] = markings_figure(markings, goals)
        keys[f"{names.DESIGN_SWEEP}/{name}"] = key
    return FoundSection(sec, keys)
