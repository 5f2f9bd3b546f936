"""Figures of the e-puck experiments (sec. V; in the spirit of the paper's figs. 6 and 7): paths
with the estimate's covariance ellipses at the crossings, error bands, errors per loop, the
filters' consistency (NEES and NIS against their χ² bands) and the self-calibrating filter's
ratios over time."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse
from scipy.stats import chi2

from ..estimation.registry import ordered
from ..geometry import Beam
from .world import draw_world

#: One colour per registered condition; other conditions take :data:`SPARE_COLORS` in turn.
COLORS = {"odometry-only": "tab:red", "beam-updates": "tab:blue", "self-calibrating": "teal"}
SPARE_COLORS = ("tab:brown", "tab:pink", "tab:olive", "tab:gray")
#: Mahalanobis radius² of a 95 % ellipse in the plane (χ², 2 dof).
ELLIPSE_95 = float(chi2.ppf(0.95, 2))


def color(condition: str) -> str:
    """The colour of a condition (registered ones fixed, others from a spare cycle)."""
    if condition in COLORS:
        return COLORS[condition]
    return SPARE_COLORS[sum(map(ord, condition)) % len(SPARE_COLORS)]


def covariance_ellipse(
    x: float, y: float, pxx: float, pxy: float, pyy: float, **kw: Any
) -> Ellipse:
    """The 95 % ellipse of a position covariance (m²) centred at ``(x, y)`` (m): semi-axes
    ``√(5.99 λᵢ)`` along the eigenvectors."""
    vals, vecs = np.linalg.eigh(np.array([[pxx, pxy], [pxy, pyy]]))
    vals = np.maximum(vals, 0.0)
    angle = float(np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1])))
    w, h = 2.0 * np.sqrt(ELLIPSE_95 * vals[1]), 2.0 * np.sqrt(ELLIPSE_95 * vals[0])
    return Ellipse((x, y), float(w), float(h), angle=angle, fill=False, **kw)


def epuck_paths_figure(
    title: str,
    landmarks: list[dict[str, Any]],
    beams: list[Beam],
    paths: pd.DataFrame,
    *,
    snapshots: int = 4,
    ellipses: pd.DataFrame | None = None,
) -> Figure:
    """One panel per condition: markings, landmarks, x_d, the true path and the estimate of
    seed 0, with snapshots of desired (purple disc), estimated (orange) and actual (open disc)
    positions; with ``ellipses``, the estimate's 95 % covariance ellipse at every detection and
    the true position then (black ×): a consistent filter has about 95 % of the crosses inside
    their ellipses."""
    conds = ordered(list(dict.fromkeys(paths["condition"])))
    fig, axes = plt.subplots(1, len(conds), figsize=(5.2 * len(conds), 4.8), squeeze=False)
    for ax, cond in zip(axes[0], conds, strict=True):
        p = paths[paths["condition"] == cond]
        pts = np.vstack([p[["x", "y"]].to_numpy(), p[["x_d", "y_d"]].to_numpy()])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.1 * float(max(hi - lo)) + 0.02
        draw_world(ax, landmarks, beams, extent=3.0)
        c = color(cond)
        ax.plot(p["x_d"], p["y_d"], color="0.6", lw=4, alpha=0.6, label="desired $x_d$")
        ax.plot(p["x"], p["y"], color="k", lw=0.8, label="true path")
        ax.plot(p["x_hat"], p["y_hat"], color=c, lw=0.8, alpha=0.8, label="estimate")
        t = p["t"].to_numpy()
        for k in range(1, snapshots + 1):
            i = int(np.searchsorted(t, t[-1] * k / (snapshots + 1)))
            row = p.iloc[min(i, len(p) - 1)]
            ax.plot(row["x_d"], row["y_d"], "o", color="tab:purple", ms=9, alpha=0.7)
            ax.plot(row["x_hat"], row["y_hat"], "o", color="tab:orange", ms=6)
            ax.plot(row["x"], row["y"], "o", mfc="none", mec="k", ms=7)
        inside = ""
        if ellipses is not None:
            e = ellipses[ellipses["condition"] == cond]
            hits = 0
            cols = ("x", "y", "x_hat", "y_hat", "p_xx", "p_xy", "p_yy")
            for x, y, xh, yh, pxx, pxy, pyy in e[list(cols)].to_numpy(dtype=float):
                ax.add_patch(covariance_ellipse(xh, yh, pxx, pxy, pyy, ec=c, lw=0.7, alpha=0.8))
                ax.plot(x, y, "x", color="k", ms=3, mew=0.6)
                d = np.array([x - xh, y - yh])
                P = np.array([[pxx, pxy], [pxy, pyy]])
                hits += float(d @ np.linalg.solve(P, d)) <= ELLIPSE_95
            if len(e):
                inside = f"; truth inside {hits}/{len(e)} ellipses"
        lm = np.array([[m["x"], m["y"]] for m in landmarks]).reshape(-1, 2)
        allp = np.vstack([pts, lm])
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"{cond} (seed 0{inside})", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes[0][0].legend(loc="best", fontsize=7)
    fig.suptitle(
        title + " — purple: desired now, orange: estimate, open: robot; "
        "ellipses: 95 % at detections, ×: truth",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def by_condition(table: pd.DataFrame) -> Iterator[tuple[str, pd.DataFrame, str]]:
    """``(condition, its rows, its colour)`` for every condition of ``table``, sorted by name
    (the order of ``groupby``)."""
    for cond, g in table.groupby("condition"):
        yield str(cond), g, color(str(cond))


def finish_panel(fig: Figure, ax: Axes, *, xlabel: str, ylabel: str, title: str) -> Figure:
    """Label a one-panel figure's axes, title it and lay it out; the figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def error_bands_figure(title: str, bands: pd.DataFrame, *, threshold: float) -> Figure:
    """Median and 5-95 % band of the estimate error (m) over time (s), every condition, and
    the lost threshold (m)."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for cond, g, c in by_condition(bands):
        ax.fill_between(g["t"], g["p5_m"], g["p95_m"], color=c, alpha=0.2)
        ax.plot(g["t"], g["median_m"], color=c, label=f"{cond} (median, 5-95 %)")
    ax.axhline(threshold, color="0.3", ls=":", lw=1, label=f"lost threshold {threshold:g} m")
    return finish_panel(fig, ax, xlabel="t (s)", ylabel="position estimate error (m)", title=title)


def loops_figure(title: str, loops: pd.DataFrame, *, threshold: float) -> Figure:
    """Largest estimate error (m) in each loop (median and 95th percentile over seeds), and the
    lost threshold (m)."""
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    for cond, g, c in by_condition(loops):
        ax.plot(g["loop"], g["max_error_median_m"], "o-", color=c, label=f"{cond} median")
        ax.plot(
            g["loop"], g["max_error_p95_m"], "o--", color=c, alpha=0.5, label=f"{cond} 95th pct"
        )
    ax.axhline(threshold, color="0.3", ls=":", lw=1)
    return finish_panel(fig, ax, xlabel="loop", ylabel="largest error in the loop (m)", title=title)


def loop_rms_figure(title: str, loops: pd.DataFrame) -> Figure:
    """Per loop: the tracking RMS (true position against x_d, left) and the estimate RMS
    (right), medians over seeds with their bootstrap 95 % bands, one line per condition (in
    registry order): how tracking and estimate evolve loop after loop."""
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 3.6))
    panels = (
        (axes[0], "tracking_rms_m", "tracking RMS against x_d in the loop (m)"),
        (axes[1], "estimate_rms_m", "estimate RMS in the loop (m)"),
    )
    for cond in ordered(list(dict.fromkeys(loops["condition"]))):
        g = loops[loops["condition"] == cond].sort_values("loop")
        c = color(cond)
        for ax, metric, _ in panels:
            ax.fill_between(
                g["loop"], g[f"{metric}_ci95_low"], g[f"{metric}_ci95_high"], color=c, alpha=0.2
            )
            ax.plot(g["loop"], g[f"{metric}_median"], "o-", color=c, ms=3, label=cond)
    for ax, _, label in panels:
        ax.set_xlabel("loop")
        ax.set_ylabel(label, fontsize=9)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title + " (medians over seeds, 95 % bootstrap bands)", fontsize=10)
    fig.tight_layout()
    return fig


def consistency_figure(title: str, nees: pd.DataFrame, nis: pd.DataFrame) -> Figure:
    """Left: the average pose NEES over seeds against time, per condition, with its χ² 95 %
    band (grey; 3 dof, averaged over the seeds). Right: the average NIS of the updates in each
    time window with its band (1 dof, averaged over the window's updates). Log scales: an
    overconfident filter sits far above its band, a conservative one below."""
    fig, (ax_e, ax_n) = plt.subplots(1, 2, figsize=(11.0, 3.8))
    conds = ordered(list(dict.fromkeys(nees["condition"])))
    for cond in conds:
        g = nees[nees["condition"] == cond]
        ax_e.plot(g["t"], g["nees_mean"], color=color(cond), lw=1.0, label=cond)
    if len(nees):
        lo, hi = float(nees["band_low"].iloc[0]), float(nees["band_high"].iloc[0])
        ax_e.axhspan(lo, hi, color="0.5", alpha=0.3, label=f"95 % band [{lo:.2f}, {hi:.2f}]")
    ax_e.set_yscale("log")
    ax_e.set_xlabel("t (s)")
    ax_e.set_ylabel("average NEES of (x, y, θ)")
    ax_e.legend(fontsize=7)
    for cond in conds:
        g = nis[nis["condition"] == cond]
        g = g[g["updates"] > 0]
        if g.empty:
            continue
        mid = 0.5 * (g["t_start"] + g["t_end"])
        c = color(cond)
        ax_n.plot(mid, g["nis_mean"], "o-", color=c, ms=3, lw=1.0, label=cond)
        ax_n.fill_between(mid, g["band_low"], g["band_high"], color=c, alpha=0.15)
    ax_n.axhline(1.0, color="0.3", ls=":", lw=1)
    ax_n.set_yscale("log")
    ax_n.set_xlabel("t (s)")
    ax_n.set_ylabel("average NIS per window (bands: 95 %)")
    ax_n.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def calibration_figure(title: str, calibration: pd.DataFrame) -> Figure:
    """One panel per ratio: the self-calibrating filter's estimate over time (median and 5-95 %
    band over seeds) against the true ratio (dashed: the median over seeds; one value for the
    one cited robot), and the median posterior standard deviation (dotted, right axis) against
    the prior's: where it does not shrink, the ratio is not observed."""
    names = list(dict.fromkeys(calibration["ratio"]))
    fig, axes = plt.subplots(1, len(names), figsize=(4.0 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        g = calibration[calibration["ratio"] == name]
        ax.fill_between(g["t"], g["estimate_p5"], g["estimate_p95"], color="teal", alpha=0.2)
        ax.plot(g["t"], g["estimate_median"], color="teal", lw=1.2, label="estimate (median)")
        ax.axhline(float(g["true_median"].iloc[0]), color="k", ls="--", lw=1, label="true")
        ax.set_xlabel("t (s)")
        ax.set_title(name, fontsize=10)
        twin = ax.twinx()
        twin.plot(g["t"], g["sigma_median"], color="0.4", ls=":", lw=1.2, label="posterior σ")
        twin.set_ylim(0.0, 1.05 * float(g["sigma_median"].max()))
        twin.tick_params(labelsize=7)
        if name == names[0]:
            ax.legend(fontsize=7, loc="lower right")
        if name == names[-1]:
            twin.set_ylabel("posterior σ (dotted)", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def nees_distribution_figure(title: str, runs: pd.DataFrame, dof: dict[str, int]) -> Figure:
    """The seeds' final full-state NEES (``runs``' ``nees_full_final``) per condition: its
    empirical CDF against the χ² CDF of that filter's number of states (``dof``: condition →
    n; eq. (E.7) of docs/method/consistency.md), one panel per number of states. A consistent
    filter follows its χ² curve; an overconfident one lies to its right. Log x axis."""
    groups = sorted(set(dof.values()))
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 3.8), squeeze=False)
    for ax, n in zip(axes[0], groups, strict=True):
        conds = [c for c in ordered(list(dof)) if dof[c] == n]
        top = 1.0
        for cond in conds:
            v = np.sort(runs.loc[runs["condition"] == cond, "nees_full_final"].to_numpy(float))
            v = v[np.isfinite(v)]
            if v.size == 0:
                continue
            top = max(top, float(v[-1]))
            ecdf = np.arange(1, v.size + 1) / v.size
            ax.step(v, ecdf, where="post", color=color(cond), lw=1.2, label=cond)
        x = np.geomspace(max(1e-3, chi2.ppf(1e-4, n)), max(top, chi2.ppf(0.9999, n)), 400)
        ax.plot(x, chi2.cdf(x, n), color="0.2", ls="--", lw=1.0, label=f"χ²({n}) CDF")
        ax.set_xscale("log")
        ax.set_xlabel(f"final NEES of the full state ({n} states)")
        ax.set_ylabel("fraction of seeds")
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
