"""Summaries of a sweep's runs: per point and condition, with confidence intervals."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..sim.epuck_config import CONDITIONS
from ..sim.epuck_metrics import bootstrap_ci

#: First element of the spawn key of a point's bootstrap generator; trial keys are ``(i,)``, so
#: ``(STATS_KEY, point)`` never collides with a trial's stream.
STATS_KEY = 2**32 - 1
Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n`` (95 % by default)."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    denom = 1.0 + z * z / n
    center = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, center - half), min(1.0, center + half))


def stats_generator(root: int, point: int) -> np.random.Generator:
    """The bootstrap generator of one point (independent of the trial streams)."""
    return np.random.default_rng(np.random.SeedSequence(root, spawn_key=(STATS_KEY, point)))


def _median_ci(v: NDArray[np.float64], rng: np.random.Generator) -> tuple[float, float, float]:
    v = v[np.isfinite(v)]
    if v.size == 0:
        return (float("nan"), float("nan"), float("nan"))
    lo, hi = bootstrap_ci(v, rng)
    return float(np.median(v)), lo, hi


def point_summary(runs: pd.DataFrame, roots: dict[int, int]) -> pd.DataFrame:
    """Per point and condition: seeds; median estimate RMS and final error with bootstrap 95 %
    intervals; median tracking RMS; fraction lost with its Wilson 95 % interval; mean
    detections and misassociations.

    Parameters
    ----------
    runs
        One row per point, condition and seed (``pipeline.sweeps.chunks.run_chunk`` rows).
    roots
        Point → root seed, for the bootstrap generators (:func:`stats_generator`).
    """
    rows = []
    for point, g in runs.groupby("point", sort=True):
        p = int(str(point))
        rng = stats_generator(roots[p], p)
        for cond in CONDITIONS:
            c = g[g["condition"] == cond]
            n = len(c)
            lost = int(c["lost"].astype(bool).sum())
            rms = _median_ci(c["estimate_rms_m"].to_numpy(dtype=float), rng)
            fin = _median_ci(c["estimate_final_m"].to_numpy(dtype=float), rng)
            lo, hi = wilson_interval(lost, n)
            rows.append(
                {
                    "point": p,
                    "condition": cond,
                    "seeds": n,
                    "estimate_rms_m_median": rms[0],
                    "estimate_rms_m_ci95_low": rms[1],
                    "estimate_rms_m_ci95_high": rms[2],
                    "estimate_final_m_median": fin[0],
                    "estimate_final_m_ci95_low": fin[1],
                    "estimate_final_m_ci95_high": fin[2],
                    "tracking_rms_m_median": float(np.median(c["tracking_rms_m"])),
                    "fraction_lost": lost / n if n else float("nan"),
                    "fraction_lost_ci95_low": lo,
                    "fraction_lost_ci95_high": hi,
                    "detected_mean": float(c["detected"].mean()),
                    "misassociated_mean": float(c["misassociated"].mean()),
                }
            )
    return pd.DataFrame(rows)


def paired_summary(runs: pd.DataFrame, roots: dict[int, int]) -> pd.DataFrame:
    """Per point: the paired difference odometry-only − beam-updates of the estimate RMS (same
    seeds), its median with a bootstrap 95 % interval, and the fraction of seeds beams helped."""
    rows = []
    for point, g in runs.groupby("point", sort=True):
        p = int(str(point))
        rng = stats_generator(roots[p], p + 1_000_000)
        a = g[g["condition"] == CONDITIONS[0]].set_index("seed")["estimate_rms_m"]
        b = g[g["condition"] == CONDITIONS[1]].set_index("seed")["estimate_rms_m"]
        common = a.index.intersection(b.index)
        d = (a.loc[common] - b.loc[common]).to_numpy(dtype=float)
        med, lo, hi = _median_ci(d, rng)
        rows.append(
            {
                "point": p,
                "seeds": len(common),
                "rms_gain_m_median": med,
                "rms_gain_m_ci95_low": lo,
                "rms_gain_m_ci95_high": hi,
                "beams_better_fraction": float((d > 0).mean()) if d.size else float("nan"),
            }
        )
    return pd.DataFrame(rows)
