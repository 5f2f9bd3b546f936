"""Figures of a layout design: the layout over the planned path beside the scenario's, the
expected position σ along the path, the search's progress, and markings needed against K."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ..geometry import Beam


def _draw(
    ax: Any,
    beams: tuple[Beam, ...],
    path: NDArray[np.float64],
    title: str,
    extent: float,
    landmarks: NDArray[np.float64],
) -> None:
    ax.plot(path[:, 0], path[:, 1], color="0.3", lw=0.8, label="planned path")
    for i, bm in enumerate(beams):
        pts = bm.drawing_points(extent=extent)
        ax.plot(
            pts[:, 0],
            pts[:, 1],
            color="tab:orange",
            lw=2.0,
            alpha=0.85,
            label="markings" if i == 0 else None,
        )
    ax.plot(landmarks[:, 0], landmarks[:, 1], "o", color="tab:green", ms=6, label="landmarks")
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x (m)")


def layout_figure(
    designed: tuple[Beam, ...],
    scenario: tuple[Beam, ...],
    path: NDArray[np.float64],
    landmarks: NDArray[np.float64],
    scores_mm: tuple[float, float | None],
    title: str = "designed",
) -> Figure:
    """The designed layout over the planned path, beside the scenario's layout; ``scores_mm``
    are the objective's σ̄ (mm) of both under the filter designed for, ``title`` names it."""
    extent = 1.15 * float(max(np.abs(path[:, :2]).max(), np.abs(landmarks).max()))
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.6), sharey=True)
    _draw(axes[0], designed, path, f"{title}: σ̄ = {scores_mm[0]:.2f} mm", extent, landmarks)
    if scenario:
        s = scores_mm[1]
        title = "scenario's layout" + ("" if s is None else f": σ̄ = {s:.2f} mm")
        _draw(axes[1], scenario, path, title, extent, landmarks)
    else:
        axes[1].set_axis_off()
    axes[0].set_ylabel("y (m)")
    axes[0].legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return fig


def covariance_figure(series: pd.DataFrame) -> Figure:
    """Expected position σ along the path (``sqrt tr P_xy``) of each layout in ``series``, under
    each filter of its ``filter`` column (when it has one)."""
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    keys = ["filter", "layout"] if "filter" in series else ["layout"]
    for key, g in series.groupby(keys, sort=False):
        parts = key if isinstance(key, tuple) else (key,)
        label = " · ".join(str(x) for x in reversed(parts))
        ax.plot(g["t"], 1000 * g["position_sigma_m"], lw=1.0, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("expected position σ (mm)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def history_figure(history: pd.DataFrame) -> Figure:
    """Best score so far against evaluations, one line per restart, for the search of the most
    markings (a chained design's history also holds the searches for fewer)."""
    if "markings" in history:
        history = history[history["markings"] == history["markings"].max()]
    fig, ax = plt.subplots(figsize=(6.0, 3.4))
    for r, g in history.groupby("restart"):
        ax.plot(
            g["evaluations"],
            1000 * g["generation_best_m"],
            lw=0.8,
            alpha=0.6,
            label=f"restart {r}: generation best",
        )
    ax.plot(history["evaluations"], 1000 * history["best_m"], "k", lw=1.5, label="best so far")
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("score (mm)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def markings_figure(table: pd.DataFrame, goals_m: tuple[float, ...]) -> Figure:
    """Mean RMS error of the designed layouts (Monte Carlo, with its interval) against the
    number of markings, one line per scenario, filter designed for and filter run (solid: the
    filter on the layout designed for it), with the goals as lines."""
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    groups = table.groupby(["scenario", "designed_for", "condition"], sort=False)
    for (scen, made_for, cond), g in groups:
        g = g.sort_values("markings")
        y = 1000 * g["estimate_rms_mean_m"].to_numpy()
        lo = 1000 * g["estimate_rms_low_m"].to_numpy()
        hi = 1000 * g["estimate_rms_high_m"].to_numpy()
        ax.errorbar(
            g["markings"],
            y,
            yerr=[y - lo, hi - y],
            marker="o",
            capsize=3,
            ls="-" if made_for == cond else "--",
            label=f"{scen} · {cond} on the layout for {made_for}",
        )
    for goal in goals_m:
        ax.axhline(1000 * goal, color="0.5", ls=":", lw=1.0)
        ax.annotate(
            f"{1000 * goal:g} mm",
            (ax.get_xlim()[0], 1000 * goal),
            fontsize=8,
            color="0.4",
            va="bottom",
        )
    ax.set_xlabel("markings K (designed layout)")
    ax.set_ylabel("estimate RMS error (mm)")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
