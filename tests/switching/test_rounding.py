"""Sum-up rounding: its integrated error stays below one grid step, integral weights are
returned as they are, and coarsening keeps the integrals."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.switching.rounding import coarsen, sum_up_rounding, tracking_rounding

from .test_cost import fishing_modes


@settings(deadline=None, max_examples=50)
@given(raw=st.lists(st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3), min_size=1, max_size=40))
def test_sum_up_rounding_stays_within_one_step(raw: list[list[float]]) -> None:
    w = np.array(raw) + 1e-3
    w /= w.sum(axis=1, keepdims=True)
    grid = np.linspace(0.0, 2.0, w.shape[0] + 1)
    seq, dur = sum_up_rounding(w, grid)
    assert dur.sum() == pytest.approx(2.0)
    assert all(a != b for a, b in itertools.pairwise(seq))  # merged
    # the rounded control, interval by interval, against the relaxed one
    ends = np.cumsum(dur)
    mid = 0.5 * (grid[:-1] + grid[1:])
    chosen = np.array(seq)[np.searchsorted(ends, mid)]
    dt = np.diff(grid)
    onehot = np.eye(3)[chosen]
    gap = np.cumsum((w - onehot) * dt[:, None], axis=0)
    assert np.abs(gap).max() <= (3 - 1) * dt.max() + 1e-9  # Sager's bound, (m − 1)·Δt


def test_integral_weights_round_to_themselves() -> None:
    w = np.eye(2)[[0, 0, 1, 1, 1, 0]]
    seq, dur = sum_up_rounding(w, np.arange(7.0))
    assert seq == [0, 1, 0]
    assert dur.tolist() == [2.0, 3.0, 1.0]


def test_constant_fractions_alternate_in_proportion() -> None:
    w = np.tile([0.25, 0.75], (8, 1))
    seq, dur = sum_up_rounding(w, np.linspace(0.0, 8.0, 9))
    time_in = {m: sum(d for s, d in zip(seq, dur, strict=True) if s == m) for m in (0, 1)}
    assert time_in == {0: 2.0, 1: 6.0}


def test_coarsening_keeps_the_integrals() -> None:
    rng = np.random.default_rng(np.random.SeedSequence(5))
    w = rng.dirichlet(np.ones(3), size=10)
    grid = np.linspace(0.0, 5.0, 11)
    cw, cg = coarsen(w, grid, 3)
    assert cg.tolist() == [0.0, 1.5, 3.0, 4.5, 5.0]
    assert np.allclose((cw * np.diff(cg)[:, None]).sum(0), (w * 0.5).sum(0))
    assert np.allclose(cw.sum(1), 1.0)
    with pytest.raises(ValueError, match="weights"):
        sum_up_rounding(w, grid[:-1])


def test_tracking_rounding_recovers_the_schedule_a_trajectory_came_from() -> None:
    modes = fishing_modes()
    grid = np.linspace(0.0, 3.0, 13)
    chosen = [0, 0, 0, 1, 1, 1, 1, 0, 0, 1, 1, 1]
    states = [np.array([0.5, 0.7])]
    for k, i in enumerate(chosen):
        y, h = states[-1].copy(), (grid[k + 1] - grid[k]) / 8
        for _ in range(8):
            k1 = modes[i].f(y)
            k2 = modes[i].f(y + h / 2 * k1)
            k3 = modes[i].f(y + h / 2 * k2)
            k4 = modes[i].f(y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        states.append(y)
    seq, dur = tracking_rounding(modes, states[0], np.array(states), grid, np.ones(2))
    assert seq == [0, 1, 0, 1]
    assert dur == pytest.approx([0.75, 1.0, 0.5, 0.75])
    with pytest.raises(ValueError, match="states"):
        tracking_rounding(modes, states[0], np.array(states)[:-1], grid, np.ones(2))
