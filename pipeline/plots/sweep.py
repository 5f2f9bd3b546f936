"""Figures of a parameter sweep: estimate error, tracking error and fraction lost against each
swept axis, and the paired gains of every pair of conditions."""

from __future__ import annotations

import itertools
from typing import Any, NamedTuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..estimation.registry import ordered
from .epuck import color

STYLES = ("-", "--", ":", "-.")
MARKERS = ("o", "s", "^", "D", "v")

#: The panels of :func:`sweep_figure`: summary column, y label, log scale. Each column's
#: interval is ``STEM_ci95_low`` / ``STEM_ci95_high`` (``STEM``: the column less ``_median``);
#: a panel whose interval the summary lacks is left out.
LEVEL_PANELS = (
    ("estimate_rms_m_median", "estimate RMS error (m), median and 95 % CI", True),
    ("tracking_rms_m_median", "tracking RMS against x_d (m), median and 95 % CI", True),
    ("fraction_lost", "fraction of runs lost, with 95 % CI", False),
)
#: Half-width (m) of the linear part of :func:`gain_figure`'s symmetric log scale.
GAIN_LINEAR = 1e-3
#: The panels of :func:`gain_figure`: paired column and y label.
GAIN_PANELS = (
    ("rms_gain_m_median", "estimate RMS gain (m), baseline − condition"),
    ("tracking_rms_gain_m_median", "tracking RMS gain (m), baseline − condition"),
)


class Line(NamedTuple):
    """How one curve of a sweep figure is drawn: line style, marker, colour, legend label."""

    style: str
    marker: str
    tint: str
    label: str


def _numeric(values: pd.Series) -> bool:
    return bool(pd.api.types.is_numeric_dtype(values)) and not pd.api.types.is_bool_dtype(values)


def _interval(column: str) -> tuple[str, str]:
    """The columns of ``column``'s 95 % interval."""
    stem = column.removesuffix("_median")
    return f"{stem}_ci95_low", f"{stem}_ci95_high"


def _groups(table: pd.DataFrame, others: list[str]) -> list[tuple[str, pd.DataFrame]]:
    """``table`` split by the values of the ``others`` axes, each part with its legend suffix
    (one part and no suffix without other axes)."""
    if not others:
        return [("", table)]
    parts = []
    for gkey, g in table.groupby(others, sort=True):
        keys = gkey if isinstance(gkey, tuple) else (gkey,)
        pairs = ", ".join(f"{o}={k}" for o, k in zip(others, keys, strict=True))
        parts.append((f" ({pairs})", g))
    return parts


def _draw(
    ax: Axes,
    rows: pd.DataFrame,
    axis: str,
    categories: list[Any] | None,
    column: str,
    *,
    shift: float,
    line: Line,
) -> None:
    """``column`` of ``rows`` against ``axis`` with its 95 % interval, drawn as ``line`` says:
    on a numeric axis (``categories`` None) a curve with its band, on a categorical one
    (``categories``: the axis values in order) points with error bars, moved by ``shift`` along
    the axis."""
    if categories is None:
        rows = rows.sort_values(axis)
        x = rows[axis].to_numpy(dtype=float)
    else:
        x = np.array([categories.index(v) for v in rows[axis]], dtype=float) + shift
    y, lo, hi = (rows[k].to_numpy(dtype=float) for k in (column, *_interval(column)))
    if categories is None:
        ax.plot(x, y, line.style, color=line.tint, marker=line.marker, label=line.label)
        ax.fill_between(x, lo, hi, color=line.tint, alpha=0.2)
    else:
        err = np.vstack([np.maximum(y - lo, 0.0), np.maximum(hi - y, 0.0)])
        ax.errorbar(x, y, yerr=err, fmt=line.marker, color=line.tint, capsize=3, label=line.label)


def _categories(table: pd.DataFrame, axis: str) -> list[Any] | None:
    """None for a numeric axis, else its values in order of appearance."""
    return None if _numeric(table[axis]) else list(dict.fromkeys(table[axis].tolist()))


def _label_axes(axes: list[Axes], axis: str, categories: list[Any] | None) -> None:
    for ax in axes:
        ax.set_xlabel(axis)
        ax.grid(alpha=0.3)
        if categories is not None:
            ax.set_xticks(range(len(categories)), [str(v) for v in categories], rotation=20)


def sweep_figure(title: str, summary: pd.DataFrame, axis: str, others: list[str]) -> Figure:
    """Panels against ``axis`` (:data:`LEVEL_PANELS`): median estimate RMS (m) and median
    tracking RMS against x_d (m), each with its bootstrap 95 % band, and the fraction of runs
    lost with its Wilson 95 % band, one line per condition present (in registry order; and per
    combination of the ``others`` axes, by line style)."""
    panels = [p for p in LEVEL_PANELS if _interval(p[0])[0] in summary.columns]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.25 * len(panels), 4.0), squeeze=False)
    categories = _categories(summary, axis)
    for (suffix, g), style in zip(_groups(summary, others), itertools.cycle(STYLES), strict=False):
        conds = ordered(list(dict.fromkeys(g["condition"])))
        for rank, cond in enumerate(conds):
            c = g[g["condition"] == cond]
            shift = 0.16 * (rank - 0.5 * (len(conds) - 1))
            line = Line(style, "o", color(cond), cond + suffix)
            for ax, (col, _, _) in zip(axes[0], panels, strict=True):
                _draw(ax, c, axis, categories, col, shift=shift, line=line)
    _label_axes(list(axes[0]), axis, categories)
    for ax, (_, ylabel, log) in zip(axes[0], panels, strict=True):
        ax.set_ylabel(ylabel)
        if log:
            ax.set_yscale("log")
        else:
            ax.set_ylim(-0.03, 1.03)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def gain_figure(title: str, paired: pd.DataFrame, axis: str, others: list[str]) -> Figure:
    """Panels against ``axis`` (:data:`GAIN_PANELS`, those the table has): the paired median
    gain, baseline − condition on the same seeds, of the estimate RMS and of the tracking RMS
    against x_d (m), with its bootstrap 95 % band, one line per pair (colour: the condition;
    marker: the baseline; line style: the combination of the ``others`` axes), on a scale linear
    within ±:data:`GAIN_LINEAR` and logarithmic beyond (millimetre gains stay visible beside
    decimetre ones). Above zero the condition did better."""
    panels = [p for p in GAIN_PANELS if p[0] in paired.columns]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.25 * len(panels), 4.0), squeeze=False)
    categories = _categories(paired, axis)
    bases = ordered(list(dict.fromkeys(paired["baseline"])))
    for (suffix, g), style in zip(_groups(paired, others), itertools.cycle(STYLES), strict=False):
        pairs = list(dict.fromkeys(zip(g["baseline"], g["condition"], strict=True)))
        for rank, (base, cond) in enumerate(pairs):
            c = g[(g["baseline"] == base) & (g["condition"] == cond)]
            shift = 0.1 * (rank - 0.5 * (len(pairs) - 1))
            marker = MARKERS[bases.index(base) % len(MARKERS)]
            line = Line(style, marker, color(cond), f"{base} − {cond}{suffix}")
            for ax, (col, _) in zip(axes[0], panels, strict=True):
                _draw(ax, c, axis, categories, col, shift=shift, line=line)
    _label_axes(list(axes[0]), axis, categories)
    for ax, (_, ylabel) in zip(axes[0], panels, strict=True):
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_yscale("symlog", linthresh=GAIN_LINEAR)
        ax.set_ylabel(ylabel)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{title}: paired gains (medians over seeds, 95 % bootstrap bands)")
    fig.tight_layout()
    return fig


def sweep_figures(
    name: str, summary: pd.DataFrame, axes: list[str], paired: pd.DataFrame | None = None
) -> dict[str, Figure]:
    """One figure per swept axis (file name → figure), and with the ``paired`` table one of the
    paired gains per axis (``NAME-AXIS-gains.png``)."""
    figures = {
        f"{name}-{axis}.png": sweep_figure(name, summary, axis, [a for a in axes if a != axis])
        for axis in axes
    }
    if paired is not None and not paired.empty:
        for axis in axes:
            others = [a for a in axes if a != axis]
            figures[f"{name}-{axis}-gains.png"] = gain_figure(name, paired, axis, others)
    return figures
