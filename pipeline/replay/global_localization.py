"""Global localization judged against the truth: how far the robot travels, from an unknown
start (or from a kidnapping), until the estimate is within the goal and stays there, the error
after that, and how often the estimator declared itself localized while it was not.

Definitions (docs/method/markov-grid.md, (W.8)-(W.9)):

- A **segment** runs from the first sample to the first kidnapping, or from the end of a
  kidnapping to the next one (or the run's end). Distances are the truth's travel from the
  segment's start.
- A sample is **within** when its position error is at most ``goal_position`` (3 cm) and its
  heading error at most ``goal_heading`` (5°), the dataset authors' figures.
- The estimate **converged and stayed** at the first sample of the segment from which every
  later sample of the segment is within (``converged_m``, strict); with an ``excursion``
  tolerance, from which every later run of samples not within spans at most ``excursion`` m
  of travel (``converged_tolerant_m``). NaN: never.
- ``first_within_m``: where the segment's first sample within lies (the estimate may leave
  the goal again after it).
- The same with the position alone (within ``goal_position``, every later sample:
  ``converged_position_m``): the heading goal is missed even by the filters started at the
  true pose on some runs, so this says where the position alone settled.
- The errors **after convergence** are over the samples from ``converged_position_m`` to the
  segment's end (their largest position error is within the goal by construction; the RMS,
  and the heading's, are not).
- A **declaration** is a maximal run of samples the estimator reports itself localized (its
  ``converged`` flag); it is a **false convergence** when, at its first sample, the position
  error exceeds ``false_position`` (the dataset's ``false_recovery``, 5 cm).
- ``position_nees_declared``: the mean over the segment's declared samples (those with the
  ``converged`` flag) of the position NEES from the reported variances,
  ``e_x²/σ_x² + e_y²/σ_y²`` (2 degrees of freedom: 2 on average when the variances are
  honest; (D.12) of docs/method/replay.md). NaN without a declared sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from .estimator_kinds import uses_detections
from .run import ReplayResult, is_global

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SegmentScore:
    """One segment of one estimator (see the module docstring; m, rad)."""

    start: int
    end: int
    travelled: float
    first_within: float
    converged: float
    converged_tolerant: float
    converged_position: float
    position_rms_after: float
    position_max_after: float
    heading_rms_after: float
    heading_max_after: float
    declarations: int
    false_convergences: int
    position_nees_declared: float = float("nan")


def position_nees(error: Array, variance: Array) -> Array:
    """(n,) position NEES ``e_x²/σ_x² + e_y²/σ_y²`` of the (n, 2) position errors (m) and
    the (n, 2) reported variances (m², the covariance's diagonal); (D.12)."""
    return np.asarray(np.sum(error**2 / variance, axis=1))


def convergence_index(within: NDArray[np.bool_], distance: Array, excursion: float) -> int | None:
    """The first index of a sample within from which every later run of samples not within
    spans at most ``excursion`` of ``distance`` (from the run's first sample to the sample
    after it, or to the last sample for a run still open at the end); None when there is no
    such sample. ``excursion = 0`` asks every later sample to be within."""
    w = np.asarray(within, dtype=bool)
    n = len(w)
    if not w.any():
        return None
    # runs of samples not within, as [a, b) with b exclusive
    padded = np.concatenate([[True], w, [True]])
    change = np.flatnonzero(padded[1:] != padded[:-1])
    runs = list(zip(change[0::2], change[1::2], strict=True))
    first = int(np.argmax(w))
    for a, b in reversed(runs):
        if b <= first:
            break
        span = float(distance[min(b, n - 1)] - distance[a])
        if excursion <= 0.0 or span > excursion:
            return int(b) if b < n else None
    return first


def declarations(flag: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Start indices of the maximal runs of ``True`` in ``flag``."""
    f = np.asarray(flag, dtype=bool)
    prev = np.concatenate([[False], f[:-1]])
    return np.flatnonzero(f & ~prev)


def score_segment(
    position_error: Array,
    heading_error: Array,
    distance: Array,
    converged: NDArray[np.bool_],
    start: int,
    end: int,
    *,
    goal_position: float,
    goal_heading: float,
    excursion: float,
    false_position: float,
    nees: Array | None = None,
) -> SegmentScore:
    """Score samples ``start:end`` (see the module docstring); errors in m and rad (signed
    heading), ``distance`` the truth's travel (m), ``converged`` the estimator's flag,
    ``nees`` the position NEES per sample (:func:`position_nees`; None: not scored)."""
    pos = position_error[start:end]
    head = np.abs(heading_error[start:end])
    dist = distance[start:end] - distance[start]
    within = (pos <= goal_position) & (head <= goal_heading)
    strict = convergence_index(within, dist, 0.0)
    tolerant = convergence_index(within, dist, excursion)
    position = convergence_index(pos <= goal_position, dist, 0.0)
    nan = float("nan")
    if position is None:
        rms = mx = hrms = hmx = nan
    else:
        p, h = pos[position:], head[position:]
        rms, mx = float(np.sqrt(np.mean(p**2))), float(np.max(p))
        hrms, hmx = float(np.sqrt(np.mean(h**2))), float(np.max(h))
    starts = declarations(converged[start:end])
    false = int(np.count_nonzero(pos[starts] > false_position)) if len(starts) else 0
    declared = converged[start:end]
    nees_declared = (
        float(np.mean(nees[start:end][declared])) if nees is not None and declared.any() else nan
    )
    return SegmentScore(
        start,
        end,
        float(dist[-1]) if len(dist) else 0.0,
        float(dist[int(np.argmax(within))]) if within.any() else nan,
        float(dist[strict]) if strict is not None else nan,
        float(dist[tolerant]) if tolerant is not None else nan,
        float(dist[position]) if position is not None else nan,
        rms,
        mx,
        hrms,
        hmx,
        len(starts),
        false,
        nees_declared,
    )


def segments(
    n: int, kidnaps: list[tuple[int, int]] | tuple[tuple[int, int], ...]
) -> list[tuple[int, int]]:
    """The segments ``(start, end)`` of a run of ``n`` samples with kidnappings given as
    ``(first, after)`` sample indices: from 0 to the first one, and from each one's end to the
    next one's start (or ``n``)."""
    bounds = [0, *[min(b, n) for _, b in kidnaps]]
    ends = [a for a, _ in kidnaps] + [n]
    return [(s, e) for s, e in zip(bounds, ends, strict=True) if e > s]


def step_ms(seconds: Array | None) -> dict[str, float]:
    """Median and 95th percentile (ms) of an estimator's measured step times (CPU time of
    the replaying thread)."""
    if seconds is None or len(seconds) == 0:
        return {"median_ms": float("nan"), "p95_ms": float("nan"), "steps": 0}
    ms = 1e3 * np.asarray(seconds)
    return {
        "median_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "steps": len(ms),
    }


#: Heading goal (rad): the dataset authors' 5° (their paper, sec. 4: "a precision of 3 cm and 5°").
GOAL_HEADING = float(np.radians(5.0))
#: Excursion tolerance (m of travel) of ``converged_tolerant_m``: an assumption (a sixth of the
#: authors' 20 cm convergence distance, fixed before looking at the results).
EXCURSION = 0.05

GLOBAL_COLUMNS = [
    "dataset",
    "split",
    "estimator",
    "kind",
    "start",
    "segment",
    "after",
    "start_s",
    "segment_m",
    "first_within_m",
    "converged_m",
    "converged_tolerant_m",
    "converged_position_m",
    "position_rms_after_m",
    "position_max_after_m",
    "heading_rms_after_deg",
    "heading_max_after_deg",
    "declarations",
    "false_convergences",
    "position_nees_declared",
]


def global_table(r: ReplayResult) -> pd.DataFrame:
    """One row per estimator with beam updates or a grid and per segment of the run
    (``segment`` 0 from the start, ``after`` ``start``; then one per kidnapping, ``after``
    ``kidnapping``): the scores of :func:`score_segment` (m, degrees). ``start`` is
    ``unknown`` for the global-localization estimators (:func:`~pipeline.replay.run.is_global`)
    and ``initial pose`` for the filters started at the truth's first pose, there as a
    yardstick: how far *they* go before staying within the goal.
    The compute per step is not here: it is machine-dependent (the replay manifest's
    ``step_ms``)."""
    ev = r.dataset.evaluation
    n = len(r.log.t)
    segs = segments(n, r.kidnaps)
    rows = []
    globals_ = {c.name for c in r.dataset.estimators if is_global(c)}
    for e in r.estimators:
        if not uses_detections(e.run.kind):
            continue
        flag = e.run.converged if e.run.converged is not None else np.ones(n, dtype=bool)
        assert r.log.truth is not None
        nees = position_nees(e.run.states[:, :2] - r.log.truth[:, :2], e.run.variances[:, :2])
        for i, (a, b) in enumerate(segs):
            s = score_segment(
                e.position_error,
                e.heading_error,
                r.distance,
                flag,
                a,
                b,
                goal_position=ev.goal,
                goal_heading=GOAL_HEADING,
                excursion=EXCURSION,
                false_position=ev.false_recovery,
                nees=nees,
            )
            rows.append(
                {
                    "dataset": r.dataset.name,
                    "split": r.dataset.split,
                    "estimator": e.run.name,
                    "kind": e.run.kind,
                    "start": "unknown" if e.run.name in globals_ else "initial pose",
                    "segment": i,
                    "after": "start" if a == 0 else "kidnapping",
                    "start_s": float(r.log.t[a]),
                    "segment_m": s.travelled,
                    "first_within_m": s.first_within,
                    "converged_m": s.converged,
                    "converged_tolerant_m": s.converged_tolerant,
                    "converged_position_m": s.converged_position,
                    "position_rms_after_m": s.position_rms_after,
                    "position_max_after_m": s.position_max_after,
                    "heading_rms_after_deg": float(np.degrees(s.heading_rms_after)),
                    "heading_max_after_deg": float(np.degrees(s.heading_max_after)),
                    "declarations": s.declarations,
                    "false_convergences": s.false_convergences,
                    "position_nees_declared": s.position_nees_declared,
                }
            )
    return pd.DataFrame(rows, columns=GLOBAL_COLUMNS)


def step_times(r: ReplayResult) -> dict[str, dict[str, float]]:
    """Per estimator, :func:`step_ms` of its measured step times (machine-dependent)."""
    return {e.run.name: step_ms(e.run.step_seconds) for e in r.estimators}


GLOBAL_SUMMARY_COLUMNS = [
    "estimator",
    "split",
    "after",
    "segments",
    "converged",
    "first_within_median_m",
    "converged_median_m",
    "converged_tolerant_median_m",
    "converged_position_median_m",
    "converged_position_max_m",
    "position_rms_after_max_m",
    "false_convergences",
    "position_nees_declared_median",
]


def global_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per estimator, split (``development``, ``held-out`` and ``all``) and kind of segment
    (``start``, ``kidnapping``) of the :func:`global_table` rows of several runs: segments,
    those whose position converged and stayed, the median distances (m; a segment that never
    converged counts as its whole length, a lower bound), the largest position-only distance,
    the largest RMS error after, the false convergences, and the median over the segments of
    their mean position NEES on the declared samples (NaN segments left out)."""
    rows: list[dict[str, Any]] = []
    if table.empty:
        return pd.DataFrame(rows, columns=GLOBAL_SUMMARY_COLUMNS)
    for (est, after), grp in table.groupby(["estimator", "after"], sort=False):
        for split in ("development", "held-out", "all"):
            g = grp if split == "all" else grp[grp["split"] == split]
            if g.empty:
                continue

            def median(col: str, g: pd.DataFrame = g) -> float:
                return float(np.median(g[col].fillna(g["segment_m"])))

            rows.append(
                {
                    "estimator": est,
                    "split": split,
                    "after": after,
                    "segments": len(g),
                    "converged": int(g["converged_position_m"].notna().sum()),
                    "first_within_median_m": median("first_within_m"),
                    "converged_median_m": median("converged_m"),
                    "converged_tolerant_median_m": median("converged_tolerant_m"),
                    "converged_position_median_m": median("converged_position_m"),
                    "converged_position_max_m": float(g["converged_position_m"].max()),
                    "position_rms_after_max_m": float(g["position_rms_after_m"].max()),
                    "false_convergences": int(g["false_convergences"].sum()),
                    "position_nees_declared_median": float(g["position_nees_declared"].median()),
                }
            )
    return pd.DataFrame(rows, columns=GLOBAL_SUMMARY_COLUMNS)
