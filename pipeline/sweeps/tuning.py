"""The declared tuning rule of the pose-only baseline's process noise (eq. (E.8) of
docs/method/consistency.md), applied to a tuning sweep's runs.

The rule, declared before any result was read: on a grid of process-noise values (one field
of the filter's model, e.g. ``estimator.heading_variance``), take the **smallest** value whose
time-averaged pose NEES, averaged over the tuning robots, lies inside the 95 % band of an
average of that many χ²(3) variables (eq. (E.3)). When no grid value lies inside, the smallest
value whose average is at or below the band's upper bound (the least conservative filter that
is not overconfident); when none is, no choice (the grid is too narrow: widen it).

Pure core: a table of runs in, a frozen choice and a table out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..sim.epuck.metrics_consistency import POSE_DOF, chi2_band

#: A tuning sweep's name ends so (``fig6-tuning`` tunes ``fig6``); the condition it tunes.
TUNING_SUFFIX = "-tuning"
TUNED_CONDITION = "beam-updates"
#: How a value was chosen: inside the band, or (no value inside) the first below its top.
INSIDE, BELOW_TOP = "inside", "below-top"


@dataclass(frozen=True)
class TuningChoice:
    """The outcome of :func:`choose`.

    Attributes
    ----------
    value
        The chosen grid value (NaN: none qualifies).
    how
        :data:`INSIDE`, :data:`BELOW_TOP` or ``"none"``.
    table
        Per grid value: ``value``, ``robots``, ``nees_mean`` (the average over robots of each
        robot's time-averaged pose NEES; the rule's quantity), ``nees_median`` (their median,
        for reading beside it: one diverged robot sets the mean), ``band_low``,
        ``band_high``, ``inside``, ``estimate_rms_m_median`` (when given) and ``chosen``.
    """

    value: float
    how: str
    table: pd.DataFrame


def choose(
    values: NDArray[np.float64],
    nees: list[NDArray[np.float64]],
    rms: list[NDArray[np.float64]] | None = None,
) -> TuningChoice:
    """Apply the rule (module docstring) to grid ``values`` (ascending after sorting) and, per
    value, the robots' time-averaged pose NEES ``nees[i]`` (one per robot) and optionally their
    estimate RMS (m)."""
    order = np.argsort(values, kind="stable")
    rows = []
    for i in order:
        v = np.asarray(nees[i], dtype=float)
        v = v[np.isfinite(v)]
        lo, hi = chi2_band(dof=POSE_DOF, samples=v.size)
        mean = float(v.mean()) if v.size else float("nan")
        row: dict[str, object] = {
            "value": float(values[i]),
            "robots": int(v.size),
            "nees_mean": mean,
            "nees_median": float(np.median(v)) if v.size else float("nan"),
            "band_low": float(lo),
            "band_high": float(hi),
            "inside": bool(float(lo) <= mean <= float(hi)),
        }
        if rms is not None:
            r = np.asarray(rms[i], dtype=float)
            r = r[np.isfinite(r)]
            row["estimate_rms_m_median"] = float(np.median(r)) if r.size else float("nan")
        rows.append(row)
    table = pd.DataFrame(rows)
    table["chosen"] = False
    how, pick = "none", None
    inside = table.index[table["inside"]]
    if len(inside):
        how, pick = INSIDE, int(inside[0])
    else:
        below = table.index[table["nees_mean"] <= table["band_high"]]
        if len(below):
            how, pick = BELOW_TOP, int(below[0])
    if pick is None:
        return TuningChoice(float("nan"), how, table)
    table.loc[pick, "chosen"] = True
    return TuningChoice(float(table["value"].to_numpy(dtype=float)[pick]), how, table)


def choose_from_runs(runs: pd.DataFrame, axis: str, condition: str) -> TuningChoice:
    """:func:`choose` on a sweep's runs table (one row per point, condition and seed, with the
    axis column ``axis`` and the columns ``nees_mean`` and ``estimate_rms_m``), for the
    condition ``condition``.

    Raises
    ------
    ValueError
        When the runs hold no row of ``condition`` or no column ``axis``.
    """
    if axis not in runs:
        raise ValueError(f"the runs have no column {axis!r}")
    c = runs[runs["condition"] == condition]
    if c.empty:
        raise ValueError(f"the runs have no condition {condition!r}")
    groups = list(c.groupby(axis, sort=True))
    values = np.array([g[axis].to_numpy(dtype=float)[0] for _, g in groups])
    nees = [g["nees_mean"].to_numpy(dtype=float) for _, g in groups]
    rms = [g["estimate_rms_m"].to_numpy(dtype=float) for _, g in groups]
    return choose(values, nees, rms)
