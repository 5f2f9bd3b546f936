"""The pose-only filters' process noise: the heading random walk per metre of eq. (C.7b) in
every form of the filter (numpy batched, compiled kernel, filterpy, replay), and its
independence of the simulation step."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.estimation.batched import EstimatorModel
from pipeline.estimation.filter_definition import SingleRun
from pipeline.estimation.kernel_formulas import wheel_noise_entries
from pipeline.estimation.pose_filters import POSE_FILTER, BeamEKF, FilterpyPoseFilter
from pipeline.sim.epuck.batched import run_epuck
from pipeline.sim.epuck.compiled import run_epuck_compiled
from pipeline.sim.epuck.filterpy_form import run_filterpy_form

from ..sim.epuck.test_batched import assert_agrees, loop_config
from ..sim.epuck.test_compiled import assert_same_run

L = 0.053
QF, QH = 4.0e-6, 2.5e-3

travel = st.floats(-0.004, 0.004, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(travel, travel)
def test_the_heading_term_adds_its_variance_per_metre_to_the_turn(dl: float, dr: float) -> None:
    """Eq. (C.7b): ``Var Δθ`` grows by ``q_θ (|d_l| + |d_r|)/2`` and nothing else changes."""
    base = wheel_noise_entries(dl, dr, L, QF)
    more = wheel_noise_entries(dl, dr, L, QF, QH)
    assert more[0] == base[0] and more[1] == base[1]
    assert more[2] - base[2] == pytest.approx(QH * 0.5 * (abs(dl) + abs(dr)), rel=1e-9, abs=1e-18)
    assert wheel_noise_entries(dl, dr, L, QF, 0.0) == base


def test_the_batched_single_run_and_replay_forms_predict_alike() -> None:
    """One prediction step of the batched filter, the filterpy form and the replay form (the
    definition on one recorded run, :class:`SingleRun`) from the same pose and covariance."""
    model = EstimatorModel(axle_length=L, wheel_variance=QF, heading_variance=QH)
    pose = np.array([0.1, -0.2, 0.7])
    P0 = np.diag([1e-5, 2e-5, 3e-4])
    batched = BeamEKF(model, pose[None], P0)
    single = FilterpyPoseFilter(model, pose, P0)
    dl, dr = 0.0013, 0.0019
    batched.predict(np.array([dl]), np.array([dr]))
    single.predict(dl, dr)
    replayed = SingleRun(POSE_FILTER, model, pose, P0)
    replayed.predict(dl, dr, 0.032)
    s, P = replayed.x, replayed.P
    assert np.allclose(batched.pose[0], single.pose, atol=1e-15)
    assert np.allclose(batched.covariance[0], single.pose_covariance, rtol=1e-12, atol=1e-18)
    assert np.allclose(batched.pose[0], s, atol=1e-15)
    assert np.allclose(batched.covariance[0], P, rtol=1e-12, atol=1e-18)
    without = BeamEKF(dataclasses.replace(model, heading_variance=0.0), pose[None], P0)
    without.predict(np.array([dl]), np.array([dr]))
    assert batched.covariance[0, 2, 2] > without.covariance[0, 2, 2]


@pytest.mark.parametrize("condition", ["odometry-only", "beam-updates"])
def test_the_engines_agree_with_a_heading_random_walk(condition: str) -> None:
    """Whole runs with ``q_θ > 0``: the numpy engine against the filterpy engine and the
    compiled engine (the agreement tests of the engines, with the new term on)."""
    cfg = loop_config(steps=900, filter_heading_variance=QH)
    seeds = np.random.SeedSequence(5).spawn(3)
    batch = run_epuck(cfg, seeds, condition, record=(0, 1, 2))
    for i, s in enumerate(seeds):
        assert_agrees(batch, i, run_filterpy_form(cfg, s, condition))
    assert_same_run(batch, run_epuck_compiled(cfg, seeds, condition, (0, 1, 2)))
    plain = run_epuck(dataclasses.replace(cfg, filter_heading_variance=0.0), seeds, condition)
    assert not np.allclose(plain.nees, batch.nees)


def test_covariance_growth_per_metre_is_independent_of_dt() -> None:
    """Dead reckoning along one commanded path (a circle of 0.15 m at 0.05 m/s for 9.98 s) in
    steps of 32 ms and of 16 ms: the same covariance after the same distance, to rounding
    (both terms of Σ, eqs. (C.7)-(C.7b), are per distance; the prediction (C.8) of a straight
    or constant-curvature path is additive in them)."""
    model = EstimatorModel(axle_length=L, wheel_variance=QF, heading_variance=QH)
    v, w = 0.05, 0.05 / 0.15
    T = 312 * 0.032  # s, a whole number of both steps
    out = []
    for dt in (0.032, 0.016):
        n = round(T / dt)
        f = BeamEKF(model, np.zeros((1, 3)), np.zeros((3, 3)))
        dl = np.array([(v - 0.5 * L * w) * dt])
        dr = np.array([(v + 0.5 * L * w) * dt])
        for _ in range(n):
            f.predict(dl, dr)
        out.append(f.covariance[0])
    assert out[0][2, 2] == pytest.approx(out[1][2, 2], rel=1e-9)
    # position entries differ only by the midpoint rule's O(dt²) discretization
    assert np.allclose(out[0], out[1], rtol=2e-3, atol=0.0)
    # and the heading variance is the two terms' per-metre rates times the distance
    D = v * T
    wheel = QF * 2.0 * D / L**2  # both wheels, Σ|d| ≈ 2 D on this gentle arc
    assert out[0][2, 2] == pytest.approx(wheel + QH * D, rel=0.02)
