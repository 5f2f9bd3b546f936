"""Edits of a mode schedule given as its sequence and the modes' durations: merging adjacent
identical modes and dropping collapsed ones (used by the sec. IV-C heuristic)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray


class ModeDurations(NamedTuple):
    """A schedule: the mode of each segment and the segments' durations (s)."""

    sequence: list[int]
    durations: NDArray[np.float64]


class ModeTimes(NamedTuple):
    """A schedule: the mode of each segment and the interior switching times (s)."""

    sequence: list[int]
    times: NDArray[np.float64]


def merge_identical(sequence: Sequence[int], durations: ArrayLike) -> ModeDurations:
    """Merge adjacent identical modes (their durations add)."""
    d = np.asarray(durations, dtype=float)
    seq: list[int] = []
    out: list[float] = []
    for mode, dur in zip(sequence, d, strict=True):
        if seq and seq[-1] == mode:
            out[-1] += float(dur)
        else:
            seq.append(int(mode))
            out.append(float(dur))
    return ModeDurations(seq, np.array(out))


#: Modes shorter than this fraction of the horizon count as collapsed (closed bounds of the
#: optimizer, which come back from switching times as durations of a few ulps).
COLLAPSED = 1e-8


def drop_collapsed(sequence: Sequence[int], durations: ArrayLike, *, tol: float) -> ModeDurations:
    """Remove modes of duration ≤ ``tol`` (s), giving their time to the preceding kept mode
    (the following one for a first mode), then merge adjacent identical modes."""
    d = np.asarray(durations, dtype=float)
    seq: list[int] = []
    out: list[float] = []
    carry = 0.0
    for mode, dur in zip(sequence, d, strict=True):
        if dur <= tol:
            if out:
                out[-1] += float(dur)
            else:
                carry += float(dur)
            continue
        seq.append(int(mode))
        out.append(float(dur) + carry)
        carry = 0.0
    if not seq:  # all collapsed: keep the longest
        i = int(np.argmax(d))
        return ModeDurations([int(sequence[i])], np.array([float(d.sum())]))
    return merge_identical(seq, out)
