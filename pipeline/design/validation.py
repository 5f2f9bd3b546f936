"""Monte Carlo validation of designed layouts: the designed layout, the scenario's own and random
layouts with the same number of markings, run on robots drawn from the filter's prior.

**Robots from the prior.** Each seed is its own robot whose wheel and axle ratios are drawn
about nominal with the standard deviations the self-calibrating filter assumes for them
(``estimator.wheel_scale_sigma``, ``estimator.axle_scale_sigma``): the design linearizes about
the nominal robot, and the validation asks how the layouts do on the robots that prior
describes. The world's random wheel error, its sensor and the filter's models are the
scenario's. The validation seeds come from their own root (``seed``), disjoint from anything
the search used: the linear objective samples no robots at all, and the sampled one's design
robots have spawn keys of two words where the validation's have one
(:mod:`pipeline.design.sampled`).

**Common random numbers.** Every layout runs on the same seeds, and a seed's true motion does
not depend on the markings (:class:`~pipeline.sim.epuck.config.SeedStreams`), so layouts are
compared robot by robot: the paired difference of a seed's RMS error under two layouts, with a
t interval on the mean of the paired differences (the seeds are independent robots).

**Ranking.** Spearman's rank correlation between the objective's scores and the Monte Carlo
mean RMS over all validated layouts measures whether the objective orders layouts as the
simulations do.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ..sim.epuck.config import EpuckConfig, MarkingSet
from ..sim.montecarlo import run_monte_carlo
from ..sweeps.summary import wilson_interval
from .layouts import Layout

#: Coverage of every interval of the validation tables.
LEVEL = 0.95


@dataclass(frozen=True)
class Candidate:
    """A layout to validate: its label (``designed-FILTER``, ``scenario``, ``random-NN``), the
    layout, the objective's score for it (m; the objective of the filter it is run with) and
    the filter it was designed for (empty: not designed)."""

    label: str
    layout: Layout
    score: float
    designed_for: str = ""


def prior_robots(cfg: EpuckConfig) -> EpuckConfig:
    """``cfg`` with every seed's robot drawn from the filter's prior (module docstring)."""
    return dataclasses.replace(
        cfg,
        population=True,
        left_scale=1.0,
        right_scale=1.0,
        axle_scale=1.0,
        wheel_scale_spread=cfg.wheel_scale_sigma,
        axle_scale_spread=cfg.axle_scale_sigma,
    )


def validation_trials(seed: int, seeds: int) -> list[np.random.SeedSequence]:
    """The seed sequences of the validation's ``seeds`` robots of the root ``seed``: spawn keys
    of one word, ``(i,)`` (the design's robots have two, :mod:`pipeline.design.sampled`)."""
    return [np.random.SeedSequence(seed, spawn_key=(i,)) for i in range(seeds)]


def run_candidates(
    cfg: EpuckConfig,
    candidates: Sequence[Candidate],
    conditions: Sequence[str],
    *,
    seeds: int,
    seed: int,
    scenario: str,
) -> pd.DataFrame:
    """One row per candidate, condition and seed (the Monte Carlo runs table, with the
    candidate's ``layout`` label, ``designed_for`` and ``objective_m``), on robots from the
    prior."""
    world = prior_robots(cfg)
    trial = validation_trials(seed, seeds)
    ids = np.arange(seeds, dtype=np.int64)
    tables = []
    for cand in candidates:
        marked = dataclasses.replace(world, markings=MarkingSet.from_beams(cand.layout.beams()))
        mc = run_monte_carlo(marked, trial, ids, scenario, conditions=list(conditions))
        runs = mc.runs
        runs.insert(1, "layout", cand.label)
        runs.insert(2, "designed_for", cand.designed_for)
        runs.insert(3, "objective_m", cand.score)
        tables.append(runs)
    return pd.concat(tables, ignore_index=True)


def t_interval(x: np.ndarray, level: float = LEVEL) -> tuple[float, float, float]:
    """The mean of ``x`` and its two-sided Student t interval of coverage ``level``."""
    x = np.asarray(x, dtype=float)
    n = x.size
    mean = float(np.mean(x)) if n else float("nan")
    if n < 2:
        return mean, float("nan"), float("nan")
    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * np.std(x, ddof=1) / np.sqrt(n))
    return mean, mean - half, mean + half


def layout_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per layout and condition: the objective's score, mean RMS error with its t interval,
    median largest error, and the fraction of robots within the lost threshold over the whole
    run (``within``: never lost) with its Wilson interval; ``robots`` is the number of distinct
    robots (seeds) each number describes; ``designed_for`` the filter the layout was designed
    for (empty: not designed, or a runs table without the column)."""
    rows = []
    for (label, cond), g in runs.groupby(["layout", "condition"], sort=False):
        mean, lo, hi = t_interval(g["estimate_rms_m"].to_numpy())
        within = int((~g["lost"]).sum())
        w_lo, w_hi = wilson_interval(within, len(g))
        designed = str(g["designed_for"].iloc[0]) if "designed_for" in g else ""
        rows.append(
            {
                "layout": label,
                "designed_for": designed,
                "condition": cond,
                "robots": len(g),
                "objective_m": float(g["objective_m"].iloc[0]),
                "estimate_rms_mean_m": mean,
                "estimate_rms_low_m": lo,
                "estimate_rms_high_m": hi,
                "estimate_max_median_m": float(g["estimate_max_m"].median()),
                "within": within / len(g),
                "within_low": w_lo,
                "within_high": w_hi,
            }
        )
    return pd.DataFrame(rows)


def paired_table(runs: pd.DataFrame, base: str, against: Sequence[str]) -> pd.DataFrame:
    """Per condition, the paired difference ``RMS(base) − RMS(other)`` over the same robots for
    each layout ``other`` in ``against`` (m; positive: ``base`` is better), mean and t interval,
    whether the interval excludes zero, the median difference and the fraction of robots on
    which ``base`` is better (``base_better``). The mean is the validation's measure; the
    median and the fraction show when a few diverging robots set it (heavy tails)."""
    rows = []
    for cond, g in runs.groupby("condition", sort=False):
        b = g[g["layout"] == base].set_index("seed")["estimate_rms_m"]
        for other in against:
            o = g[g["layout"] == other].set_index("seed")["estimate_rms_m"]
            if b.empty or o.empty:
                continue
            d = (o - b).dropna().to_numpy()
            mean, lo, hi = t_interval(d)
            rows.append(
                {
                    "condition": cond,
                    "layout": base,
                    "against": other,
                    "robots": d.size,
                    "rms_gain_mean_m": mean,
                    "rms_gain_low_m": lo,
                    "rms_gain_high_m": hi,
                    "excludes_zero": bool(lo > 0.0 or hi < 0.0),
                    "rms_gain_median_m": float(np.median(d)) if d.size else float("nan"),
                    "base_better": float(np.mean(d > 0.0)) if d.size else float("nan"),
                }
            )
    return pd.DataFrame(rows)


def ranking_table(layouts: pd.DataFrame) -> pd.DataFrame:
    """Per condition, Spearman's rank correlation of the objective and the Monte Carlo mean RMS
    over the validated layouts, with its p-value and the number of layouts."""
    rows = []
    for cond, g in layouts.groupby("condition", sort=False):
        rho, p = stats.spearmanr(g["objective_m"], g["estimate_rms_mean_m"])
        rows.append(
            {"condition": cond, "layouts": len(g), "spearman": float(rho), "p_value": float(p)}
        )
    return pd.DataFrame(rows)
