"""The pose-only filter's error-covariance objective: closed form against the stepwise
recursion, equal to the filter's own covariance when its model is the world's, the Joseph
update with the filter's gain against the batched Kalman update, and which filters it scores."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.design.error import (
    ErrorObjective,
    error_update,
    expected_error_stepwise,
    filter_gain,
    misspecified,
)
from pipeline.design.nominal import NominalPath, nominal_path
from pipeline.design.objective import LayoutObjective
from pipeline.design.plan import layout_objective
from pipeline.estimation.batched import kalman_update
from pipeline.sim.epuck.config import EpuckConfig

from .test_objective import some_layouts


def _time_mean(tr: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.sqrt(np.trapezoid(tr, t, axis=1) / (t[-1] - t[0]))


def test_closed_form_equals_the_stepwise_recursion(
    short_run: tuple[EpuckConfig, NominalPath],
) -> None:
    cfg, path = short_run
    layouts = some_layouts(cfg)
    series = expected_error_stepwise(cfg, path, layouts, "beam-updates")
    err, bel = series.error_trace, series.belief_trace
    assert np.all(series.error_heading > 0)
    fast = ErrorObjective(cfg, path, "beam-updates").evaluate_many(layouts)
    assert max(s.updates for s in fast) > 0
    np.testing.assert_allclose([s.score for s in fast], _time_mean(err, path.t), rtol=1e-9)
    # the filter's covariance beside it is the pose-only objective's own
    belief = LayoutObjective(cfg, path, "beam-updates").scores(layouts)
    np.testing.assert_allclose(belief, _time_mean(bel, path.t), rtol=1e-9)


def test_a_filter_whose_model_is_the_worlds_has_its_covariance_as_error(
    short_run: tuple[EpuckConfig, NominalPath],
) -> None:
    """With no ratio errors (prior σ 0) and the pose-only filter assuming the world's random
    wheel error and no heading random walk, its gain is the optimal one: the error covariance
    (G.6)-(G.7) is the filter's covariance (G.1) on every layout."""
    cfg, _ = short_run
    exact = dataclasses.replace(
        cfg,
        wheel_scale_sigma=0.0,
        axle_scale_sigma=0.0,
        filter_heading_variance=0.0,
        filter_wheel_variance=cfg.calibrating_wheel_variance,
    )
    path = nominal_path(exact)
    layouts = some_layouts(exact)
    error = ErrorObjective(exact, path, "beam-updates").scores(layouts)
    belief = LayoutObjective(exact, path, "beam-updates").scores(layouts)
    np.testing.assert_allclose(error, belief, rtol=1e-9)


def test_the_ratio_errors_make_the_error_exceed_the_belief_of_a_crossed_layout(
    short_run: tuple[EpuckConfig, NominalPath],
) -> None:
    """On fig6's own layout the ratio errors the filter does not model leave an error
    covariance other than its belief, and with zero ratio spread and the filter's tuning it
    is smaller than the belief (the tuned heading walk is conservative for the random error
    alone)."""
    cfg, path = short_run
    lay = some_layouts(cfg)[:1]
    error = ErrorObjective(cfg, path, "beam-updates").scores(lay)[0]
    belief = LayoutObjective(cfg, path, "beam-updates").scores(lay)[0]
    nominal = dataclasses.replace(cfg, wheel_scale_sigma=0.0, axle_scale_sigma=0.0)
    quiet = ErrorObjective(nominal, nominal_path(nominal), "beam-updates").scores(lay)[0]
    assert abs(error - belief) > 0.05 * belief
    assert quiet < belief
    assert quiet < error


def test_the_update_with_the_optimal_gain_is_the_kalman_update() -> None:
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 3, 3))
    P = A @ A.transpose(0, 2, 1) + 0.1 * np.eye(3)
    H = rng.normal(size=(4, 3))
    R = rng.uniform(0.1, 1.0, size=4)
    ref = kalman_update(np.zeros((4, 3)), P, np.zeros(4), np.zeros(4), H, R).covariance
    np.testing.assert_allclose(error_update(P, filter_gain(P, H, R), H, R), ref, atol=1e-12)


def test_the_update_leaves_the_ratios_and_scales_their_correlation() -> None:
    """The crossing measures the pose: the ratio block is unchanged and the cross block is
    ``(I − K H) C_er``."""
    rng = np.random.default_rng(4)
    A = rng.normal(size=(2, 6, 6))
    C = A @ A.transpose(0, 2, 1)
    K, H, R = rng.normal(size=(2, 3)), rng.normal(size=(2, 3)), np.array([0.2, 0.5])
    out = error_update(C, K, H, R)
    np.testing.assert_allclose(out[:, 3:, 3:], C[:, 3:, 3:], atol=1e-12)
    IKH = np.eye(3)[None] - K[:, :, None] * H[:, None, :]
    np.testing.assert_allclose(out[:, :3, 3:], IKH @ C[:, :3, 3:], atol=1e-12)


@pytest.mark.parametrize(
    ("condition", "expected"),
    [("beam-updates", True), ("self-calibrating", False), ("odometry-only", False)],
)
def test_which_filters_are_scored_by_their_error(
    short_run: tuple[EpuckConfig, NominalPath], condition: str, expected: bool
) -> None:
    assert misspecified(condition) is expected
    if condition == "odometry-only":
        with pytest.raises(ValueError, match="does not use detections"):
            layout_objective(*short_run, condition)
        return
    obj = layout_objective(*short_run, condition)
    assert isinstance(obj, ErrorObjective) is expected


def test_the_design_series_of_a_pose_only_filter_is_its_error(
    short_run: tuple[EpuckConfig, NominalPath],
) -> None:
    """The design's σ series shows each filter's objective: the error's σ for the pose-only
    filter beside its belief, the covariance's for the self-calibrating filter (both columns)."""
    from pipeline.design.plan import _series

    cfg, path = short_run
    lays = [("a", some_layouts(cfg)[0]), ("b", some_layouts(cfg)[1])]
    pose = _series(cfg, path, "beam-updates", lays)
    es = expected_error_stepwise(cfg, path, [lay for _, lay in lays], "beam-updates")
    got = pose[pose["layout"] == "b"]
    np.testing.assert_allclose(got["position_sigma_m"], np.sqrt(es.error_trace[1][::10]))
    np.testing.assert_allclose(got["belief_sigma_m"], np.sqrt(es.belief_trace[1][::10]))
    assert np.any(np.abs(got["position_sigma_m"] - got["belief_sigma_m"]) > 1e-4)
    cal = _series(cfg, path, "self-calibrating", lays)
    np.testing.assert_array_equal(cal["position_sigma_m"], cal["belief_sigma_m"])
