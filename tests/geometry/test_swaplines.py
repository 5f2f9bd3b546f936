"""Swap lines and cyclic order (paper fig. 2): the order changes exactly at swap-line crossings."""

from __future__ import annotations

from itertools import combinations
from math import comb

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pipeline.geometry import apply_swap, cyclic_order, detect_crossings, swap_lines, swap_pairs


def test_count_and_labels() -> None:
    pts = np.array([[0, 0], [1, 0], [0, 1], [2, 2]], dtype=float)
    rays = swap_lines(pts, ["A", "B", "C", "D"])
    assert len(rays) == 2 * comb(4, 2)
    assert rays[0].name == "swap:A-B:beyond-B" and rays[0].start == (1.0, 0.0)
    assert rays[1].name == "swap:A-B:beyond-A" and rays[1].direction == (-1.0, 0.0)
    assert swap_pairs(4)[:2] == [(0, 1), (0, 1)]


def test_cyclic_order_counter_clockwise_from_zero() -> None:
    pts = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=float)
    assert list(cyclic_order(pts, [0, 0])) == [0, 1, 2, 3]
    assert list(cyclic_order(pts[[0, 3, 2, 1]], [0, 0])) == [0, 3, 2, 1]


def test_crossing_a_swap_ray_swaps_the_pair() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]])
    before, after = cyclic_order(pts, [2.0, -0.1]), cyclic_order(pts, [2.0, 0.1])
    assert list(after) == list(apply_swap(before, 0, 1))
    # crossing the segment between the two landmarks changes nothing
    assert list(cyclic_order(pts, [0.5, -0.1])) == list(cyclic_order(pts, [0.5, 0.1]))


coord = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(
    landmarks=st.lists(st.tuples(coord, coord), min_size=3, max_size=5),
    path=st.lists(st.tuples(coord, coord), min_size=2, max_size=25),
)
def test_order_changes_exactly_at_swap_crossings(landmarks: list, path: list) -> None:
    pts = np.array(landmarks)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(len(pts))
    assume(d.min() > 0.05)
    # three collinear landmarks make several swap lines coincide: simultaneous crossings,
    # which the paper's "proper crossings" exclude
    for i, j, k in combinations(range(len(pts)), 3):
        u, v = pts[j] - pts[i], pts[k] - pts[i]
        assume(abs(u[0] * v[1] - u[1] * v[0]) > 1e-3)
    xy = np.array(path)
    rays = swap_lines(pts)
    pairs = swap_pairs(len(pts))
    t = np.arange(len(xy), dtype=float)
    # stay away from float ties: path samples far from every swap line and landmark
    for r in rays:
        assume(np.abs(r.signed_distance(xy)).min() > 1e-6)
    for p in pts:
        seg = xy[1:] - xy[:-1]
        w = p - xy[:-1]
        lam = np.clip(
            np.einsum("ij,ij->i", w, seg) / np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-300),
            0,
            1,
        )
        closest = xy[:-1] + lam[:, None] * seg
        assume(np.linalg.norm(closest - p, axis=1).min() > 1e-6)
    crossings = detect_crossings(rays, t, xy)
    for k in range(len(xy) - 1):
        order = cyclic_order(pts, xy[k])
        for c in crossings:
            if k <= c.time < k + 1:
                i, j = pairs[c.beam]
                order = apply_swap(order, i, j)
        assert list(order) == list(cyclic_order(pts, xy[k + 1]))
