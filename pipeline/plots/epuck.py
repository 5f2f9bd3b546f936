"""Figures of the e-puck experiments (sec. V; in the spirit of the paper's figs. 6 and 7)."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..geometry import Beam
from .world import draw_world

COLORS = {"odometry-only": "tab:red", "beam-updates": "tab:blue"}


def epuck_paths_figure(
    title: str,
    landmarks: list[dict[str, Any]],
    beams: list[Beam],
    paths: pd.DataFrame,
    snapshots: int = 4,
) -> Figure:
    """One panel per condition: markings, landmarks, x_d, the true path and the estimate of
    seed 0, with snapshots of desired (blue disc) and actual (open disc) positions."""
    conds = [c for c in COLORS if c in set(paths["condition"])]
    fig, axes = plt.subplots(1, len(conds), figsize=(5.2 * len(conds), 4.8), squeeze=False)
    for ax, cond in zip(axes[0], conds, strict=True):
        p = paths[paths["condition"] == cond]
        pts = np.vstack([p[["x", "y"]].to_numpy(), p[["x_d", "y_d"]].to_numpy()])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.1 * float(max(hi - lo)) + 0.02
        draw_world(ax, landmarks, beams, 3.0)
        ax.plot(p["x_d"], p["y_d"], color="0.6", lw=4, alpha=0.6, label="desired $x_d$")
        ax.plot(p["x"], p["y"], color="k", lw=0.8, label="true path")
        ax.plot(p["x_hat"], p["y_hat"], color=COLORS[cond], lw=0.8, alpha=0.8, label="estimate")
        t = p["t"].to_numpy()
        for k in range(1, snapshots + 1):
            i = int(np.searchsorted(t, t[-1] * k / (snapshots + 1)))
            row = p.iloc[min(i, len(p) - 1)]
            ax.plot(row["x_d"], row["y_d"], "o", color="tab:purple", ms=9, alpha=0.7)
            ax.plot(row["x_hat"], row["y_hat"], "o", color="tab:orange", ms=6)
            ax.plot(row["x"], row["y"], "o", mfc="none", mec="k", ms=7)
        lm = np.array([[m["x"], m["y"]] for m in landmarks]).reshape(-1, 2)
        allp = np.vstack([pts, lm])
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"{cond} (seed 0)", fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes[0][0].legend(loc="best", fontsize=7)
    fig.suptitle(title + " — purple: desired now, orange: estimate, open: robot", fontsize=9)
    fig.tight_layout()
    return fig


def error_bands_figure(title: str, bands: pd.DataFrame, threshold: float) -> Figure:
    """Median and 5-95 % band of the estimate error over time, both conditions."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for cond, g in bands.groupby("condition"):
        c = COLORS.get(str(cond), "k")
        ax.fill_between(g["t"], g["p5_m"], g["p95_m"], color=c, alpha=0.2)
        ax.plot(g["t"], g["median_m"], color=c, label=f"{cond} (median, 5-95 %)")
    ax.axhline(threshold, color="0.3", ls=":", lw=1, label=f"lost threshold {threshold:g} m")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("position estimate error (m)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def loops_figure(title: str, loops: pd.DataFrame, threshold: float) -> Figure:
    """Largest estimate error in each loop (median and 95th percentile over seeds)."""
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    for cond, g in loops.groupby("condition"):
        c = COLORS.get(str(cond), "k")
        ax.plot(g["loop"], g["max_error_median_m"], "o-", color=c, label=f"{cond} median")
        ax.plot(
            g["loop"], g["max_error_p95_m"], "o--", color=c, alpha=0.5, label=f"{cond} 95th pct"
        )
    ax.axhline(threshold, color="0.3", ls=":", lw=1)
    ax.set_xlabel("loop")
    ax.set_ylabel("largest error in the loop (m)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
