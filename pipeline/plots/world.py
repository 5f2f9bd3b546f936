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


def draw_world(
    ax: Axes, landmarks: list[dict[str, Any]], beams: list[Beam], *, extent: float
) -> None:
    """Landmarks as labelled dots and beams as dashed lines, cut at ``extent`` metres."""
    for bm in beams:
        pts = bm.drawing_points(extent=extent)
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


def _label_switches(ax: Axes, path: Any) -> None:
    mode = path["mode"].astype(str).to_numpy()
    xy = path[["x", "y"]].to_numpy()
    starts = np.flatnonzero(np.concatenate([[True], mode[1:] != mode[:-1]]))
    for i in starts:
        ax.plot(xy[i, 0], xy[i, 1], "k.", ms=5)
        ax.annotate(
            str(mode[i]),
            (xy[i, 0], xy[i, 1]),
            textcoords="offset points",
            xytext=(3, -10),
            fontsize=8,
        )


def schedule_figure(
    title: str,
    landmarks: list[dict[str, Any]],
    beams: list[Beam],
    desired: NDArray[np.float64],
    panels: list[tuple[str, Any]],
    *,
    snapshots: int = 4,
) -> Figure:
    """One panel per schedule (e.g. initial and final iteration, like the paper's fig. 3).

    Grey: x_d; black: the robot, labelled with the landmark chased from each switch on. On the
    last panel, ``snapshots`` instants (like fig. 5): blue disc the desired state, open disc the
    robot, joined by a line.
    """
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=(5.0 * n, 4.8), squeeze=False)
    lm_xy = np.array([[lm["x"], lm["y"]] for lm in landmarks]).reshape(-1, 2)
    for ax, (name, path) in zip(axes[0], panels, strict=True):
        xy = path[["x", "y"]].to_numpy()
        pts = np.vstack([desired[:, 1:3], xy, lm_xy])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.08 * float(max(hi - lo)) + 1e-3
        draw_world(ax, landmarks, beams, extent=float(np.abs(pts).max()) * 3 + 1.0)
        ax.plot(desired[:, 1], desired[:, 2], color="0.6", lw=4, alpha=0.7, label="desired $x_d$")
        ax.plot(xy[:, 0], xy[:, 1], color="k", lw=1.0, label="robot")
        _label_switches(ax, path)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(name, fontsize=10)
    if snapshots and panels:
        ax = axes[0][-1]
        path = panels[-1][1]
        t = path["t"].to_numpy()
        for k in range(1, snapshots + 1):
            ts = t[0] + (t[-1] - t[0]) * k / (snapshots + 1)
            i = int(np.searchsorted(t, ts))
            j = int(np.searchsorted(desired[:, 0], ts))
            j = min(j, len(desired) - 1)
            ax.plot(desired[j, 1], desired[j, 2], "o", color="tab:blue", ms=8, alpha=0.8)
            ax.plot(path["x"].iloc[i], path["y"].iloc[i], "o", mfc="none", mec="k", ms=8)
            ax.plot(
                [desired[j, 1], path["x"].iloc[i]],
                [desired[j, 2], path["y"].iloc[i]],
                color="tab:blue",
                lw=0.8,
            )
    axes[0][0].legend(loc="best", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
