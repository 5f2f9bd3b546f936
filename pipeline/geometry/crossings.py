"""Exact detection of beam crossings along a sampled path (paper sec. II, "proper crossings";
eqs. (B.5)-(B.6) of docs/method/beams.md)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .beams import Beam


@dataclass(frozen=True)
class Crossing:
    """One crossing of a beam.

    Attributes
    ----------
    time
        Crossing time (s), linearly interpolated inside the sampling step.
    point
        Crossing point ``(x, y)`` (m, world frame), interpolated like ``time``.
    beam
        Index of the crossed beam in the list given to :func:`detect_crossings`.
    sign
        +1 when ``a·x + b·y + c`` goes from negative to positive, -1 otherwise.
    """

    time: float
    point: tuple[float, float]
    beam: int
    sign: int


def detect_crossings(
    beams: Sequence[Beam], t: ArrayLike, xy: ArrayLike, *, extent_tol: float = 1e-12
) -> list[Crossing]:
    """All proper crossings of ``beams`` by the piecewise-linear path ``(t, xy)``, in time order.

    The path is linear between samples. A crossing is a change of the sign of
    ``s = a·x + b·y + c`` between two samples with ``s != 0``:

    * strictly opposite signs at consecutive samples: one crossing, time and point interpolated
      (eq. (B.5) of docs/method/beams.md, exact for the piecewise-linear path);
    * a single sample exactly on the line between opposite signs: one crossing at that sample;
    * same sign on both sides of zero samples (the path touches the line): no crossing;
    * two or more consecutive samples on the line (the path runs along it for a whole step): not a
      proper crossing in the paper's sense, so none is reported.

    A segment or ray is crossed only where the crossing point lies on its extent (``extent_tol``
    metres of slack at the end points). Crossings in the same step are ordered by time; exact ties
    (a crossing at the intersection of two beams) by beam index.

    Parameters
    ----------
    beams
        The beams, indexed as in the result.
    t
        Sample times (s), shape (N,), non-decreasing.
    xy
        Sample positions (m, world frame), shape (N, 2).

    Returns
    -------
    list of Crossing
    """
    tt = np.asarray(t, dtype=float).reshape(-1)
    pts = np.asarray(xy, dtype=float).reshape(-1, 2)
    if tt.shape[0] != pts.shape[0]:
        raise ValueError("t and xy must have the same number of samples")
    found: list[tuple[float, int, Crossing]] = []
    if tt.shape[0] < 2:
        return []
    for index, beam in enumerate(beams):
        s = beam.signed_distance(pts)
        nz = np.flatnonzero(s != 0.0)
        if nz.size < 2:
            continue
        i0, i1 = nz[:-1], nz[1:]
        change = np.sign(s[i0]) != np.sign(s[i1])
        # A run of zeros longer than one sample means the path lies along the line.
        change &= (i1 - i0) <= 2
        for a_idx, b_idx in zip(i0[change], i1[change], strict=True):
            if b_idx - a_idx == 2:  # exactly one sample on the line
                lam, k = 0.0, int(a_idx) + 1
                time = float(tt[k])
                point = pts[k]
            else:
                k = int(a_idx)
                lam = float(s[k] / (s[k] - s[k + 1]))
                time = float(tt[k] + lam * (tt[k + 1] - tt[k]))
                point = pts[k] + lam * (pts[k + 1] - pts[k])
            if not bool(beam.on_support(point, extent_tol)):
                continue
            sign = 1 if s[a_idx] < 0 else -1
            found.append(
                (time, index, Crossing(time, (float(point[0]), float(point[1])), index, sign))
            )
    found.sort(key=lambda item: (item[0], item[1]))
    return [item[2] for item in found]
