"""The declared tuning rule (eq. (E.8)) on synthetic NEES whose answer is known: per-robot
time-averaged NEES drawn as scaled χ²(3), the scale the ratio of the true error variance to
the filter's, so the only grid value of a consistent filter is the one of scale 1."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.sweeps.tuning import BELOW_TOP, INSIDE, choose, choose_from_runs

GRID = np.array([0.0, 1e-4, 1e-3, 1e-2, 1e-1])


def nees_at(scales: list[float], robots: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [s * rng.chisquare(3, size=robots) for s in scales]


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_consistent_value_is_chosen(seed: int) -> None:
    """Scales 4, 2, 1, 0.5, 0.25: only the third value's average is χ²(3N)/N; at 400 robots
    the others are far outside the band (its half width is about 0.3)."""
    choice = choose(GRID, nees_at([4.0, 2.0, 1.0, 0.5, 0.25], 400, seed))
    assert choice.how == INSIDE and choice.value == GRID[2]
    assert choice.table["chosen"].sum() == 1
    assert bool(choice.table.loc[2, "inside"])


def test_the_smallest_inside_value_wins_and_the_grid_order_does_not_matter() -> None:
    """Two consistent values (scales 1 and 1): the smaller one, however the grid is listed."""
    nees = nees_at([3.0, 1.0, 1.0, 0.2, 0.1], 400, 3)
    shuffled = [4, 2, 0, 3, 1]
    choice = choose(GRID[shuffled], [nees[i] for i in shuffled])
    assert choice.value == GRID[1] and choice.how == INSIDE
    assert list(choice.table["value"]) == sorted(GRID)


def test_without_a_value_inside_the_first_below_the_top_is_taken() -> None:
    choice = choose(GRID[[0, 4]], nees_at([4.0, 0.25], 400, 5))
    assert choice.how == BELOW_TOP and choice.value == GRID[4]


def test_an_overconfident_grid_chooses_nothing() -> None:
    choice = choose(GRID[:2], nees_at([4.0, 3.0], 400, 7))
    assert choice.how == "none" and np.isnan(choice.value)
    assert not choice.table["chosen"].any()


def test_the_band_is_that_of_an_average_over_the_robots() -> None:
    from scipy.stats import chi2

    choice = choose(GRID[:1], [np.full(30, 3.0)])
    row = choice.table.iloc[0]
    assert row["robots"] == 30
    assert row["band_low"] == pytest.approx(chi2.ppf(0.025, 90) / 30)
    assert row["band_high"] == pytest.approx(chi2.ppf(0.975, 90) / 30)


def test_from_a_runs_table() -> None:
    nees = [np.full(300, 12.0), np.full(300, 3.0), np.full(300, 0.75)]
    rows = [
        {
            "heading_variance": GRID[i],
            "condition": c,
            "seed": s,
            "nees_mean": n,
            "estimate_rms_m": 0.01,
        }
        for i in range(3)
        for c, scale in (("beam-updates", 1.0), ("self-calibrating", 5.0))
        for s, n in enumerate(nees[i] * scale)
    ]
    runs = pd.DataFrame(rows)
    choice = choose_from_runs(runs, "heading_variance", "beam-updates")
    assert choice.value == GRID[1]
    assert choice.table["estimate_rms_m_median"].tolist() == [0.01] * 3
    with pytest.raises(ValueError, match="no condition"):
        choose_from_runs(runs, "heading_variance", "odometry-only")
    with pytest.raises(ValueError, match="no column"):
        choose_from_runs(runs, "wheel_sigma", "beam-updates")


def test_one_diverged_robot_sets_the_mean_not_the_median() -> None:
    """The rule's quantity is the mean over robots (E.8): one robot far off moves it out of the
    band while the median, reported beside it, stays with the others."""
    nees = np.full(30, 3.0)
    nees[0] = 300.0
    row = choose(GRID[:1], [nees]).table.iloc[0]
    assert row["nees_mean"] == pytest.approx((29 * 3.0 + 300.0) / 30)
    assert not row["inside"]
    assert row["nees_median"] == 3.0
