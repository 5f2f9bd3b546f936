"""The report's section on real robot data: the newest replay artifact of every dataset."""

from __future__ import annotations

from typing import Any

import pandas as pd

from ...plots.replay import errors_figure as replay_errors_figure
from ...replay.global_localization import global_summary
from ...replay.summary_tables import split_summary
from ..context import StageContext
from ..replay import STAGE as REPLAY
from ..replay import read_registration, read_replay_table
from .loading import replay_keys, required
from .section import FoundSection, Section, present

REPLAY_COLUMNS = [
    "dataset",
    "split",
    "registration",
    "estimator",
    "position_rms_m",
    "position_max_m",
    "position_final_m",
    "heading_rms_deg",
    "goal_reached",
    "whole_position_rms_m",
    "whole_position_max_m",
    "whole_heading_rms_deg",
    "evo_ape_translation_rms_m",
    "evo_ape_rotation_rms_deg",
    "evo_rpe_translation_rms_m",
    "evo_rpe_rotation_rms_deg",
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
    "v3) replayed through each estimator, against motion-capture truth. Each run is scored "
    "with the map offset and sensor lag its `registration` names (`leave-one-out`: fitted "
    "on the other runs, never on the run scored); `replay_per_run_fit` gives the same "
    "errors with the offset and lag fitted on the run itself, a diagnostic. `split`: "
    "`development` runs (noise values, rules and thresholds were chosen on them) and "
    "`held-out` runs; `replay_split_summary` summarizes each split apart. Errors after the "
    "first 20 cm of travel and, as `whole_*`, from the first sample (both up to the first "
    "kidnapping), in m and degrees; the goal is 3 cm. `evo_*`: evo's absolute and relative "
    "pose errors (no alignment; RPE over 0.2 m of travel) on the same samples, from the TUM "
    "trajectories in the artifact; its APE translation RMS is `whole_position_rms_m`. "
    "`fraction_associated` is of the detections (colour changes under a sensor); "
    "`misassociated` counts accepted detections whose line differs from the one the truth "
    "crossed; NIS is the normalized innovation squared of the accepted updates (1 on "
    "average and 5 % above 3.84 for a consistent filter); alarms are divergence alarms "
    "from the innovations; `recoveries` are the poses a global particle search over the "
    "map handed back to an EKF after an alarm, `false_recoveries` those farther than the "
    "dataset's `false_recovery` from the truth. `replay_kidnap_recoveries`: per "
    "kidnapping, time and truth distance from the put-down to the first good hand-back, "
    "and the error from it to the next kidnapping. `replay_global_localization`: the "
    "estimators that start from an unknown pose (the dataset authors' Markov grid and this "
    "project's global search handing back to the EKF), per segment (from the start, after "
    "each kidnapping): truth travel until within 3 cm and 5° for good (`converged_m`), the "
    "same tolerating excursions of up to 5 cm of travel, and with the position alone; the "
    "errors after; declared and false convergences (docs/method/markov-grid.md); the mean "
    "position NEES over the declared samples (2 when the reported variances are honest; "
    "(D.12) of docs/method/replay.md); "
    "`replay_global_summary` per estimator and split."
)


def registration_row(dataset: str, registration: dict[str, Any]) -> dict[str, Any]:
    """One row of the ``replay_registration`` table from a replay's ``registration.json``."""
    return {
        "dataset": dataset,
        "registration": registration["calibration"],
        "offset_x_m": registration["offset_m"][0],
        "offset_y_m": registration["offset_m"][1],
        "lag_samples": registration["lag_samples"],
        "agreement": registration["agreement"],
        "per_run_offset_x_m": registration["per_run_offset_m"][0],
        "per_run_offset_y_m": registration["per_run_offset_m"][1],
        "per_run_lag_samples": registration["per_run_lag_samples"],
        "per_run_agreement": registration["per_run_agreement"],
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
    summaries, ratios, regs, kidnaps, recovered, per_run = [], [], [], [], [], []
    global_rows = []
    for art, key in keys.items():
        name = art.split("/", 1)[1]
        summaries.append(required(read_replay_table(store, name, key, "summary"), art))
        ratios.append(required(read_replay_table(store, name, key, "ratios"), art))
        per_run.append(required(read_replay_table(store, name, key, "per_run_fit"), art))
        regs.append(registration_row(name, read_registration(store, name, key)))
        if (table := read_replay_table(store, name, key, "kidnaps")) is not None:
            kidnaps.append(table.assign(dataset=name))
        table = read_replay_table(store, name, key, "kidnap_recoveries")
        if table is not None and not table.empty:  # a run without kidnappings has no rows
            recovered.append(table.assign(dataset=name))
        if (table := read_replay_table(store, name, key, "global_localization")) is not None:
            global_rows.append(table)
        errors = required(read_replay_table(store, name, key, "errors"), art)
        ev = store.manifest(REPLAY, name, key)["params"]["dataset"]["evaluation"]
        sec.figures[f"replay_{name}_errors.png"] = replay_errors_figure(
            name, errors, float(ev["goal"]), float(ev["skip_distance"])
        )
    summary = pd.concat(summaries, ignore_index=True)
    sec.tables["replay_summary"] = summary[present(summary, REPLAY_COLUMNS)]
    sec.tables["replay_split_summary"] = split_summary(summary)
    sec.tables["replay_per_run_fit"] = pd.concat(per_run, ignore_index=True)
    sec.tables["replay_registration"] = pd.DataFrame(regs)
    sec.tables["replay_ratios"] = pd.concat(ratios, ignore_index=True)
    if kidnaps:
        sec.tables["replay_kidnaps"] = pd.concat(kidnaps, ignore_index=True)
    if recovered:
        sec.tables["replay_kidnap_recoveries"] = pd.concat(recovered, ignore_index=True)
    if global_rows:
        table = pd.concat(global_rows, ignore_index=True)
        sec.tables["replay_global_localization"] = table
        sec.tables["replay_global_summary"] = global_summary(table)
    return FoundSection(sec, keys)
