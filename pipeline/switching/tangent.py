"""The initial mode sequence of the sec. IV-C heuristic, from the tangent ray of x_d.

The ray from ``q_d(t)`` along ``θ_d(t)`` falls between two landmarks: the first one
counter-clockwise and the first one clockwise of it, seen from ``q_d(t)``. As t sweeps the
horizon, the pair changes; each stretch with one pair is a segment of x_d. Each segment gets
equally spaced switches alternating between its pair (the paper's "four equidistant time switches
per segment"), the landmark nearer the tangent first (eqs. (H.1)-(H.2) of docs/method/heuristic.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .sequences import ModeDurations, merge_identical


def tangent_pair(landmarks: NDArray[np.float64], xd: NDArray[np.float64]) -> NDArray[np.int64]:
    """For states ``xd`` (N, 5): the (counter-clockwise, clockwise) landmarks around the tangent
    ray, shape (N, 2)."""
    rel = landmarks[None, :, :] - xd[:, None, :2]
    bearing = np.arctan2(rel[..., 1], rel[..., 0])
    alpha = np.mod(bearing - xd[:, 2:3], 2 * np.pi)  # in [0, 2π): counter-clockwise angle
    left = np.argmin(alpha, axis=1)
    right = np.argmax(alpha, axis=1)
    return np.stack([left, right], axis=1).astype(np.int64)


def pair_segments(
    landmarks: NDArray[np.float64],
    t: NDArray[np.float64],
    xd: NDArray[np.float64],
    *,
    min_segment: float,
) -> list[tuple[float, float, tuple[int, int]]]:
    """Stretches of time with one tangent pair; stretches under ``min_segment`` are absorbed."""
    pairs = tangent_pair(landmarks, xd)
    keys = [tuple(sorted(map(int, p))) for p in pairs]
    segs: list[list[Any]] = []
    for i, key in enumerate(keys):
        if segs and segs[-1][2] == key:
            segs[-1][1] = float(t[i])
        else:
            segs.append([float(t[i]), float(t[i]), key])
    for i in range(1, len(segs)):
        segs[i][0] = segs[i - 1][1]
    segs[-1][1] = float(t[-1])
    changed = True
    while changed and len(segs) > 1:
        changed = False
        lengths = [s[1] - s[0] for s in segs]
        i = int(np.argmin(lengths))
        if lengths[i] < min_segment:
            if i == 0:
                segs[1][0] = segs[0][0]
            elif i == len(segs) - 1 or lengths[i - 1] >= lengths[i + 1]:
                segs[i - 1][1] = segs[i][1]
            else:
                segs[i + 1][0] = segs[i][0]
            del segs[i]
            changed = True
    merged: list[list[Any]] = []
    for s in segs:
        if merged and merged[-1][2] == s[2]:
            merged[-1][1] = s[1]
        else:
            merged.append(s)
    return [(s[0], s[1], (int(s[2][0]), int(s[2][1]))) for s in merged]


def initial_schedule(
    landmarks: NDArray[np.float64],
    t: NDArray[np.float64],
    xd: NDArray[np.float64],
    *,
    switches_per_segment: int,
    min_segment: float,
) -> ModeDurations:
    """(sequence, durations) of the paper's initial sequence σ⁰, τ⁰: each tangent-pair segment
    (:func:`pair_segments`) cut into ``switches_per_segment`` + 1 equal modes alternating between
    its pair, the landmark nearer the tangent first."""
    seq: list[int] = []
    dur: list[float] = []
    for a, b, (i, j) in pair_segments(landmarks, t, xd, min_segment=min_segment):
        mid = min(int(np.searchsorted(t, 0.5 * (a + b))), len(t) - 1)
        rel = landmarks[[i, j]] - xd[mid, :2]
        off = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - xd[mid, 2]))))
        first, second = (i, j) if off[0] <= off[1] else (j, i)
        n = switches_per_segment + 1
        for k in range(n):
            seq.append(first if k % 2 == 0 else second)
            dur.append((b - a) / n)
    return merge_identical(seq, dur)


def other_landmark(landmarks: NDArray[np.float64], state: NDArray[np.float64], current: int) -> int:
    """The landmark of the tangent pair at ``state`` (5,) that is not ``current``; if
    ``current`` is neither, the one nearer the tangent."""
    left, right = (int(v) for v in tangent_pair(landmarks, state[None, :])[0])
    if current == left:
        return right
    if current == right:
        return left
    rel = landmarks[[left, right]] - state[:2]
    off = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - state[2]))))
    return left if off[0] <= off[1] else right
