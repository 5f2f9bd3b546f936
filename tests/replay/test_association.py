"""The crossing-rate association, segment runs and the extent update."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import truncnorm

from pipeline.estimation.odometry_filters import (
    extent_update,
    sensor_point,
    truncated_normal_moments,
)
from pipeline.replay.association import (
    ACCEPTED,
    CROSSING_RATE,
    NEAREST,
    associate,
    crossing_rate,
    segment_runs,
)
from pipeline.replay.groundmap import grid_from_cells


def test_crossing_rate_is_the_expected_normal_speed() -> None:
    normals = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    v = np.array([0.005, 0.0])  # moving along +x
    rate = crossing_rate(normals, v, True, 0.0004)
    # ahead: the whole speed; parallel: E max(0, N(0, σ²)) = σ/√(2π); behind: nothing
    assert rate == pytest.approx([1.0, 0.02 / np.sqrt(2 * np.pi), 0.0], abs=1e-12)
    assert crossing_rate(normals, v, False, 0.0004)[2] == pytest.approx(1.0)
    assert np.all(crossing_rate(normals, np.zeros(2), True, 0.0004) == 1.0)


def test_near_a_corner_the_rate_picks_the_line_ahead_not_the_one_alongside() -> None:
    # cells: (0,0) black, (1,0) white, (0,1) white, (1,1) white: boundaries x = 0.03 for
    # y < 0.03 (normal +x) and y = 0.03 for x < 0.03 (normal +y)
    g = grid_from_cells(np.array([[False, True], [True, True]]), 0.03)
    v = np.array([0.006, 0.0])  # the sensor runs along +x, just below y = 0.03
    p = np.array([0.026, 0.027])  # 4 mm short of x = 0.03 but 3 mm from y = 0.03
    cov = np.eye(2) * 0.003**2
    args = (p, cov, v, True, g.p0, g.p1, g.normal)
    near = associate(*args, gate=9.21, ambiguity=0.0, tolerance=0.1, rule=NEAREST)
    rate = associate(
        *args, gate=9.21, ambiguity=0.0, tolerance=0.1, rule=CROSSING_RATE, heading_var=0.03**2
    )
    assert near.status == rate.status == ACCEPTED
    assert g.p0[near.segment][1] == g.p1[near.segment][1] == pytest.approx(0.03)  # y = 0.03
    assert g.p0[rate.segment][0] == g.p1[rate.segment][0] == pytest.approx(0.03)  # x = 0.03


def test_segment_runs_join_contiguous_collinear_segments_with_one_normal() -> None:
    # column x = 0.03 between cells: black|white, black|white, white|black, black|white
    white = np.array([[False, False, True, False], [True, True, False, True]])
    g = grid_from_cells(white, 0.03)
    t, lo, hi = segment_runs(g.p0, g.p1, g.normal)
    vertical = np.nonzero(g.p0[:, 0] == g.p1[:, 0])[0]
    runs = sorted({(round(float(lo[i]), 9), round(float(hi[i]), 9)) for i in vertical})
    # tangent (−n_y, n_x): +y for normal +x, −y for normal −x
    assert runs == [(-0.09, -0.06), (0.0, 0.06), (0.09, 0.12)]
    assert np.allclose(np.abs(t[vertical]), [0.0, 1.0])


def test_truncated_normal_moments_match_scipy_including_far_tails() -> None:
    for a, b in [
        (-1.0, 1.0),
        (0.5, 3.0),
        (-12.0, -9.0),
        (9.0, 12.0),
        (-np.inf, 0.3),
        (2.0, np.inf),
    ]:
        m, v = truncated_normal_moments(a, b)
        em, ev = truncnorm.stats(a, b, moments="mv")
        assert m == pytest.approx(float(em), rel=1e-9, abs=1e-9)
        assert v == pytest.approx(float(ev), rel=1e-6, abs=1e-12)


def test_extent_update_pulls_a_crossing_point_back_onto_its_segment() -> None:
    s = np.array([0.5, 0.2, 0.0])
    P = np.diag([4e-6, 9e-6, 1e-8])
    off = (0.0, 0.0)
    tangent = np.array([0.0, 1.0])  # a vertical segment, y along it
    # the predicted sensor point (y = 0.2) lies 6 mm beyond the segment's end at 0.194
    new, Pn = extent_update(s, P, tangent, 0.17, 0.194, off, 1e-6)
    sd = np.sqrt(9e-6 + 1e-6)
    m, v = truncated_normal_moments((0.17 - 0.2) / sd, (0.194 - 0.2) / sd)
    gain = 9e-6 / (9e-6 + 1e-6)
    assert new[1] == pytest.approx(0.2 + gain * sd * m, abs=1e-12)
    assert Pn[1, 1] == pytest.approx(9e-6 * (1 - gain) + gain**2 * (9e-6 + 1e-6) * v, rel=1e-9)
    assert new[1] < 0.196 and new[0] == pytest.approx(0.5)  # along the segment only
    # well inside a long segment it changes nothing
    same, Ps = extent_update(s, P, tangent, 0.0, 0.4, off, 1e-6)
    assert np.array_equal(same, s) and np.array_equal(Ps, P)
    # an offset sensor: the heading moves too, and the sensor point comes back
    s2 = np.array([0.5, 0.2, 0.3])
    P2 = np.diag([4e-6, 9e-6, 1e-3])
    p_before, _ = sensor_point(s2, (0.072, 0.011))
    s3, _ = extent_update(s2, P2, tangent, 0.0, float(p_before[1]) - 0.008, (0.072, 0.011), 1e-6)
    p_after, _ = sensor_point(s3, (0.072, 0.011))
    assert p_after[1] < p_before[1] - 0.004 and s3[2] != s2[2]
