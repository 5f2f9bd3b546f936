"""The layout objective: closed form against the stepwise recursion through the engines'
sensing, crossings against the engines' detections, and what more markings do."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.design.crossings import start_sensors
from pipeline.design.layouts import Box, Layout, LayoutSpace
from pipeline.design.nominal import NominalPath, nominal_path
from pipeline.design.objective import LayoutObjective, expected_covariance_stepwise
from pipeline.design.search import encode_lines
from pipeline.sim.epuck.batched import run_epuck
from pipeline.sim.epuck.config import EpuckConfig

from .conftest import scenario_layout

FLOOR = Box(-0.35, 0.35, -0.35, 0.35)
CONDITIONS = ("beam-updates", "self-calibrating")


def some_layouts(cfg: EpuckConfig) -> list[Layout]:
    rng = np.random.default_rng(5)
    lines = LayoutSpace(3, "line", FLOOR)
    segments = LayoutSpace(2, "segment", FLOOR, max_length=0.25)
    return (
        [scenario_layout(cfg)]
        + [lines.decode(rng.random(lines.dimension)) for _ in range(5)]
        + [segments.decode(rng.random(segments.dimension)) for _ in range(3)]
    )


@pytest.mark.parametrize("condition", CONDITIONS)
def test_closed_form_equals_the_stepwise_recursion(
    short_run: tuple[EpuckConfig, NominalPath], condition: str
) -> None:
    cfg, path = short_run
    layouts = some_layouts(cfg)
    step = expected_covariance_stepwise(cfg, path, layouts, condition)
    fast = LayoutObjective(cfg, path, condition).evaluate_many(layouts)
    assert step.updates.max() > 0  # some layouts are crossed
    assert [s.updates for s in fast] == step.updates.tolist()
    assert [s.grazing for s in fast] == step.grazing.tolist()
    np.testing.assert_allclose([s.score for s in fast], step.score, rtol=1e-9)


def test_grazing_crossings_of_the_pose_only_filter(
    short_run: tuple[EpuckConfig, NominalPath],
) -> None:
    """With a large heading random walk (q_θ = 0.3 rad²/m) the pose-only filter's heading
    variance is large enough that some crossing's side is unknown to it: the objective counts
    it as grazing (the weak update of variance R + w²/4) exactly as the stepwise recursion does,
    and a grazing crossing is the filter's own: the self-calibrating filter, whose heading
    variance stays small, has none on the same layouts."""
    import dataclasses

    cfg, _ = short_run
    loose = dataclasses.replace(cfg, filter_heading_variance=0.3)
    path = nominal_path(loose)
    layouts = some_layouts(loose)
    step = expected_covariance_stepwise(loose, path, layouts, "beam-updates")
    fast = LayoutObjective(loose, path, "beam-updates").evaluate_many(layouts)
    assert step.grazing.sum() > 0
    assert [s.grazing for s in fast] == step.grazing.tolist()
    np.testing.assert_allclose([s.score for s in fast], step.score, rtol=1e-9)
    calib = LayoutObjective(loose, path, "self-calibrating").evaluate_many(layouts)
    assert sum(s.grazing for s in calib) == 0


def test_batched_scores_equal_one_by_one(short_run: tuple[EpuckConfig, NominalPath]) -> None:
    cfg, path = short_run
    obj = LayoutObjective(cfg, path, "self-calibrating")
    layouts = some_layouts(cfg)
    one = [obj.evaluate(lay).score for lay in layouts]
    np.testing.assert_allclose(obj.scores(layouts), one, rtol=1e-12)


def test_crossings_are_the_engines_detections(short_run: tuple[EpuckConfig, NominalPath]) -> None:
    """The numpy implementation on a noise-free robot (exact start, nominal wheels, no misses, no
    entry spread) detects the scenario's markings at the same steps as the objective."""
    cfg, path = short_run
    import dataclasses

    quiet = dataclasses.replace(
        cfg,
        wheel_variance=0.0,
        population=False,
        left_scale=1.0,
        right_scale=1.0,
        axle_scale=1.0,
        init_position_sigma=0.0,
        init_heading_sigma=0.0,
        sensor_sigma=0.0,
    )
    run = run_epuck(quiet, [np.random.SeedSequence(1)], "odometry-only", record=(0,))
    np.testing.assert_allclose(run.recorded[0]["truth"], path.pose, atol=1e-12)
    obj = LayoutObjective(quiet, path, "beam-updates")
    cr = obj.crossings(scenario_layout(quiet))
    events = [
        (round(e["time"] / quiet.dt), e["marking"], e["sensor"]) for e in run.recorded[0]["events"]
    ]
    assert len(events) > 3
    mine = zip(cr.step.tolist(), cr.marking.tolist(), cr.sensor.tolist(), strict=True)
    assert sorted(events) == sorted(mine)


def test_no_crossing_leaves_the_prediction_alone(
    short_run: tuple[EpuckConfig, NominalPath],
) -> None:
    """A layout the path never crosses scores as dead reckoning with the filter's noise."""
    cfg, path = short_run
    far = LayoutSpace(1, "segment", Box(0.9, 1.0, 0.9, 1.0), max_length=0.05).decode(
        np.array([0.5, 0.5, 0.5])
    )
    obj = LayoutObjective(cfg, path, "beam-updates")
    res = obj.evaluate(far)
    assert res.updates == 0
    dead = expected_covariance_stepwise(cfg, path, [far], "beam-updates")
    assert res.score == pytest.approx(float(dead.score[0]), rel=1e-9)
    assert res.score > obj.evaluate(scenario_layout(cfg)).score


@pytest.mark.parametrize("condition", CONDITIONS)
def test_another_marking_never_hurts(
    short_run: tuple[EpuckConfig, NominalPath], condition: str
) -> None:
    """Adding a marking adds updates: the covariance, and so the score, cannot grow."""
    cfg, path = short_run
    obj = LayoutObjective(cfg, path, condition)
    rng = np.random.default_rng(11)
    space = LayoutSpace(3, "line", FLOOR)
    for _ in range(8):
        lay = space.decode(rng.random(space.dimension))
        fewer = Layout("line", lay.lines[:2], lay.start[:2], lay.direction[:2], lay.length[:2])
        assert obj.evaluate(lay).score <= obj.evaluate(fewer).score * (1 + 1e-12)


def test_the_ratios_need_crossings(short_run: tuple[EpuckConfig, NominalPath]) -> None:
    """For the self-calibrating filter, one marking leaves the pose worse off than three in
    several directions (its ratios stay unobservable, feeding the pose's uncertainty)."""
    cfg, path = short_run
    obj = LayoutObjective(cfg, path, "self-calibrating")
    own = scenario_layout(cfg)
    one = Layout("line", own.lines[:1], own.start[:1], own.direction[:1], own.length[:1])
    assert obj.evaluate(own).score < obj.evaluate(one).score


def test_a_filter_without_updates_is_refused(short_run: tuple[EpuckConfig, NominalPath]) -> None:
    cfg, path = short_run
    with pytest.raises(ValueError, match="does not use detections"):
        LayoutObjective(cfg, path, "odometry-only")


def test_a_marking_under_a_start_sensor_is_detected_at_once_and_is_infeasible(
    short_run: tuple[EpuckConfig, NominalPath],
) -> None:
    """A line through a ground sensor's start position is detected at the first sensed
    boundary with the sensor inside it (no entry at its edge): the design's layout space, clear
    of the start sensors by half the width, refuses it, and accepts it moved off by the
    detection reach, when its first detection is a later entry."""
    cfg, path = short_run
    sensors = start_sensors(path.pose, cfg.params.sensor_offsets())
    half, reach = 0.5 * cfg.width, cfg.entry_reach()
    space = LayoutSpace(1, "line", FLOOR, clear_of=sensors, clearance=half)
    theta = float(path.pose[0, 2])
    n = np.array([-np.sin(theta + 1.0), np.cos(theta + 1.0)])  # 1 rad off the heading
    obj = LayoutObjective(cfg, path, "self-calibrating")
    on = np.array([[n[0], n[1], -float(n @ np.array(sensors[1]))]])
    lay = space.decode(encode_lines(space, on))  # type: ignore[arg-type]
    assert lay.distance(np.array(sensors)).min() == pytest.approx(0.0, abs=1e-12)
    assert obj.crossings(lay).step[0] == 1
    assert space.violation(lay) == pytest.approx(half)
    off = on - np.array([[0.0, 0.0, reach + 0.005]])
    moved = space.decode(encode_lines(space, off))  # type: ignore[arg-type]
    assert space.violation(moved) == 0.0
    assert obj.crossings(moved).step[0] > 1
