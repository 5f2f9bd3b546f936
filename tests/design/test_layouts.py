"""Layouts on the unit cube: decoding, constraints and impossible requests."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipeline.design.layouts import Box, LayoutSpace, line_angle
from pipeline.design.search import encode_lines
from pipeline.errors import InputError

FLOOR = Box(-0.4, 0.6, -0.3, 0.5)
unit = st.lists(st.floats(0.0, 1.0), min_size=12, max_size=12)


@given(unit)
def test_decoded_lines_are_unit_normals_crossing_the_floor(u: list[float]) -> None:
    space = LayoutSpace(4, "line", FLOOR)
    lay = space.decode(np.array(u[: space.dimension]))
    assert np.allclose(np.hypot(lay.lines[:, 0], lay.lines[:, 1]), 1.0)
    corners = np.array(
        [
            [FLOOR.x_min, FLOOR.y_min],
            [FLOOR.x_min, FLOOR.y_max],
            [FLOOR.x_max, FLOOR.y_min],
            [FLOOR.x_max, FLOOR.y_max],
        ]
    )
    for a, b, c in lay.lines:  # the floor's corners are not all on one side of the line
        side = corners @ np.array([a, b]) + c
        assert side.min() <= 1e-12 and side.max() >= -1e-12


@given(unit)
def test_decoded_segments_lie_on_the_floor_within_the_length(u: list[float]) -> None:
    space = LayoutSpace(4, "segment", FLOOR, max_length=0.3)
    lay = space.decode(np.array(u))
    ends = np.concatenate([lay.start, lay.start + lay.length[:, None] * lay.direction])
    assert np.all(lay.length <= 0.3 + 1e-12)
    assert np.all(ends[:, 0] >= FLOOR.x_min - 1e-12) and np.all(ends[:, 0] <= FLOOR.x_max + 1e-12)
    assert np.all(ends[:, 1] >= FLOOR.y_min - 1e-12) and np.all(ends[:, 1] <= FLOOR.y_max + 1e-12)
    for (a, b, c), p in zip(lay.lines, lay.start, strict=True):  # the start is on the line
        assert abs(a * p[0] + b * p[1] + c) < 1e-12


@given(unit)
def test_encoding_the_decoded_lines_gives_them_back(u: list[float]) -> None:
    space = LayoutSpace(3, "line", FLOOR)
    lay = space.decode(np.array(u[:6]))
    again = space.decode(encode_lines(space, lay.lines))  # type: ignore[arg-type]
    # the same lines (a line and its reverse are one marking)
    for l1, l2 in zip(lay.lines, again.lines, strict=True):
        assert np.allclose(l1, l2, atol=1e-9) or np.allclose(l1, -l2, atol=1e-9)


def test_allowed_directions_are_the_only_ones_used() -> None:
    space = LayoutSpace(3, "line", FLOOR, directions=(0.0, math.pi / 2))
    rng = np.random.default_rng(1)
    for _ in range(50):
        lay = space.decode(rng.random(space.dimension))
        psi = np.mod(np.arctan2(lay.direction[:, 1], lay.direction[:, 0]), math.pi)
        assert np.all(
            np.isclose(psi, 0.0, atol=1e-9)
            | np.isclose(psi, math.pi / 2)
            | np.isclose(psi, math.pi, atol=1e-9)
        )


def test_violation_measures_keep_out_depth_and_angle_shortfall() -> None:
    box = Box(-0.1, 0.1, -0.1, 0.1)
    space = LayoutSpace(2, "line", FLOOR, keep_out=(box,), min_angle=math.radians(30))
    # two lines through the box's centre, 10° apart: depth 0.1 each, 20° short
    lines = np.array(
        [[0.0, 1.0, 0.0], [-math.sin(math.radians(10)), math.cos(math.radians(10)), 0.0]]
    )
    lay = space.decode(encode_lines(space, lines))  # type: ignore[arg-type]
    depth = lay.depth_into(box)
    assert depth == pytest.approx(
        [0.1, 0.1 * (math.cos(math.radians(10)) + math.sin(math.radians(10)))]
    )
    assert space.violation(lay) == pytest.approx(depth.sum() + math.radians(20))
    far = space.decode(encode_lines(space, np.array([[0.0, 1.0, -0.3], [1.0, 0.0, -0.4]])))  # type: ignore[arg-type]
    assert space.violation(far) == 0.0


def test_line_angle_is_the_acute_angle_between_lines() -> None:
    assert line_angle(np.array(0.0), np.array(math.pi)) == pytest.approx(0.0)
    assert line_angle(np.array(0.1), np.array(math.pi - 0.1)) == pytest.approx(0.2)
    assert line_angle(np.array(0.0), np.array(math.pi / 2)) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"markings": 0}, "--markings"),
        ({"kind": "ray"}, "--kind"),
        ({"floor": Box(0.0, 0.0, 0.0, 1.0)}, "--floor"),
        ({"kind": "segment"}, "--max-length"),
        ({"min_angle": math.radians(70)}, "--min-angle"),
        ({"directions": (0.0, 0.1), "min_angle": math.radians(30)}, "--directions"),
    ],
)
def test_impossible_requests_are_one_line_errors(kwargs: dict[str, object], field: str) -> None:
    args: dict[str, object] = {"markings": 3, "kind": "line", "floor": FLOOR} | kwargs
    with pytest.raises(InputError) as err:
        LayoutSpace(**args)  # type: ignore[arg-type]
    assert err.value.field == field and "\n" not in str(err.value)


def test_clear_points_keep_every_marking_at_the_clearance() -> None:
    points = ((0.0, 0.0), (0.2, 0.0))
    space = LayoutSpace(2, "line", FLOOR, clear_of=points, clearance=0.02)
    # y = 0.005 passes 5 mm from both points, x = 0.1 is 0.1 m from both
    lay = space.decode(encode_lines(space, np.array([[0.0, 1.0, -0.005], [1.0, 0.0, -0.1]])))  # type: ignore[arg-type]
    assert lay.distance(np.array(points)) == pytest.approx(np.array([[0.005, 0.005], [0.1, 0.1]]))
    assert space.violation(lay) == pytest.approx(0.015)
    clear = space.decode(encode_lines(space, np.array([[0.0, 1.0, -0.03], [1.0, 0.0, -0.1]])))  # type: ignore[arg-type]
    assert space.violation(clear) == 0.0
    # without a clearance the points constrain nothing
    assert LayoutSpace(2, "line", FLOOR, clear_of=points).violation(lay) == 0.0


def test_a_segment_is_as_far_from_a_point_as_its_nearest_point() -> None:
    space = LayoutSpace(1, "segment", FLOOR, max_length=0.2)
    lay = space.decode(np.array([0.5, 0.5, 0.0]))  # along x, centred on the floor's centre
    c = FLOOR.centre
    pts = c + np.array([[0.0, 0.03], [0.1 + 0.04, 0.03], [-0.1 - 0.05, 0.0]])
    assert lay.distance(pts)[0] == pytest.approx([0.03, 0.05, 0.05])
