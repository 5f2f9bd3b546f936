"""The swap-line figure (in the spirit of the paper's figs. 1-2)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..geometry import swap_lines


def swap_lines_figure(landmarks: pd.DataFrame, path: pd.DataFrame, events: pd.DataFrame) -> Figure:
    """Landmarks, their swap lines (rays), a path, and each change of the cyclic order."""
    pts = landmarks[["x", "y"]].to_numpy()
    fig, ax = plt.subplots(figsize=(6.0, 5.5))
    xy = path[["x", "y"]].to_numpy()
    allpts = np.vstack([pts, xy])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    pad = 0.15 * float(max(hi - lo))
    for ray in swap_lines(pts, list(landmarks["name"])):
        seg = ray.drawing_points(extent=10.0)
        ax.plot(seg[:, 0], seg[:, 1], color="tab:orange", lw=0.8, ls="--", alpha=0.8)
    ax.plot(xy[:, 0], xy[:, 1], color="k", lw=1.2, label="path")
    ax.plot(xy[0, 0], xy[0, 1], "ko", ms=4)
    for _, ev in events.iterrows():
        ax.plot(ev["x"], ev["y"], "s", color="tab:red", ms=4)
        ax.annotate(
            f"{ev['swap']}→{ev['order_after']}",
            (ev["x"], ev["y"]),
            textcoords="offset points",
            xytext=(4, 4),
            fontsize=7,
            color="tab:red",
        )
    for name, (x, y) in zip(landmarks["name"], pts, strict=True):
        ax.plot(x, y, "o", color="tab:green", ms=8)
        ax.annotate(
            name,
            (x, y),
            textcoords="offset points",
            xytext=(6, -10),
            color="tab:green",
            fontsize=10,
            weight="bold",
        )
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Swap lines: the cyclic order changes exactly at each crossing", fontsize=10)
    fig.tight_layout()
    return fig
