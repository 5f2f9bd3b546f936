"""The tuning sweep's figure: the pose-only filter's average NEES and estimate error against its
process noise, the 95 % band of the average and the value the declared rule chose (eq. (E.8)
of docs/method/consistency.md)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure


def tuning_figure(name: str, table: pd.DataFrame, axis: str) -> Figure:
    """Two panels over the grid (``table`` of :func:`pipeline.sweeps.tuning.choose`): the
    average over the tuning robots of their time-averaged pose NEES with its band (shaded), and
    the median estimate RMS (m); the chosen value marked in both. A zero grid value is drawn at
    a tenth of the smallest positive one (the axis is logarithmic) and labelled 0."""
    v = table["value"].to_numpy(dtype=float)
    positive = v[v > 0]
    zero_at = 0.1 * positive.min() if positive.size else 1.0
    x = np.where(v > 0, v, zero_at)
    fig, (a, b) = plt.subplots(2, 1, figsize=(6.0, 6.0), sharex=True)
    a.fill_between(x, table["band_low"], table["band_high"], color="0.85", label="95 % band")
    a.plot(x, table["nees_mean"], "o-", color="C0", label="average NEES")
    a.set_yscale("log")
    a.set_ylabel("pose NEES (time average, mean over robots)")
    if "estimate_rms_m_median" in table:
        b.plot(x, table["estimate_rms_m_median"], "s-", color="C1")
    b.set_ylabel("estimate RMS (m), median over robots")
    b.set_yscale("log")
    b.set_xscale("log")
    b.set_xlabel(f"{axis} (rad²/m; the leftmost point is 0)")
    chosen = table["chosen"].to_numpy(dtype=bool)
    for ax in (a, b):
        for xc in x[chosen]:
            ax.axvline(xc, color="C3", ls="--", label="chosen" if ax is a else None)
    a.legend(loc="best", fontsize=8)
    a.set_title(f"{name}: the pose-only filter's process noise")
    fig.tight_layout()
    return fig
