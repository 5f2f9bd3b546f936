"""The problem objects check their fixed parts once, when built."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.switching import SwitchingProblem, TrackingProblem, linear_mode

from .test_cost import A1, A2, ZERO

MODES = [linear_mode(A1), linear_mode(A2)]


def test_a_switching_problem_stores_its_parts_converted() -> None:
    problem = SwitchingProblem(MODES, np.array([0, 1, 0]), [1, 1], 0, 1, ZERO)
    assert problem.sequence == (0, 1, 0)
    assert problem.x0.dtype == np.float64 and problem.x0.flags.c_contiguous
    assert isinstance(problem.t0, float) and isinstance(problem.tf, float)


@pytest.mark.parametrize(
    ("sequence", "x0", "t0", "tf", "match"),
    [
        ([], [1, 1], 0.0, 1.0, "at least one mode"),
        ([0, 2], [1, 1], 0.0, 1.0, "mode indices"),
        ([0, -1], [1, 1], 0.0, 1.0, "mode indices"),
        ([0, 1], [[1, 1]], 0.0, 1.0, "state vector"),
        ([0, 1], [1, 1], 1.0, 0.5, "horizon"),
    ],
)
def test_a_switching_problem_refuses_bad_parts(
    sequence: list[int], x0: list[float], t0: float, tf: float, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        SwitchingProblem(MODES, sequence, x0, t0, tf, ZERO)


def test_a_tracking_problem_gives_the_switching_problem_of_a_sequence() -> None:
    t = np.linspace(2.0, 5.0, 7)
    problem = TrackingProblem(MODES, [[0, 1], [1, 0]], t, np.zeros((7, 2)), [1, 1], ZERO)
    assert problem.landmarks.shape == (2, 2)
    assert (problem.t0, problem.tf) == (2.0, 5.0)
    sub = problem.switching([1, 0])
    assert sub.sequence == (1, 0) and (sub.t0, sub.tf) == (2.0, 5.0)
    assert np.array_equal(sub.x0, problem.x0)
    with pytest.raises(ValueError, match="x_d samples"):
        TrackingProblem(MODES, [[0, 1]], t, np.zeros((6, 2)), [1, 1], ZERO)
