"""The e-puck filters' consistency tables: the pose NEES and the NIS of the updates against
their χ² bands (over time and in one row per condition), and the self-calibrating filter's
wheel and axle ratios over time (sec. V; eqs. (E.1)-(E.4) of docs/method/consistency.md)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.stats import chi2

from ..estimation.batched import POSE_NAMES
from .epuck_engine import EpuckRun

#: Probability mass of the consistency bands (two-sided).
BAND = 0.95
#: Degrees of freedom of the pose NEES and of a scalar update's NIS.
POSE_DOF = 3
NIS_DOF = 1


class ChiSquareBand(NamedTuple):
    """Lower and upper bounds of a χ² band of an average (scalars or arrays, like the counts)."""

    low: Any
    high: Any


def chi2_band(*, dof: float, samples: NDArray[np.float64] | float) -> ChiSquareBand:
    """The two-sided :data:`BAND` interval of the mean of ``samples`` independent χ² variables
    with ``dof`` degrees of freedom: ``[χ²_lo(dof·n), χ²_hi(dof·n)] / n`` (Bar-Shalom's test of
    the average NEES or NIS; eq. (E.3) of docs/method/consistency.md); NaN where ``n = 0``."""
    n = np.asarray(samples, dtype=float)
    tail = 0.5 * (1.0 - BAND)
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.where(n > 0, chi2.ppf(tail, dof * n) / np.where(n > 0, n, 1.0), np.nan)
        hi = np.where(n > 0, chi2.ppf(1.0 - tail, dof * n) / np.where(n > 0, n, 1.0), np.nan)
    return ChiSquareBand(lo, hi)


def consistency_series(run: EpuckRun, points: int = 400) -> pd.DataFrame:
    """The average pose NEES over seeds against its χ² band (3 dof × seeds) over time
    (downsampled to about ``points`` times), with the median and the fraction of seeds whose
    own NEES exceeds the single-run 95 % point (7.81)."""
    n = run.t.size
    idx = np.unique(np.linspace(0, n - 1, min(points, n)).astype(int))
    nees = run.nees[:, idx]
    lo, hi = chi2_band(dof=POSE_DOF, samples=run.seeds)
    return pd.DataFrame(
        {
            "condition": run.condition,
            "t": run.t[idx],
            "nees_mean": nees.mean(axis=0),
            "nees_median": np.median(nees, axis=0),
            "band_low": float(lo),
            "band_high": float(hi),
            "fraction_above_95": (nees > chi2.ppf(0.95, POSE_DOF)).mean(axis=0),
        }
    )


def nis_series(run: EpuckRun, bins: int = 24) -> pd.DataFrame:
    """The average NIS of the updates within each of ``bins`` equal time windows, against its
    χ² band (1 dof × updates in the window); no rows for an estimator without updates."""
    if run.nis.size == 0:
        return pd.DataFrame(
            columns=[
                "condition",
                "t_start",
                "t_end",
                "updates",
                "nis_mean",
                "band_low",
                "band_high",
            ]
        )
    edges = np.linspace(run.t[0], run.t[-1], bins + 1)
    which = np.clip(np.searchsorted(edges, run.t[run.nis_step], side="right") - 1, 0, bins - 1)
    count = np.bincount(which, minlength=bins)
    total = np.bincount(which, weights=run.nis, minlength=bins)
    mean = np.divide(total, count, out=np.full(bins, np.nan), where=count > 0)
    lo, hi = chi2_band(dof=NIS_DOF, samples=count.astype(float))
    return pd.DataFrame(
        {
            "condition": run.condition,
            "t_start": edges[:-1],
            "t_end": edges[1:],
            "updates": count,
            "nis_mean": mean,
            "band_low": lo,
            "band_high": hi,
        }
    )


def consistency_summary(run: EpuckRun, scenario: str, settle: float = 0.0) -> dict[str, object]:
    """One row: the average NEES over seeds and time, the fraction of time the average NEES is
    inside (and above) its band, the same from ``settle`` s on, and the average NIS of all
    updates against its band and the fraction of updates above the single-update 95 % point
    (3.84)."""
    avg = run.nees.mean(axis=0)
    lo, hi = chi2_band(dof=POSE_DOF, samples=run.seeds)
    late = run.t >= settle
    inside = (avg >= lo) & (avg <= hi)
    n_upd = run.nis.size
    nlo, nhi = chi2_band(dof=NIS_DOF, samples=float(n_upd))
    return {
        "scenario": scenario,
        "condition": run.condition,
        "seeds": run.seeds,
        "nees_mean": float(avg.mean()),
        "nees_median_over_time": float(np.median(avg)),
        "nees_band_low": float(lo),
        "nees_band_high": float(hi),
        "nees_time_inside": float(inside.mean()),
        "nees_time_above": float((avg > hi).mean()),
        "nees_mean_settled": float(avg[late].mean()) if late.any() else float("nan"),
        "nees_time_inside_settled": float(inside[late].mean()) if late.any() else float("nan"),
        "updates": int(n_upd),
        "nis_mean": float(run.nis.mean()) if n_upd else float("nan"),
        "nis_band_low": float(nlo),
        "nis_band_high": float(nhi),
        "nis_above_95": float((run.nis > chi2.ppf(0.95, NIS_DOF)).mean())
        if n_upd
        else float("nan"),
    }


def calibration_series(run: EpuckRun) -> pd.DataFrame:
    """The estimated wheel and axle ratios against each seed's true ones over time, one row per
    sampled time and ratio: median and 5-95 % of the estimate, median of the truth, median and
    95th percentile of |estimate − truth|, and the median posterior standard deviation (the
    prior's at t = 0: a ratio whose σ does not shrink is not observed). Empty for an estimator
    without ratios."""
    names = run.state_names[len(POSE_NAMES) :]
    if not names or run.state.size == 0:
        return pd.DataFrame()
    truth = {"k_l": run.ratios[:, 0], "k_r": run.ratios[:, 1], "k_b": run.ratios[:, 2]}
    t = run.t[run.state_steps]
    frames = []
    for j, name in enumerate(names, start=len(POSE_NAMES)):
        est = run.state[:, :, j]
        sd = np.sqrt(run.state_variance[:, :, j])
        true = truth.get(name, np.full(run.seeds, np.nan))[:, None]
        err = np.abs(est - true)
        frames.append(
            pd.DataFrame(
                {
                    "condition": run.condition,
                    "t": t,
                    "ratio": name,
                    "estimate_median": np.median(est, axis=0),
                    "estimate_p5": np.percentile(est, 5, axis=0),
                    "estimate_p95": np.percentile(est, 95, axis=0),
                    "true_median": float(np.median(true)),
                    "abs_error_median": np.median(err, axis=0),
                    "abs_error_p95": np.percentile(err, 95, axis=0),
                    "sigma_median": np.median(sd, axis=0),
                }
            )
        )
    return pd.concat(frames, ignore_index=True)
