"""The report's section on real robot data: the newest replay artifact of every dataset."""

from __future__ import annotations

from typing import Any

import pandas as pd

from ...plots.replay import errors_figure as replay_errors_figure
from ..context import StageContext
from ..replay import STAGE as REPLAY
from ..replay import read_registration, read_replay_table
from .loading import replay_keys, required
from .section import FoundSection, Section, present

REPLAY_COLUMNS = [
    "dataset",
    "estimator",
    "position_rms_m",
    "position_max_m",
    "position_final_m",
    "heading_rms_deg",
    "goal_reached",
    "whole_position_max_m",
    "fraction_associated",
    "misassociated",
    "nis_mean",
    "nis_above_95",
    "alarms",
    "recoveries",
    "false_recoveries",
]
REPLAY_TEXT = (
    "Recorded runs of the Thymio ground-localisation dataset (Wang et al., DARS 2016; LGPL "
    "v3) replayed through each estimator, against motion-capture truth. Errors after the "
    "first 20 cm of travel (up to the first kidnapping), in m and degrees; the goal is 3 "
    "cm; `fraction_associated` is of the detections (colour changes under a sensor); "
    "`misassociated` counts accepted detections whose line differs from the one the truth "
    "crossed; NIS is the normalized innovation squared of the accepted updates (1 on "
    "average and 5 % above 3.84 for a consistent filter); alarms are divergence alarms "
    "from the innovations; `recoveries` are the poses a global particle search over the "
    "map handed back to an EKF after an alarm, `false_recoveries` those farther than the "
    "dataset's `false_recovery` from the truth. `replay_kidnap_recoveries`: per "
    "kidnapping, time and truth distance from the put-down to the first good hand-back, "
    "and the error from it to the next kidnapping."
)


def registration_row(dataset: str, registration: dict[str, Any]) -> dict[str, Any]:
    """One row of the ``replay_registration`` table from a replay's ``registration.json``."""
    return {
        "dataset": dataset,
        "offset_x_m": registration["offset_m"][0],
        "offset_y_m": registration["offset_m"][1],
        "lag_samples": registration["lag_samples"],
        "agreement": registration["agreement"],
        "agreement_unregistered": registration["agreement_unregistered"],
        "explained_by_truth": registration["detections_explained_by_truth"],
    }


def replay_section(ctx: StageContext) -> FoundSection | None:
    """Real robot data: the newest replay artifact of every dataset (tables as stored, the
    error figures redrawn from ``errors.csv``). None when no dataset was replayed."""
    keys = replay_keys(ctx)
    if not keys:
        return None
    store = ctx.store
    sec = Section("Real data: recorded Thymio runs (replay)")
    sec.text.append(REPLAY_TEXT)
    summaries, ratios, regs, kidnaps, recovered = [], [], [], [], []
    for art, key in keys.items():
        name = art.split("/", 1)[1]
        summaries.append(required(read_replay_table(store, name, key, "summary"), art))
        ratios.append(required(read_replay_table(store, name, key, "ratios"), art))
        regs.append(registration_row(name, read_registration(store, name, key)))
        if (table := read_replay_table(store, name, key, "kidnaps")) is not None:
            kidnaps.append(table.assign(dataset=name))
        if (table := read_replay_table(store, name, key, "kidnap_recoveries")) is not None:
            recovered.append(table.assign(dataset=name))
        errors = required(read_replay_table(store, name, key, "errors"), art)
        ev = store.manifest(REPLAY, name, key)["params"]["dataset"]["evaluation"]
        sec.figures[f"replay_{name}_errors.png"] = replay_errors_figure(
            name, errors, float(ev["goal"]), float(ev["skip_distance"])
        )
    summary = pd.concat(summaries, ignore_index=True)
    sec.tables["replay_summary"] = summary[present(summary, REPLAY_COLUMNS)]
    sec.tables["replay_registration"] = pd.DataFrame(regs)
    sec.tables["replay_ratios"] = pd.concat(ratios, ignore_index=True)
    if kidnaps:
        sec.tables["replay_kidnaps"] = pd.concat(kidnaps, ignore_index=True)
    if recovered:
        sec.tables["replay_kidnap_recoveries"] = pd.concat(recovered, ignore_index=True)
    return FoundSection(sec, keys)
