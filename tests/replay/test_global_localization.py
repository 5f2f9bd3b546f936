"""The global-localization scores on hand-made error series."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.replay import global_localization as gl


def test_the_strict_convergence_is_after_the_last_sample_outside() -> None:
    within = np.array([False, True, False, True, True, True])
    d = np.arange(6) * 0.1
    assert gl.convergence_index(within, d, 0.0) == 3
    assert gl.convergence_index(np.array([True, True, False]), d[:3], 0.0) is None
    assert gl.convergence_index(np.zeros(3, dtype=bool), d[:3], 0.05) is None


def test_short_excursions_are_tolerated_long_ones_are_not() -> None:
    within = np.array([False, False, True, True, False, True, True, False, False, False, True])
    d = np.arange(11) * 0.01  # 1 cm a sample
    # the excursion at 4 spans 1 cm, the one at 7-9 spans 3 cm
    assert gl.convergence_index(within, d, 0.015) == 10
    assert gl.convergence_index(within, d, 0.035) == 2
    # an open excursion at the end counts to the last sample
    assert gl.convergence_index(np.array([True, True, False]), d[:3], 0.015) == 0


def test_a_segment_scores_distance_errors_and_false_declarations() -> None:
    n = 8
    pos = np.array([0.5, 0.2, 0.1, 0.02, 0.01, 0.02, 0.015, 0.01])
    head = np.radians([90, 30, 10, 3, 2, 1, -4, 2])
    dist = 10.0 + np.arange(n) * 0.05
    flag = np.array([False, True, False, False, True, True, True, True])
    s = gl.score_segment(
        pos,
        head,
        dist,
        flag,
        0,
        n,
        goal_position=0.03,
        goal_heading=math.radians(5),
        excursion=0.0,
        false_position=0.05,
    )
    assert math.isclose(s.converged, 0.15) and math.isclose(s.converged_tolerant, 0.15)
    assert math.isclose(s.converged_position, 0.15) and math.isclose(s.first_within, 0.15)
    assert math.isclose(s.travelled, 0.35)
    after = pos[3:]
    assert math.isclose(s.position_rms_after, float(np.sqrt(np.mean(after**2))))
    assert s.position_max_after == 0.02 and math.isclose(s.heading_max_after, math.radians(4))
    assert s.declarations == 2 and s.false_convergences == 1  # the one at sample 1 (20 cm off)


def test_the_position_alone_can_converge_before_the_heading() -> None:
    pos = np.array([0.5, 0.02, 0.01, 0.02])
    head = np.radians([90, 8, 2, 1])
    s = gl.score_segment(
        pos,
        head,
        np.arange(4) * 0.1,
        np.zeros(4, dtype=bool),
        0,
        4,
        goal_position=0.03,
        goal_heading=math.radians(5),
        excursion=0.0,
        false_position=0.05,
    )
    assert math.isclose(s.converged_position, 0.1) and math.isclose(s.converged, 0.2)
    assert math.isclose(s.first_within, 0.2)
    assert math.isclose(s.heading_max_after, math.radians(8))
    assert s.declarations == 0 and s.false_convergences == 0


def test_segments_split_at_kidnappings() -> None:
    assert gl.segments(100, []) == [(0, 100)]
    assert gl.segments(100, [(30, 40), (70, 80)]) == [(0, 30), (40, 70), (80, 100)]


def test_step_times_in_ms() -> None:
    s = gl.step_ms(np.array([0.001, 0.002, 0.003]))
    assert s["median_ms"] == 2.0 and s["steps"] == 3


def test_the_summary_counts_an_unconverged_segment_as_its_length() -> None:
    import pandas as pd

    rows = [
        {
            "estimator": "a",
            "split": "development",
            "after": "start",
            "segment_m": 1.0,
            "first_within_m": 0.1,
            "converged_m": 0.2,
            "converged_tolerant_m": 0.2,
            "converged_position_m": 0.1,
            "position_rms_after_m": 0.01,
            "false_convergences": 1,
            "position_nees_declared": 3.0,
        },
        {
            "estimator": "a",
            "split": "held-out",
            "after": "start",
            "segment_m": 1.5,
            "first_within_m": 0.2,
            "converged_m": float("nan"),
            "converged_tolerant_m": 0.4,
            "converged_position_m": 0.3,
            "position_rms_after_m": 0.02,
            "false_convergences": 0,
            "position_nees_declared": float("nan"),
        },
    ]
    s = gl.global_summary(pd.DataFrame(rows))
    every = s[s["split"] == "all"].iloc[0]
    assert every["segments"] == 2 and every["converged"] == 2
    assert every["converged_median_m"] == 0.85  # median of 0.2 and the 1.5 m segment
    assert every["converged_position_median_m"] == 0.2
    assert every["false_convergences"] == 1
    assert every["position_nees_declared_median"] == 3.0  # the segment without one left out
    assert set(s["split"]) == {"development", "held-out", "all"}


def test_the_position_nees_is_averaged_over_the_declared_samples_only() -> None:
    err = np.array([[0.1, 0.0], [0.01, 0.01], [0.0, 0.02], [0.03, 0.0]])
    var = np.array([[1e-4, 1e-4], [1e-4, 4e-4], [1e-4, 1e-4], [9e-4, 1e-4]])
    nees = gl.position_nees(err, var)
    assert nees == pytest.approx([100.0, 1.25, 4.0, 1.0])
    pos = np.hypot(*err.T)
    flag = np.array([False, True, True, False])
    kw = dict(goal_position=0.03, goal_heading=0.1, excursion=0.0, false_position=0.05)
    s = gl.score_segment(pos, np.zeros(4), np.arange(4) * 0.1, flag, 0, 4, nees=nees, **kw)
    assert s.position_nees_declared == pytest.approx((1.25 + 4.0) / 2)
    none = gl.score_segment(
        pos, np.zeros(4), np.arange(4) * 0.1, np.zeros(4, dtype=bool), 0, 4, nees=nees, **kw
    )
    assert math.isnan(none.position_nees_declared)
