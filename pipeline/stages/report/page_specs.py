"""The results pages of the documentation (:mod:`.docs`): for each section, its title, which of a
report's tables and figures belong to it, the table whose absence means the section was not
run, the command that makes it, and the extra tables made from manifests
(:mod:`.page_extras`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

from ...artifacts import ArtifactStore
from .page_extras import claims_extra, planning_extra, replay_extra, sweeps_extra


@dataclass(frozen=True)
class PageSpec:
    """One results page: its file stem, title, the report tables and figures that belong to it,
    the table whose absence means the section was not run, and the command that makes it."""

    name: str
    title: str
    owns_table: Callable[[str], bool]
    owns_figure: Callable[[str], bool]
    required: Callable[[set[str]], bool]
    hint: str
    extra: Callable[[ArtifactStore, dict[str, str]], dict[str, pd.DataFrame]] | None = None


def _is_epuck_table(name: str) -> bool:
    return name.startswith("epuck_") or name.endswith("_calibration")


def _is_epuck_figure(name: str) -> bool:
    return "_epuck_" in name


#: The sweeps the baseline page reads beside the tuning tables.
BASELINE_SWEEPS = ("fig6-misspecification", "fig6-ablation")


def _is_baseline_table(name: str) -> bool:
    """The tuning tables and the misspecification and ablation sweeps' tables."""
    return name.startswith("tuning_") or any(
        name in (f"sweep_{s}", f"sweep_{s}_paired") for s in BASELINE_SWEEPS
    )


def _is_sweep_figure(name: str) -> bool:
    return not (
        name.endswith("_schedule.png")
        or _is_epuck_figure(name)
        or name.startswith("replay_")
        or name == "swap_lines.png"
    )


#: The results pages, in the order of the index.
PAGES: tuple[PageSpec, ...] = (
    PageSpec(
        "filtering",
        "Filtering from beam crossings",
        lambda t: t in ("claims", "no_compass", "compass", "kalman"),
        lambda f: f == "swap_lines.png",
        lambda ts: "claims" in ts,
        "beamtrack claims",
        claims_extra,
    ),
    PageSpec(
        "switching",
        "Switching-time optimization",
        lambda t: t in ("schedules", "tracking"),
        lambda f: f.endswith("_schedule.png"),
        lambda ts: "schedules" in ts,
        "beamtrack simulate SCENARIO (every scenario: make reproduce)",
        planning_extra,
    ),
    PageSpec(
        "epuck",
        "The e-puck experiments",
        _is_epuck_table,
        _is_epuck_figure,
        lambda ts: "epuck_summary" in ts,
        "beamtrack simulate fig6 (an e-puck scenario; every one: make reproduce)",
    ),
    PageSpec(
        "sweeps",
        "Parameter sweeps",
        lambda t: t.startswith("sweep_"),
        _is_sweep_figure,
        lambda ts: any(t.startswith("sweep_") for t in ts),
        "beamtrack sweep SWEEP (every shipped sweep: make reproduce)",
        sweeps_extra,
    ),
    PageSpec(
        "baseline",
        "Tuned baseline, misspecification and the re-planning ablation",
        _is_baseline_table,
        lambda f: f.endswith("-tuning-choice.png"),
        lambda ts: any(t.startswith("tuning_") for t in ts),
        "beamtrack sweep fig6-tuning (and fig7-tuning, fig6-misspecification, fig6-ablation)",
        sweeps_extra,
    ),
    PageSpec(
        "real-robot-data",
        "Real robot data",
        lambda t: t.startswith("replay_"),
        lambda f: f.startswith("replay_"),
        lambda ts: "replay_summary" in ts,
        "beamtrack replay DATASET (every shipped dataset: make reproduce)",
        replay_extra,
    ),
)
