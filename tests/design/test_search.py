"""The CMA-ES layout search: reproducible from its seed, meets the constraints, finds a known
optimum, and says so when no layout can."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from pipeline.design.layouts import Box, Layout, LayoutSpace, line_angle
from pipeline.design.search import SearchOptions, random_layouts, search_layout
from pipeline.errors import InputError

FLOOR = Box(-0.5, 0.5, -0.5, 0.5)
TARGET = np.array([[0.3, -0.1], [-0.2, 0.25]])  # the points the toy objective wants lines near


def toy(layouts: Sequence[Layout]) -> np.ndarray:
    """Distance of each target point to its nearest marking, summed (m; 0 at the optimum)."""
    out = []
    for lay in layouts:
        d = np.abs(TARGET @ lay.lines[:, :2].T + lay.lines[:, 2])  # (points, markings)
        out.append(float(d.min(axis=1).sum()))
    return np.array(out)


def test_the_search_finds_a_known_optimum_and_is_reproducible() -> None:
    space = LayoutSpace(2, "line", FLOOR)
    opts = SearchOptions(restarts=2, generations=40, seed=3)
    a = search_layout(space, toy, opts)
    b = search_layout(space, toy, opts)
    assert a.score < 1e-4
    np.testing.assert_array_equal(a.u, b.u)
    assert a.history.equals(b.history)
    assert a.evaluations == int(a.history["evaluations"].iloc[-1])
    assert (a.history["best_m"].diff().dropna() <= 0).all()  # best so far never worsens


def test_the_result_meets_the_constraints() -> None:
    box = Box(0.2, 0.4, -0.2, 0.0)  # around the first target point
    space = LayoutSpace(2, "line", FLOOR, keep_out=(box,), min_angle=math.radians(45))
    res = search_layout(space, toy, SearchOptions(restarts=2, generations=30, seed=1))
    assert space.violation(res.layout) == 0.0
    assert np.all(res.layout.depth_into(box) == 0.0)
    psi = np.arctan2(res.layout.direction[:, 1], res.layout.direction[:, 0])
    assert line_angle(psi[0], psi[1]) >= math.radians(45) - 1e-12


def test_a_given_start_is_a_candidate() -> None:
    space = LayoutSpace(2, "line", FLOOR)
    rng = np.random.default_rng(0)
    start = rng.random(space.dimension)
    res = search_layout(
        space, toy, SearchOptions(restarts=1, generations=1, seed=0), starts=[start]
    )
    assert res.score <= toy([space.decode(start)])[0]


def test_no_feasible_layout_is_a_one_line_error() -> None:
    everywhere = Box(-10.0, 10.0, -10.0, 10.0)  # every line crosses it
    space = LayoutSpace(1, "line", FLOOR, keep_out=(everywhere,))
    with pytest.raises(InputError, match="no layout"):
        search_layout(space, toy, SearchOptions(restarts=1, generations=3, seed=0))
    assert random_layouts(space, 2, np.random.default_rng(0)) == []


@pytest.mark.parametrize("field", ["restarts", "generations"])
def test_bad_options_are_errors(field: str) -> None:
    with pytest.raises(InputError):
        SearchOptions(**{field: 0})  # type: ignore[arg-type]


def test_a_chained_search_never_gets_worse_with_more_markings() -> None:
    """The design for K starts from the one for K - 1 plus a marking, and a marking can only
    help this objective (it takes the nearest marking), so the best score cannot grow with K."""
    from pipeline.design.plan import chained_search

    scores = []
    for k in (1, 2, 3):
        space = LayoutSpace(k, "line", FLOOR)
        res = chained_search(
            toy, space, SearchOptions(restarts=1, generations=4, seed=2), None, None
        )
        assert set(res.history["markings"]) == set(range(1, k + 1))
        scores.append(res.score)
    assert scores[0] >= scores[1] >= scores[2]
