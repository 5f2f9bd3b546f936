"""Alarms, kidnappings and recoveries of a replay (:class:`~pipeline.replay.run.ReplayResult` in,
DataFrames out): the divergence alarms, the kidnappings with each estimator's alarm delay,
every search of a recovering estimator and, per kidnapping, how it recovered. The replay stage
writes them (:mod:`pipeline.stages.replay`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .recovery_judging import follows_kidnap
from .run import ReplayResult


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
