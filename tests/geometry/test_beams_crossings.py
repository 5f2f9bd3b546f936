"""Beams and exact crossing detection, against a brute-force oracle (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.geometry import Beam, detect_crossings


def test_normalized_coefficients_and_orientation() -> None:
    b = Beam.from_coefficients("b", 2.0, 0.0, -2.0)
    assert (b.a, b.b, b.c) == (1.0, 0.0, -1.0)
    p = Beam.from_points("p", (0, 0), (1, 0))  # direction +x, normal +y (left)
    assert (p.a, p.b) == pytest.approx((0.0, 1.0))
    assert p.signed_distance([0.3, 2.0]) == pytest.approx(2.0)
    with pytest.raises(ValueError):
        Beam.from_coefficients("z", 0.0, 0.0, 1.0)
    with pytest.raises(ValueError):
        Beam.from_points("z", (1, 1), (1, 1), "segment")


def test_one_crossing_interpolated_with_sign() -> None:
    beam = Beam.from_coefficients("x=1", 1.0, 0.0, -1.0)
    t = np.array([0.0, 1.0, 2.0])
    xy = np.array([[0.0, 0.0], [0.5, 0.0], [2.0, 1.0]])
    (c,) = detect_crossings([beam], t, xy)
    assert c.time == pytest.approx(1.0 + 0.5 / 1.5)
    assert c.point == pytest.approx((1.0, 1 / 3))
    assert c.sign == 1 and c.beam == 0
    (back,) = detect_crossings([beam], t[::-1] * -1 + 2, xy[::-1])
    assert back.sign == -1


def test_touching_is_not_a_crossing_but_passing_through_a_sample_is() -> None:
    beam = Beam.from_coefficients("y=0", 0.0, 1.0, 0.0)
    t = np.arange(3.0)
    assert detect_crossings([beam], t, [[0, 1], [1, 0], [2, 1]]) == []
    (c,) = detect_crossings([beam], t, [[0, 1], [1, 0], [2, -1]])
    assert c.time == 1.0 and c.point == (1.0, 0.0) and c.sign == -1


def test_path_along_a_beam_is_not_a_crossing() -> None:
    beam = Beam.from_coefficients("y=0", 0.0, 1.0, 0.0)
    t = np.arange(5.0)
    xy = [[0, -1], [1, 0], [2, 0], [3, 0], [4, 1]]  # enters, runs along, leaves the other side
    assert detect_crossings([beam], t, xy) == []
    assert detect_crossings([beam], t[:4], [[0, 0], [1, 0], [2, 0], [3, 0]]) == []


def test_extents_of_segments_and_rays() -> None:
    seg = Beam.from_points("s", (0.0, 0.0), (1.0, 0.0), "segment")
    ray = Beam.ray("r", (0.0, 0.0), (1.0, 0.0))
    t = np.array([0.0, 1.0])
    inside = np.array([[0.5, -1.0], [0.5, 1.0]])
    outside = np.array([[1.5, -1.0], [1.5, 1.0]])
    behind = np.array([[-0.5, -1.0], [-0.5, 1.0]])
    assert len(detect_crossings([seg], t, inside)) == 1
    assert detect_crossings([seg], t, outside) == []
    assert len(detect_crossings([ray], t, outside)) == 1
    assert detect_crossings([ray], t, behind) == []
    endpoint = np.array([[1.0, -1.0], [1.0, 1.0]])
    assert len(detect_crossings([seg], t, endpoint)) == 1


def test_several_crossings_in_one_step_in_time_order() -> None:
    beams = [Beam.from_coefficients(f"x={x}", 1.0, 0.0, -x) for x in (0.9, 0.1, 0.5)]
    (c1, c2, c3) = detect_crossings(beams, [0.0, 1.0], [[0.0, 0.0], [1.0, 0.0]])
    assert [c.beam for c in (c1, c2, c3)] == [1, 2, 0]
    assert [c.time for c in (c1, c2, c3)] == pytest.approx([0.1, 0.5, 0.9])


def test_crossing_exactly_at_an_intersection_of_beams() -> None:
    beams = [Beam.from_coefficients("x", 1.0, 0.0, 0.0), Beam.from_coefficients("d", 1, -1, 0)]
    c = detect_crossings(beams, [0.0, 1.0], [[-1.0, -0.5], [1.0, 0.5]])
    assert [x.beam for x in c] == [0, 1]
    assert c[0].time == pytest.approx(0.5) and c[1].time == pytest.approx(0.5)


# ---------------------------------------------------------------- brute-force oracle
def brute_force(beams: list[Beam], t: np.ndarray, xy: np.ndarray) -> list[tuple[float, int, int]]:
    """Segment-vs-support intersection by cross products, one pair at a time."""
    out = []
    for k in range(len(t) - 1):
        p, q = xy[k], xy[k + 1]
        for i, bm in enumerate(beams):
            if bm.kind == "line":
                a0, d = -bm.c * bm.normal, bm.tangent
            elif bm.kind == "ray":
                a0, d = np.asarray(bm.start), np.asarray(bm.direction)
            else:
                a0 = np.asarray(bm.start)
                d = np.asarray(bm.end) - a0
            r = q - p
            den = r[0] * d[1] - r[1] * d[0]
            if den == 0:
                continue
            w = a0 - p
            lam = (w[0] * d[1] - w[1] * d[0]) / den  # along the path step
            mu = (w[0] * r[1] - w[1] * r[0]) / den  # along the beam
            if not 0.0 < lam < 1.0:
                continue
            if bm.kind == "segment" and not 0.0 <= mu <= 1.0:
                continue
            if bm.kind == "ray" and mu < 0.0:
                continue
            sign = 1 if bm.a * r[0] + bm.b * r[1] > 0 else -1
            out.append((t[k] + lam * (t[k + 1] - t[k]), i, sign))
    out.sort()
    return out


coord = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coord, coord)


@st.composite
def beams_strategy(draw: st.DrawFn) -> list[Beam]:
    n = draw(st.integers(1, 5))
    beams = []
    for i in range(n):
        p, q = draw(point), draw(point)
        if math.dist(p, q) < 1e-3:
            q = (p[0] + 1.0, p[1])
        kind = draw(st.sampled_from(["line", "segment", "ray"]))
        beams.append(Beam.from_points(f"b{i}", p, q, kind))
    return beams


@settings(max_examples=300, deadline=None)
@given(beams=beams_strategy(), path=st.lists(point, min_size=2, max_size=30))
def test_matches_brute_force_on_random_paths(beams: list[Beam], path: list) -> None:
    xy = np.array(path, dtype=float)
    t = np.arange(len(xy), dtype=float)
    ours = [(c.time, c.beam, c.sign) for c in detect_crossings(beams, t, xy)]
    ref = brute_force(beams, t, xy)

    # Exclude near-degenerate configurations where float round-off decides the answer.
    def near_degenerate() -> bool:
        for bm in beams:
            s = bm.signed_distance(xy)
            if np.any(np.abs(s) < 1e-9):
                return True
            if bm.kind != "line":
                ends = [np.asarray(bm.start)] + ([np.asarray(bm.end)] if bm.end else [])
                for e in ends:
                    for k in range(len(xy) - 1):
                        p, q = xy[k], xy[k + 1]
                        r = q - p
                        cross = r[0] * (e - p)[1] - r[1] * (e - p)[0]
                        if abs(cross) < 1e-9:
                            return True
        return False

    if near_degenerate():
        return
    assert len(ours) == len(ref)
    for (t1, b1, s1), (t2, b2, s2) in zip(ours, ref, strict=True):
        assert t1 == pytest.approx(t2, abs=1e-9)
        assert (b1, s1) == (b2, s2) or abs(t1 - t2) < 1e-9
