"""Compass fix: eq. (2)-(3), least squares for k > 2, refusal of parallel beams."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.estimation import eq3_fix, fix_with_compass, intercept_offsets


def crossing_data(rng: np.random.Generator, k: int, p: np.ndarray):
    """k random lines through random crossing points q_i; displacements p − q_i."""
    q = rng.uniform(-2, 2, (k, 2))
    ang = rng.uniform(0, np.pi, k)
    n = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    lines = np.column_stack([n * 3.0, -(n * q).sum(axis=1) * 3.0])  # un-normalized on purpose
    return lines, p - q


def test_eq2_offset_vanishes_at_the_crossing() -> None:
    assert intercept_offsets([[1.0, 2.0, 3.0]], [[0.0, 0.0]])[0] == 0.0
    assert intercept_offsets([[1.0, 2.0, 3.0]], [[1.0, 1.0]])[0] == -3.0


def test_two_crossings_give_eq3_exactly() -> None:
    rng = np.random.default_rng(0)
    for _ in range(100):
        p = rng.uniform(-1, 1, 2)
        lines, disp = crossing_data(rng, 2, p)
        disp[1] = 0.0  # second crossing happening now, as in Corollary 1
        lines[1, 2] = -(lines[1, :2] @ p)
        fix = fix_with_compass(lines, disp)
        d1 = intercept_offsets(lines[:1], disp[:1])[0]
        assert fix == pytest.approx(eq3_fix(lines[0], lines[1], d1), abs=1e-12)
        assert fix == pytest.approx(p, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(2, 8))
def test_exact_data_give_the_true_position(seed: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-1, 1, 2)
    lines, disp = crossing_data(rng, k, p)
    try:
        fix = fix_with_compass(lines, disp)
    except ValueError as exc:  # random lines may be near parallel: that is the refusal
        assert "condition number" in str(exc)
        return
    assert fix == pytest.approx(p, abs=1e-6)


def test_noisy_least_squares_is_sensible() -> None:
    rng = np.random.default_rng(5)
    errs = []
    for _ in range(200):
        p = rng.uniform(-1, 1, 2)
        lines, disp = crossing_data(rng, 8, p)
        disp = disp + rng.normal(0, 0.01, disp.shape)  # 1 cm odometry noise
        errs.append(np.linalg.norm(fix_with_compass(lines, disp) - p))
    # each line constrains to ~1 cm; eight random lines: well under 1 cm typically
    assert np.median(errs) < 0.01
    assert np.max(errs) < 0.1


def test_parallel_and_near_parallel_beams_are_refused() -> None:
    lines = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, -1.0]])
    with pytest.raises(ValueError, match="condition number inf"):
        fix_with_compass(lines, np.zeros((2, 2)))
    eps = 1e-9
    lines = np.array([[1.0, 0.0, 0.0], [np.cos(eps), np.sin(eps), -1.0]])
    with pytest.raises(ValueError, match=r"near-parallel beams: condition number 2e\+09"):
        fix_with_compass(lines, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="at least two"):
        fix_with_compass(lines[:1], np.zeros((1, 2)))


def test_three_beams_through_one_point_and_a_crossing_at_the_intersection() -> None:
    # three lines through the origin, crossed at the origin itself: zero displacement
    lines = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    assert fix_with_compass(lines, np.zeros((3, 2))) == pytest.approx([0.0, 0.0], abs=1e-15)
    disp = np.array([[0.3, 0.4]] * 3)  # and then moved on together
    assert fix_with_compass(lines, disp) == pytest.approx([0.3, 0.4], abs=1e-12)
