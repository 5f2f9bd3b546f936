"""The registration of a replay (:class:`~pipeline.replay.run.ReplayResult` in, a DataFrame or a
record out): the per-run search grid, the ``registration.json`` record, and the map's black
cells in the world frame. The replay stage writes them (:mod:`pipeline.stages.replay`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .run import ReplayResult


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
