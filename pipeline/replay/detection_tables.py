"""The detections of a replay and their associations (:class:`~pipeline.replay.run.ReplayResult`
in, DataFrames out): each detection with the segment the truth says it crossed, and per
estimator with beam updates how each was associated. The replay stage writes them
(:mod:`pipeline.stages.replay`)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .estimator_records import STATUS_NAMES
from .run import ReplayResult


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
