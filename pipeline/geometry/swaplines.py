"""Swap lines and the cyclic order of landmarks (paper fig. 2, after Tovar et al. [21];
eqs. (B.7)-(B.8) of docs/method/beams.md).

Seen from a point, the landmarks have a counter-clockwise cyclic order. It changes only when two
landmarks line up *in the same direction*, i.e. when the point crosses the line through two
landmarks beyond one of them. Those half-lines are the swap lines: 2·C(n, 2) rays for n landmarks.
They turn a landmark-order sensor into binary beams.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .beams import Beam


def swap_lines(landmarks: ArrayLike, names: list[str] | None = None) -> list[Beam]:
    """The swap lines of ``landmarks`` (shape (n, 2), m) as rays.

    For each pair ``i < j`` two rays lie on the line through ``p_i`` and ``p_j``: one starts at
    ``p_j`` and points away from ``p_i`` (named ``swap:i-j:beyond-j``), the other starts at
    ``p_i`` and points away from ``p_j`` (``swap:i-j:beyond-i``). ``names`` replaces the indices
    in the labels. Landmarks that coincide raise ``ValueError``.
    """
    pts = np.asarray(landmarks, dtype=float).reshape(-1, 2)
    labels = names if names is not None else [str(i) for i in range(len(pts))]
    rays: list[Beam] = []
    for i, j in combinations(range(len(pts)), 2):
        pi, pj = pts[i], pts[j]
        if np.allclose(pi, pj, rtol=0.0, atol=1e-12):
            raise ValueError(f"landmarks {labels[i]} and {labels[j]} coincide")
        rays.append(Beam.ray(f"swap:{labels[i]}-{labels[j]}:beyond-{labels[j]}", pj, pj - pi))
        rays.append(Beam.ray(f"swap:{labels[i]}-{labels[j]}:beyond-{labels[i]}", pi, pi - pj))
    return rays


def swap_pairs(n: int) -> list[tuple[int, int]]:
    """The landmark pair ``(i, j)`` of each ray returned by :func:`swap_lines` for n landmarks."""
    return [pair for pair in combinations(range(n), 2) for _ in range(2)]


def cyclic_order(landmarks: ArrayLike, point: ArrayLike) -> NDArray[np.int64]:
    """Counter-clockwise order of the landmarks seen from ``point``, starting at landmark 0.

    Parameters
    ----------
    landmarks
        Shape (n, 2), metres, world frame.
    point
        Shape (2,), the observer's position (m).

    Returns
    -------
    ndarray of int, shape (n,)
        Landmark indices by increasing bearing, rotated so the first entry is 0.
    """
    pts = np.asarray(landmarks, dtype=float).reshape(-1, 2)
    rel = pts - np.asarray(point, dtype=float).reshape(2)
    bearing = np.arctan2(rel[:, 1], rel[:, 0])
    order = np.argsort(bearing, kind="stable")
    start = int(np.flatnonzero(order == 0)[0])
    return np.roll(order, -start).astype(np.int64)


def apply_swap(order: ArrayLike, i: int, j: int) -> NDArray[np.int64]:
    """Exchange landmarks ``i`` and ``j`` in a cyclic order and rotate it to start at 0."""
    arr = np.asarray(order, dtype=np.int64).copy()
    pi, pj = int(np.flatnonzero(arr == i)[0]), int(np.flatnonzero(arr == j)[0])
    arr[pi], arr[pj] = j, i
    start = int(np.flatnonzero(arr == 0)[0])
    return np.roll(arr, -start)
