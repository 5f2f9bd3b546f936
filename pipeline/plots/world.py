"""Figures of the plane: landmarks, beams, desired and actual paths."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ..geometry import Beam


def beam_from_dict(d: dict[str, Any]) -> Beam:
    """Rebuild a :class:`Beam` from its ``scenario.json`` entry."""
    return Beam(
        d["name"],
        d["a"],
        d["b"],
        d["c"],
        d["kind"],
        tuple(d["start"]) if d.get("start") is not None else None,
        tuple(d["end"]) if d.get("end") is not None else None,
        tuple(d["direction"]) if d.get("direction") is not None else None,
    )


def draw_world(ax: Axes, landmarks: list[dict[str, Any]], beams: list[Beam], extent: float) -> None:
    """Landmarks as labelled dots and beams as dashed lines, cut at ``extent`` metres."""
    for bm in beams:
        pts = bm.drawing_points(extent)
        ax.plot(pts[:, 0], pts[:, 1], ls="--", lw=1.0, color="tab:orange", alpha=0.8)
    for lm in landmarks:
        ax.plot(lm["x"], lm["y"], "o", color="tab:green", ms=7)
        ax.annotate(
            lm["name"],
            (lm["x"], lm["y"]),
            textcoords="offset points",
            xytext=(5, 5),
            color="tab:green",
            fontsize=9,
        )


def tracking_figure(
    title: str,
    landmarks: list[dict[str, Any]],
    beams: list[Beam],
    desired: NDArray[np.float64],
    actual: NDArray[np.float64],
    switch_points: list[tuple[float, float, str]],
) -> Figure:
    """Desired path (grey, thick), actual path (black), a label where each mode starts."""
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    pts = np.vstack(
        [
            desired[:, :2],
            actual[:, :2],
            np.array([[lm["x"], lm["y"]] for lm in landmarks]).reshape(-1, 2),
        ]
    )
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.1 * float(max(hi - lo)) + 1e-3
    extent = float(np.abs(pts).max()) * 3 + 1.0
    draw_world(ax, landmarks, beams, extent)
    ax.plot(desired[:, 0], desired[:, 1], color="0.6", lw=4, alpha=0.7, label="desired $x_d$")
    ax.plot(actual[:, 0], actual[:, 1], color="k", lw=1.2, label="robot")
    for x, y, label in switch_points:
        ax.plot(x, y, "k.", ms=5)
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(3, -10), fontsize=8)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig
