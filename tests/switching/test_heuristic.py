"""The sec. IV-C heuristic: tangent pairs, the initial sequence, and the refinement loop."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pipeline.control import ChaseParameters, chase_modes
from pipeline.switching import QuadraticTracking, TrackingProblem
from pipeline.switching.heuristic import HeuristicOptions, run_heuristic
from pipeline.switching.sequences import merge_identical
from pipeline.switching.tangent import initial_schedule, pair_segments, tangent_pair
from pipeline.switching.windowed import run_windowed_heuristic
from pipeline.trajectories import LineTrajectory, SampledTrajectory, desired_function

LANDMARKS = np.array([[-0.5, 3.0], [0.5, 3.0]])


def line(duration: float) -> SampledTrajectory:
    desired = LineTrajectory((0.0, 0.0), np.pi / 2, 0.1)
    t = np.linspace(0.0, duration, int(duration / 0.02) + 1)
    return SampledTrajectory(t, desired.sample(t))


def test_tangent_pair_brackets_the_ray() -> None:
    lms = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 0.0]])
    state = np.array([[0.0, 0.0, 0.0, 0.0, 0.0]])  # at the origin facing +x
    assert tangent_pair(lms, state).tolist() == [[0, 1]]  # ccw first, then clockwise
    state[0, 2] = np.pi  # facing −x: landmark 2 is dead ahead, so it is the ccw neighbour
    left, right = tangent_pair(lms, state)[0]
    assert left == 2 and right == 0  # clockwise from −x, (1, 1) at 45° comes before (1, −1)


def test_initial_schedule_has_four_switches_per_segment() -> None:
    desired = line(10.0)
    segs = pair_segments(LANDMARKS, desired.t, desired.x, min_segment=1.0)
    assert len(segs) == 1 and segs[0][2] == (0, 1)
    seq, dur = initial_schedule(
        LANDMARKS, desired.t, desired.x, switches_per_segment=4, min_segment=1.0
    )
    assert len(seq) == 5 and len(set(seq)) == 2
    assert all(a != b for a, b in itertools.pairwise(seq))
    assert dur == pytest.approx(np.full(5, 2.0))


def test_merge_identical() -> None:
    seq, dur = merge_identical([0, 0, 1, 1, 1, 0], [1, 2, 3, 4, 5, 6])
    assert seq == [0, 1, 0] and dur.tolist() == [3.0, 12.0, 6.0]


def test_heuristic_improves_and_records_rounds() -> None:
    desired = line(8.0)
    modes = chase_modes(LANDMARKS, ChaseParameters(q=(0.002, 1, 1, 1)))
    cost = QuadraticTracking(np.array([1.0, 1, 0, 0, 0]), desired_function(desired))
    x0 = np.array([0.0, 0.0, np.pi / 2, 0.1, 0.0])
    opts = HeuristicOptions(steps=15, inner_max_iter=10, max_rounds=4, insert_threshold=1e-4)
    res = run_heuristic(
        TrackingProblem(modes, LANDMARKS, desired.t, desired.x, x0, cost), options=opts
    )
    assert res.cost < res.initial_cost
    assert res.rounds and all("action" in r for r in res.rounds)
    assert all(a != b for a, b in zip(res.sequence, res.sequence[1:], strict=False))
    assert np.all(np.diff(res.tau) > 0)
    assert res.iterations >= 1 and res.evaluations >= res.iterations
    done: list[tuple[int, int]] = []
    win = run_windowed_heuristic(
        TrackingProblem(modes, LANDMARKS, desired.t, desired.x, x0, cost),
        window=4.0,
        options=opts,
        on_window=lambda k, n: done.append((k, n)),
    )
    assert len(win.windows) == 2
    assert done == [(1, 2), (2, 2)]  # the optimize stage's progress bar follows the windows
    assert np.all(np.diff(win.tau) > 0) and 0 < win.tau.min() and win.tau.max() < 8.0
