"""The validation's statistics: t intervals, paired differences, rank correlation, and robots
drawn from the filter's prior."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.design.validation import (
    layout_table,
    paired_table,
    prior_robots,
    ranking_table,
    t_interval,
)

from .conftest import short_config


def test_t_interval_matches_scipy() -> None:
    x = np.random.default_rng(0).normal(1.0, 2.0, 25)
    mean, lo, hi = t_interval(x)
    ref = stats.t.interval(0.95, 24, loc=x.mean(), scale=stats.sem(x))
    assert mean == pytest.approx(x.mean()) and (lo, hi) == pytest.approx(ref)


def runs() -> pd.DataFrame:
    rng = np.random.default_rng(1)
    rows = []
    for label, level, score in (
        ("designed", 0.01, 0.004),
        ("scenario", 0.02, 0.006),
        ("random-00", 0.05, 0.02),
    ):
        for seed in range(10):
            rms = level + 0.001 * rng.standard_normal()
            rows.append(
                {
                    "layout": label,
                    "condition": "c",
                    "seed": seed,
                    "objective_m": score,
                    "estimate_rms_m": rms,
                    "estimate_max_m": 3 * rms,
                    "lost": rms > 0.04,
                }
            )
    return pd.DataFrame(rows)


def test_paired_differences_are_other_minus_designed() -> None:
    r = runs()
    p = paired_table(r, "designed", ["scenario", "random-00"]).set_index("against")
    d = (
        r[r.layout == "scenario"].set_index("seed").estimate_rms_m
        - r[r.layout == "designed"].set_index("seed").estimate_rms_m
    )
    assert p.loc["scenario", "rms_gain_mean_m"] == pytest.approx(d.mean())
    assert bool(p.loc["scenario", "excludes_zero"]) and p.loc["scenario", "rms_gain_low_m"] > 0
    assert p.loc["scenario", "rms_gain_median_m"] == pytest.approx(d.median())
    assert p.loc["scenario", "base_better"] == pytest.approx((d > 0).mean())


def test_layout_table_and_ranking() -> None:
    t = layout_table(runs())
    assert t.set_index("layout").loc["random-00", "within"] == 0.0
    assert t.set_index("layout").loc["designed", "within"] == 1.0
    assert (t["robots"] == 10).all()
    rank = ranking_table(t)
    assert rank["spearman"].iloc[0] == pytest.approx(1.0)


def test_prior_robots_are_drawn_about_nominal_with_the_filters_prior() -> None:
    cfg = prior_robots(short_config(10))
    assert cfg.population and cfg.left_scale == cfg.right_scale == cfg.axle_scale == 1.0
    assert cfg.wheel_scale_spread == cfg.wheel_scale_sigma
    assert cfg.axle_scale_spread == cfg.axle_scale_sigma
    r = cfg.robot_ratios(np.random.default_rng(0).standard_normal((4000, 3)))
    assert np.std(r.left) == pytest.approx(cfg.wheel_scale_sigma, rel=0.05)
    assert np.mean(r.axle) == pytest.approx(1.0, abs=3 * cfg.axle_scale_sigma / np.sqrt(4000))
