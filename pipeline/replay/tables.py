"""The tables of a replay (:class:`~pipeline.replay.run.ReplayResult` in, DataFrames out):
the summary per estimator, the scale ratios, errors and paths per sample, detections and their
associations, alarms, kidnappings, recoveries, and the registration's grid and record. The
replay stage writes them (:mod:`pipeline.stages.replay`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .estimator import STATUS_NAMES
from .estimator_kinds import uses_detections
from .recovery_judging import follows_kidnap
from .run import EstimatorResult, ReplayResult
from .tum import evo_errors, tum_text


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


def tum_files(r: ReplayResult) -> dict[str, bytes]:
    """The TUM trajectory files of a replay by file name: ``truth.txt`` and one
    ``ESTIMATOR.txt`` per estimator, every sample (:func:`~.tum.tum_text`)."""
    assert r.log.truth is not None
    out = {"truth.txt": tum_text(r.log.t, r.log.truth)}
    for e in r.estimators:
        out[f"{e.run.name}.txt"] = tum_text(r.log.t, e.run.states)
    return out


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


def errors_table(r: ReplayResult) -> pd.DataFrame:
    """Per estimator and sample: time, distance, estimate, position and heading error."""
    parts = []
    for e in r.estimators:
        s = e.run.states
        parts.append(
            pd.DataFrame(
                {
                    "estimator": e.run.name,
                    "kind": e.run.kind,
                    "t": r.log.t,
                    "distance": r.distance,
                    "x": s[:, 0],
                    "y": s[:, 1],
                    "theta": s[:, 2],
                    "position_error": e.position_error,
                    "heading_error": e.heading_error,
                    "position_sigma": np.sqrt(e.run.variances[:, 0] + e.run.variances[:, 1]),
                    "searching": e.run.searching
                    if e.run.searching is not None
                    else np.zeros(len(r.log.t), dtype=bool),
                }
            )
        )
    return pd.concat(parts, ignore_index=True)


def paths_table(r: ReplayResult) -> pd.DataFrame:
    """Truth, aligned odometry and estimates (every sample)."""
    assert r.log.truth is not None
    t = r.log.t
    parts = [
        pd.DataFrame(
            {
                "source": "truth",
                "kind": "truth",
                "t": t,
                "x": r.log.truth[:, 0],
                "y": r.log.truth[:, 1],
            }
        ),
        pd.DataFrame(
            {
                "source": "odometry (aligned)",
                "kind": "odometry-raw",
                "t": t,
                "x": r.odometry_world[:, 0],
                "y": r.odometry_world[:, 1],
            }
        ),
    ]
    for e in r.beam_estimators:
        parts.append(
            pd.DataFrame(
                {
                    "source": e.run.name,
                    "kind": e.run.kind,
                    "t": t,
                    "x": e.run.states[:, 0],
                    "y": e.run.states[:, 1],
                }
            )
        )
    return pd.concat(parts, ignore_index=True)


def detections_table(r: ReplayResult) -> pd.DataFrame:
    """Each detection: times, sensor, colour entered, the segment the truth says it crossed."""
    d = r.detections
    p0, p1 = r.segments_world
    seg = r.true_segment
    has = seg >= 0
    return pd.DataFrame(
        {
            "detection": np.arange(len(d)),
            "sensor_time": d.time,
            "time": r.det_time,
            "sensor": d.sensor,
            "entered": np.where(d.white, "white", "black"),
            "true_segment": seg,
            "true_distance_m": r.true_distance,
            "true_x0": np.where(has, p0[np.maximum(seg, 0), 0], np.nan),
            "true_y0": np.where(has, p0[np.maximum(seg, 0), 1], np.nan),
            "true_x1": np.where(has, p1[np.maximum(seg, 0), 0], np.nan),
            "true_y1": np.where(has, p1[np.maximum(seg, 0), 1], np.nan),
        }
    )


def associations_table(r: ReplayResult) -> pd.DataFrame:
    """Per estimator with beam updates and detection: status, segment, χ², innovation, NIS."""
    parts = []
    for e in r.beam_estimators:
        parts.append(
            pd.DataFrame(
                {
                    "estimator": e.run.name,
                    "kind": e.run.kind,
                    "detection": np.arange(len(r.det_time)),
                    "time": r.det_time,
                    "status": [STATUS_NAMES[int(c)] for c in e.run.outcomes.status],
                    "segment": e.run.outcomes.segment,
                    "true_segment": r.true_segment,
                    "d2": np.where(np.isfinite(e.run.outcomes.d2), e.run.outcomes.d2, np.nan),
                    "innovation": e.run.outcomes.innovation,
                    "innovation_var": e.run.outcomes.innovation_var,
                    "nis": e.run.outcomes.nis,
                }
            )
        )
    cols = [
        "estimator",
        "kind",
        "detection",
        "time",
        "status",
        "segment",
        "true_segment",
        "d2",
        "innovation",
        "innovation_var",
        "nis",
    ]
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)


def alarms_table(r: ReplayResult) -> pd.DataFrame:
    """Divergence alarms per estimator, each with the kidnapping it follows (if one ended
    within 30 s before it or is under way) and the delay from the kidnapping's start."""
    kid = r.kidnap_times
    rows = []
    for e in r.estimators:
        for at in e.alarms:
            k = follows_kidnap(at, kid, within=30.0)
            rows.append(
                {
                    "estimator": e.run.name,
                    "time": at,
                    "kidnap": k,
                    "kidnap_start": kid[k][0] if k >= 0 else float("nan"),
                    "delay_s": at - kid[k][0] if k >= 0 else float("nan"),
                }
            )
    return pd.DataFrame(rows, columns=["estimator", "time", "kidnap", "kidnap_start", "delay_s"])


def kidnaps_table(r: ReplayResult) -> pd.DataFrame:
    """The kidnappings (truth faster than the dataset's kidnap speed) and, per estimator with
    beam updates, the first alarm after each one's start (within 30 s) and its delay."""
    t = r.log.t
    alarms = alarms_table(r)
    rows = []
    for k, (a, b) in enumerate(r.kidnaps):
        assert r.log.truth is not None
        jump = float(np.hypot(*(r.log.truth[min(b, len(t) - 1), :2] - r.log.truth[a, :2])))
        row: dict[str, Any] = {
            "kidnap": k,
            "start_s": float(t[a]),
            "end_s": float(t[min(b, len(t) - 1)]),
            "moved_m": jump,
        }
        for e in r.beam_estimators:
            sel = alarms[(alarms["estimator"] == e.run.name) & (alarms["kidnap"] == k)]
            row[f"{e.run.name}_delay_s"] = float(sel["delay_s"].min()) if len(sel) else float("nan")
        rows.append(row)
    return pd.DataFrame(rows)


RECOVERY_COLUMNS = [
    "estimator",
    "alarm_time",
    "handback_time",
    "search_s",
    "travelled_m",
    "detections",
    "particles",
    "restarts",
    "position_error_m",
    "heading_error_deg",
    "nees",
    "false",
    "kidnap",
]


def recoveries_table(r: ReplayResult) -> pd.DataFrame:
    """Every search of every recovering estimator: its alarm, hand-back, duration, the
    distance the truth travelled meanwhile, the detections and particles it ended with, its
    restarts, and the pose handed back against the truth (error, NEES, false or not)."""
    rows = []
    for e in r.estimators:
        for o, ev in zip(e.recoveries, e.run.recoveries, strict=True):
            rows.append(
                {
                    "estimator": e.run.name,
                    "alarm_time": o.alarm_time,
                    "handback_time": o.handback_time,
                    "search_s": o.search_time,
                    "travelled_m": o.travelled,
                    "detections": o.detections,
                    "particles": o.particles,
                    "restarts": ev.restarts,
                    "position_error_m": o.position_error,
                    "heading_error_deg": float(np.degrees(o.heading_error)),
                    "nees": o.nees,
                    "false": o.false,
                    "kidnap": o.kidnap,
                }
            )
    return pd.DataFrame(rows, columns=RECOVERY_COLUMNS)


KIDNAP_RECOVERY_COLUMNS = [
    "estimator",
    "kidnap",
    "put_down_s",
    "alarm_delay_s",
    "time_to_recover_s",
    "distance_to_recover_m",
    "false_before",
    "error_at_recovery_m",
    "after_rms_m",
    "after_max_m",
    "after_within_goal",
]


def kidnap_recoveries_table(r: ReplayResult) -> pd.DataFrame:
    """Per recovering estimator and kidnapping: the first alarm after it started, the first
    hand-back after the put-down that was not false (time and truth distance from the
    put-down), false ones before it, and the error from it to the next kidnapping."""
    rows = []
    for e in r.estimators:
        for k in e.kidnap_recoveries:
            rows.append(
                {
                    "estimator": e.run.name,
                    "kidnap": k.kidnap,
                    "put_down_s": k.put_down,
                    "alarm_delay_s": k.alarm_delay,
                    "time_to_recover_s": k.time_to_recover,
                    "distance_to_recover_m": k.distance_to_recover,
                    "false_before": k.false_before,
                    "error_at_recovery_m": k.error_at_recovery,
                    "after_rms_m": k.after_rms,
                    "after_max_m": k.after_max,
                    "after_within_goal": k.after_within_goal,
                }
            )
    return pd.DataFrame(rows, columns=KIDNAP_RECOVERY_COLUMNS)


def black_cells(r: ReplayResult) -> np.ndarray:
    """Lower-left corners (world frame, m) of the map's black cells."""
    ii, jj = np.nonzero(~r.gmap.white)
    return np.column_stack([ii, jj]) * r.gmap.cell - r.calibration.offset


def registration_grid(r: ReplayResult) -> pd.DataFrame:
    """The per-run registration's search grid (this run's own samples): agreement per lag
    (samples) and offset (m)."""
    reg = r.per_run
    return pd.DataFrame(
        [
            {
                "lag": int(lag),
                "dx": float(dx),
                "dy": float(dy),
                "agreement": float(reg.grid[i, b, c]),
            }
            for i, lag in enumerate(reg.lags)
            for b, dx in enumerate(reg.offsets)
            for c, dy in enumerate(reg.offsets)
        ]
    )


def registration_record(r: ReplayResult) -> dict[str, Any]:
    """The registration (``registration.json``): the offset, lag and method the run is scored
    with, this run's agreement under it and the calibration runs' mean agreement; the per-run
    fit on this run's own samples (a diagnostic) and the agreement without registration; the
    searches' extent, the initial pose, and the share of detections the truth explains."""
    cal, own = r.calibration, r.per_run
    spec = r.dataset.registration
    return {
        "method": "grid search maximizing agreement of thresholded sensors with the map",
        "calibration": cal.method,
        "calibration_runs": list(cal.runs),
        "offset_m": [float(cal.offset[0]), float(cal.offset[1])],
        "lag_samples": cal.lag,
        "agreement": r.agreement,
        "calibration_agreement": cal.agreement,
        "per_run_offset_m": [float(own.offset[0]), float(own.offset[1])],
        "per_run_lag_samples": own.lag,
        "per_run_agreement": own.agreement,
        "agreement_unregistered": own.agreement_unregistered,
        "grid_step_m": spec.step,
        "max_offset_m": spec.max_offset,
        "lags_searched": [int(x) for x in own.lags],
        "calibration_lags_searched": list(
            range(r.dataset.calibration.lag_min, r.dataset.calibration.lag_max + 1)
        )
        if cal.method != "fixed"
        else [cal.lag],
        "initial_pose": [float(x) for x in r.start],
        "detections_explained_by_truth": float(np.mean(r.true_segment >= 0))
        if len(r.true_segment)
        else float("nan"),
    }
