"""The compiled step's pose step with the sensors' heading turned from the midpoint's: the pose
to the bit of the midpoint rule (eq. (C.5)), the heading's cosine and sine to rounding."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.sim.epuck.compiled_turn import _SERIES_TURN, turned_midpoint_step
from pipeline.sim.epuck.formulas import midpoint_step_jit

poses = st.tuples(
    st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-60.0, 60.0), st.floats(-0.01, 0.01)
)


@settings(max_examples=300, deadline=None)
@given(poses, st.floats(-0.6, 0.6))
def test_the_pose_is_the_midpoint_rule_and_the_pair_is_the_new_heading(
    pose: tuple[float, float, float, float], dth: float
) -> None:
    x, y, th, ds = pose
    x1, y1, th1, c, s = turned_midpoint_step(x, y, th, ds, dth)
    assert (x1, y1, th1) == midpoint_step_jit(x, y, th, ds, dth)  # the same bits
    # the pair is that of the exact sum θ_m + h, θ' its rounding: half an ulp of θ' apart
    tol = 4.0 * np.spacing(max(abs(th1), 1.0)) + 4e-16
    assert abs(c - np.cos(th1)) <= tol and abs(s - np.sin(th1)) <= tol


def test_both_branches_of_the_half_turn() -> None:
    """Half-turns within the series' range and beyond it (where the cosine and sine are
    called) give the same pair to rounding."""
    for dth in (0.0, 1e-9, 2.0 * _SERIES_TURN * 0.999, 2.0 * _SERIES_TURN * 1.001, -0.5):
        *_, c, s = turned_midpoint_step(0.0, 0.0, 0.3, 0.01, dth)
        assert abs(c - np.cos(0.3 + dth)) < 1e-15 and abs(s - np.sin(0.3 + dth)) < 1e-15
