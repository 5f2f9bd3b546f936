"""The scores of a replay (:class:`~pipeline.replay.run.ReplayResult` in, DataFrames out): the
summary per estimator, the per-run registration's diagnostic, the summary per split and the
wheel and axle ratios. The replay stage writes them (:mod:`pipeline.stages.replay`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .estimator_kinds import uses_detections
from .run import ReplayResult
from .scoring import EstimatorResult
from .tum import evo_errors


def summary_table(r: ReplayResult) -> pd.DataFrame:
    """One row per estimator (see the module docstring)."""
    n_det = len(r.detections)
    judged_distance = (
        float(r.distance[r.judged].max() - r.distance[r.judged].min()) if r.judged.any() else 0.0
    )
    assert r.log.truth is not None
    whole = r.whole
    t, truth = r.log.t[whole], r.log.truth[whole]
    rows = []
    for e in r.estimators:
        a, wh = e.after, e.whole
        used = uses_detections(e.run.kind)
        final = e.run.states[-1]
        evo = evo_errors(t, truth, e.run.states[whole])
        rows.append(
            {
                "dataset": r.dataset.name,
                "split": r.dataset.split,
                "registration": r.calibration.method,
                "estimator": e.run.name,
                "kind": e.run.kind,
                "judged_m": judged_distance,
                "position_rms_m": a.position_rms,
                "position_max_m": a.position_max,
                "position_final_m": a.position_final,
                "heading_rms_deg": float(np.degrees(a.heading_rms)),
                "heading_final_deg": float(np.degrees(a.heading_final)),
                "within_goal": a.fraction_within_goal,
                "goal_reached": bool(a.position_max <= r.dataset.evaluation.goal),
                "whole_position_rms_m": wh.position_rms,
                "whole_position_max_m": wh.position_max,
                "whole_heading_rms_deg": float(np.degrees(wh.heading_rms)),
                "whole_within_goal": wh.fraction_within_goal,
                "whole_end_s": float(t[-1]),
                "evo_ape_translation_rms_m": evo.ape_translation_rms,
                "evo_ape_translation_max_m": evo.ape_translation_max,
                "evo_ape_rotation_rms_deg": evo.ape_rotation_rms,
                "evo_rpe_translation_rms_m": evo.rpe_translation_rms,
                "evo_rpe_rotation_rms_deg": evo.rpe_rotation_rms,
                "detections": n_det,
                "associated": e.accepted if used else 0,
                "fraction_associated": e.accepted / n_det if used and n_det else float("nan"),
                "no_candidate": e.no_candidate,
                "ambiguous": e.ambiguous,
                "misassociated": e.misassociated,
                "unexplained_associated": e.unexplained_accepted,
                "nis_mean": e.nis_mean,
                "nis_above_95": e.nis_above_95,
                "alarms": len(e.alarms),
                "recoveries": sum(1 for o in e.recoveries if np.isfinite(o.handback_time)),
                "false_recoveries": sum(1 for o in e.recoveries if o.false),
                "k_l": float(final[3]) if final.shape[0] == 6 else float("nan"),
                "k_r": float(final[4]) if final.shape[0] == 6 else float("nan"),
                "k_b": float(final[5]) if final.shape[0] == 6 else float("nan"),
            }
        )
    return pd.DataFrame(rows)


def _scores(e: EstimatorResult, goal: float) -> dict[str, Any]:
    """The errors of one estimator compared across registrations (m, degrees)."""
    return {
        "position_rms_m": e.after.position_rms,
        "position_max_m": e.after.position_max,
        "heading_rms_deg": float(np.degrees(e.after.heading_rms)),
        "goal_reached": bool(e.after.position_max <= goal),
        "whole_position_rms_m": e.whole.position_rms,
        "whole_position_max_m": e.whole.position_max,
        "misassociated": e.misassociated,
    }


PER_RUN_FIT_COLUMNS = [
    "dataset",
    "split",
    "estimator",
    "registration",
    "offset_x_m",
    "offset_y_m",
    "lag_samples",
    "per_run_offset_x_m",
    "per_run_offset_y_m",
    "per_run_lag_samples",
    *(
        f"{prefix}{c}"
        for c in (
            "position_rms_m",
            "position_max_m",
            "heading_rms_deg",
            "goal_reached",
            "whole_position_rms_m",
            "whole_position_max_m",
            "misassociated",
        )
        for prefix in ("", "per_run_")
    ),
    "position_rms_change_m",
    "position_max_change_m",
    "whole_position_rms_change_m",
]


def per_run_fit_table(r: ReplayResult) -> pd.DataFrame:
    """The diagnostic of the per-run registration: per estimator, the scored errors (with the
    set-up's calibration) beside those with the offset and lag fitted on this run's own
    samples, and how much the scored ones moved (scored − per-run, m); only the estimators
    rescored (:func:`~pipeline.replay.run.replay`)."""
    goal = r.dataset.evaluation.goal
    cal, own = r.calibration, r.per_run
    rows = []
    rescored = {d.run.name: d for d in r.per_run_estimators}
    for e in r.estimators:
        if e.run.name not in rescored:
            continue  # a global-localization estimator, not rescored
        s, p = _scores(e, goal), _scores(rescored[e.run.name], goal)
        row: dict[str, Any] = {
            "dataset": r.dataset.name,
            "split": r.dataset.split,
            "estimator": e.run.name,
            "registration": cal.method,
            "offset_x_m": float(cal.offset[0]),
            "offset_y_m": float(cal.offset[1]),
            "lag_samples": cal.lag,
            "per_run_offset_x_m": float(own.offset[0]),
            "per_run_offset_y_m": float(own.offset[1]),
            "per_run_lag_samples": own.lag,
        }
        for k in s:
            row[k], row[f"per_run_{k}"] = s[k], p[k]
        row["position_rms_change_m"] = s["position_rms_m"] - p["position_rms_m"]
        row["position_max_change_m"] = s["position_max_m"] - p["position_max_m"]
        row["whole_position_rms_change_m"] = s["whole_position_rms_m"] - p["whole_position_rms_m"]
        rows.append(row)
    return pd.DataFrame(rows, columns=PER_RUN_FIT_COLUMNS)


SPLIT_SUMMARY_COLUMNS = [
    "split",
    "estimator",
    "runs",
    "goal_reached",
    "position_rms_mean_m",
    "position_max_max_m",
    "whole_position_rms_mean_m",
    "whole_position_max_max_m",
    "heading_rms_mean_deg",
]


def split_summary(summary: pd.DataFrame) -> pd.DataFrame:
    """Per split (development, held-out) and estimator, over the runs of ``summary`` (rows of
    :func:`summary_table`): how many runs, on how many the goal was reached, the mean RMS and
    the largest maximum position error after the skip distance and from the first sample (m),
    the mean heading RMS (deg)."""
    rows = []
    for (split, name), g in summary.groupby(["split", "estimator"], sort=True):
        rows.append(
            {
                "split": split,
                "estimator": name,
                "runs": len(g),
                "goal_reached": int(g["goal_reached"].astype(bool).sum()),
                "position_rms_mean_m": float(g["position_rms_m"].mean()),
                "position_max_max_m": float(g["position_max_m"].max()),
                "whole_position_rms_mean_m": float(g["whole_position_rms_m"].mean()),
                "whole_position_max_max_m": float(g["whole_position_max_m"].max()),
                "heading_rms_mean_deg": float(g["heading_rms_deg"].mean()),
            }
        )
    return pd.DataFrame(rows, columns=SPLIT_SUMMARY_COLUMNS)


def ratios_table(r: ReplayResult) -> pd.DataFrame:
    """The wheel and axle ratios: fitted from the truth, and each self-calibrating
    estimator's final estimate with its standard deviation."""
    f = r.ratios
    rows: list[dict[str, Any]] = [
        {
            "dataset": r.dataset.name,
            "source": "fitted-from-truth",
            "k_l": f.k_l,
            "k_r": f.k_r,
            "k_b": f.k_b,
            "k_l_sigma": f.sigma[0],
            "k_r_sigma": f.sigma[1],
            "k_b_sigma": f.sigma[2],
            "window_rms_m": f.rms_fitted,
            "window_rms_nominal_m": f.rms_nominal,
        }
    ]
    for e in r.estimators:
        if e.run.states.shape[1] != 6:
            continue
        s, v = e.run.states[-1], e.run.variances[-1]
        rows.append(
            {
                "dataset": r.dataset.name,
                "source": e.run.name,
                "k_l": float(s[3]),
                "k_r": float(s[4]),
                "k_b": float(s[5]),
                "k_l_sigma": float(np.sqrt(v[3])),
                "k_r_sigma": float(np.sqrt(v[4])),
                "k_b_sigma": float(np.sqrt(v[5])),
                "window_rms_m": float("nan"),
                "window_rms_nominal_m": float("nan"),
            }
        )
    return pd.DataFrame(rows)
