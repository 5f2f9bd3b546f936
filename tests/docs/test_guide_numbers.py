"""The numbers that the user guide's e-puck and sweeps pages (docs/guide/epuck.md,
docs/guide/sweeps.md) state in prose, recomputed from the cited values, the code and the
scenario and sweep files, or checked against the committed reference summaries."""

from __future__ import annotations

import itertools
import math
import tomllib
from pathlib import Path

import pandas as pd
import pytest
from scipy.stats import norm

from pipeline.robots.epuck import EpuckParams
from pipeline.sim.epuck.metrics_consistency import chi2_band

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "results" / "reference"
EPUCK = (REPO / "docs" / "guide" / "epuck.md").read_text()
SWEEPS = (REPO / "docs" / "guide" / "sweeps.md").read_text()


def flat(text: str) -> str:
    """``text`` with its line breaks and runs of spaces as single spaces."""
    return " ".join(text.split())


def scenario(name: str) -> dict[str, object]:
    return tomllib.loads((REPO / "scenarios" / f"{name}.toml").read_text())


def sweep_file(name: str) -> dict[str, object]:
    return tomllib.loads((REPO / "scenarios" / "sweeps" / f"{name}.toml").read_text())


@pytest.fixture(scope="module")
def sweeps() -> pd.DataFrame:
    return pd.read_csv(REFERENCE / "sweep_summary.csv").set_index(["sweep", "point", "condition"])


# --------------------------------------------------------------------- docs/guide/epuck.md


def test_the_random_wheel_error_per_metre() -> None:
    """σ = 0.05/√3 of ±5 % uniform noise, q = σ²·v·Δt at fig6's pace, √q after a metre."""
    text = flat(EPUCK)
    sigma = 0.05 / math.sqrt(3)
    assert f"σ = 0.05/√3 = {sigma:.4f}" in text
    noise = scenario("fig6")["noise"]
    assert isinstance(noise, dict) and noise["wheel_speed_sigma"] == round(sigma, 4)
    dt = scenario("fig6")["simulation"]["dt"]  # type: ignore[index]
    assert scenario("fig6")["trajectory"]["speed"] == 0.05  # type: ignore[index]
    q = round(sigma, 4) ** 2 * 0.05 * dt
    assert f"q = 0.0289² × 0.05 × {dt} = {q * 1e6:.2f}·10⁻⁶ m² per metre" in text
    assert f"{1e3 * math.sqrt(q):.1f} mm per wheel after a metre" in text


def test_the_cited_ratios_from_the_calibration() -> None:
    """Wheel diameters 41.6 and 40.4 mm against 41 mm, an axle 3 mm wider than 53 mm."""
    text = flat(EPUCK)
    nominal = 2e3 * EpuckParams().wheel_radius
    axle = 1e3 * EpuckParams().axle_length
    kl, kr, kb = 41.6 / nominal, 40.4 / nominal, (axle + 3) / axle
    assert f"(k_l = {kl:.4f}, k_r = {kr:.4f}, k_b = {kb:.4f})" in text
    noise = scenario("fig6")["noise"]
    assert isinstance(noise, dict)
    assert (noise["left_wheel_scale"], noise["right_wheel_scale"], noise["axle_scale"]) == (
        round(kl, 4),
        round(kr, 4),
        round(kb, 4),
    )
    assert f"σ(k_l) = σ(k_r) = {kl - 1:.4f}" in text and f"σ(k_b) = {kb - 1:.4f}" in text


def test_the_clipped_prior_draw() -> None:
    """A standard normal clipped at ±3 (a draw beyond set to ±3, as ``np.clip`` in
    ``pipeline/sim/epuck/config.py``): its variance in closed form, against the band."""
    text = flat(EPUCK)
    tail = norm.sf(3.0)
    variance = 1.0 - 6.0 * norm.pdf(3.0) + 16.0 * tail
    inside = (1.0 - 2.0 * tail) - 6.0 * norm.pdf(3.0)  # E[ε²; |ε| < 3]
    assert variance == pytest.approx(inside + 2.0 * tail * 9.0, rel=1e-12)
    v = f"{variance:.4f}"
    assert v == "0.9950"
    assert f"variance 1 − 6φ(3) + 16(1 − Φ(3)) = {v}" in text
    assert f"3 × {v} = {3 * float(v):.3f} instead of 3" in text
    assert f"expected six-state NEES {3 + 3 * float(v):.3f} instead of 6" in text
    band = chi2_band(dof=6, samples=100.0)
    lo, hi = float(band.low), float(band.high)
    assert f"(six states: [{lo:.2f}, {hi:.2f}])" in text
    shift = 3 - 3 * float(v)
    assert f"the shift of {shift:.3f} is less than a fortieth of its half-width" in text
    assert shift < ((hi - lo) / 2) / 40
    method = flat((REPO / "docs" / "method" / "consistency.md").read_text())
    assert f"= {v}$, so each ratio contributes {variance:.3f} instead of 1" in method


def test_half_a_step_past_the_edge() -> None:
    """At fig6's pace (0.05 m/s) and 32 ms steps: half a step 0.8 mm, sampling σ 0.5 mm."""
    text = flat(EPUCK)
    step = 0.05 * scenario("fig6")["simulation"]["dt"]  # type: ignore[index]
    assert f"half a step ({1e3 * step / 2:.1f} mm at fig6's pace of 0.05 m/s and 32 ms" in text
    assert f"the sampling's own {1e3 * step / math.sqrt(12):.1f} mm σ" in text
    assert step / 2 > step / math.sqrt(12)  # "a bias larger than" the spread


def test_the_cited_robots_calibrated_kinematics() -> None:
    """c = (k_r − k_l)/(k_b L), e = (k_l + k_r)/(2 k_b) for the cited ratios."""
    text = flat(EPUCK)
    noise = scenario("fig6")["noise"]
    assert isinstance(noise, dict)
    kl, kr, kb = noise["left_wheel_scale"], noise["right_wheel_scale"], noise["axle_scale"]
    c = (kr - kl) / (kb * EpuckParams().axle_length)
    e = (kl + kr) / (2 * kb)
    assert f"c = {c:.2f} rad/m and e = {e:.3f}".replace("-", "−") in text
    assert f"at 0.1 m/s turns it at {0.1 * c:.3f} rad/s".replace("-", "−") in text
    assert f"every commanded turn comes out {100 * (1 - e):.1f} % short" in text


def test_the_entry_spread_sweep(sweeps: pd.DataFrame) -> None:
    """fig6-entry-spread's points 0-2 are sensor.sigma = 1, 3 and 6 mm."""
    assert (
        "the median estimate RMS of both the tuned pose-only and the self-calibrating filter rises"
        " from each spread to the next, the intervals apart, and the self-calibrating filter's"
        " stays below the tuned pose-only filter's at all three" in flat(EPUCK)
    )
    axis = sweep_file("fig6-entry-spread")["axes"][0]  # type: ignore[index]
    assert axis["path"] == "sensor.sigma" and axis["values"] == [0.001, 0.003, 0.006]
    row = "estimate_rms_m"
    for p in range(3):
        calib, tuned = (
            ("fig6-entry-spread", p, "self-calibrating"),
            ("fig6-entry-spread", p, "beam-updates"),
        )
        assert sweeps.loc[calib, f"{row}_ci95_high"] < sweeps.loc[tuned, f"{row}_ci95_low"]
    for cond in ("beam-updates", "self-calibrating"):
        for p in range(2):
            lower, higher = ("fig6-entry-spread", p, cond), ("fig6-entry-spread", p + 1, cond)
            assert sweeps.loc[lower, f"{row}_ci95_high"] < sweeps.loc[higher, f"{row}_ci95_low"]


def test_the_tuning_grid_of_the_method() -> None:
    """(E.8)'s grid: 0 and log-spaced values from 1e-4 to 0.3 (fig7's on to 1); N = 30 tuning
    robots."""
    method = flat((REPO / "docs" / "method" / "consistency.md").read_text())
    assert "0 and log-spaced values from $10^{-4}$ to $0.3$ rad²/m, fig7's on to 1 rad²/m" in method
    assert "$N = 30$ robots drawn from the filters' prior" in method
    for name, top in (("fig6", 0.3), ("fig7", 1.0)):
        tuning = sweep_file(f"{name}-tuning")
        grid = tuning["axes"][0]["values"]  # type: ignore[index]
        assert grid[0] == 0.0 and grid[1] == 1e-4 and grid[-1] == top
        steps = [b / a for a, b in itertools.pairwise(grid[1:])]
        assert all(2.9 < r < 3.4 for r in steps)  # log-spaced: about √10 apart
        assert tuning["seeds"] == 30


def test_loops_of_the_scenarios_and_their_sweeps() -> None:
    """fig7 runs 720 s of a 60 s figure eight; its sweeps but the tuning one run 120 s."""
    text = flat(EPUCK)
    assert "(fig7's figure eight lasts 60 s, so 720 s)" in text
    assert "the sweeps on fig7 but `fig7-tuning` run two loops" in text
    assert "`fig7-tuning` runs the base scenario's dozen" in flat(SWEEPS)
    fig7 = scenario("fig7")
    assert fig7["trajectory"]["period"] == 60.0  # type: ignore[index]
    assert fig7["simulation"]["duration"] == 720.0  # type: ignore[index]
    for path in sorted((REPO / "scenarios" / "sweeps").glob("fig7-*.toml")):
        spec = tomllib.loads(path.read_text())
        duration = spec.get("set", {}).get("simulation.duration")
        assert duration == (None if path.stem == "fig7-tuning" else 120.0), path.stem


def test_the_replanning_sweeps() -> None:
    text = flat(EPUCK)
    assert (
        "`fig6-replanning` (6 seeds) and `fig7-replanning` (10 seeds) run the comparison at noise"
        " levels 0, 1 and 2" in text
    )
    for name, seeds in (("fig6-replanning", 6), ("fig7-replanning", 10)):
        spec = sweep_file(name)
        assert spec["seeds"] == seeds
        assert spec["axes"][0]["values"] == [0.0, 1.0, 2.0]  # type: ignore[index]


def test_the_tuned_values_the_scenarios_carry() -> None:
    """Each scenario carries its own tuned heading random walk, inside the tuning grid."""
    for name in ("fig6", "fig7"):
        q = scenario(name)["estimator"]["heading_variance"]  # type: ignore[index]
        grid = sweep_file(f"{name}-tuning")["axes"][0]["values"]  # type: ignore[index]
        assert q in grid


# --------------------------------------------------------------------- docs/guide/sweeps.md


def test_seeds_of_the_shipped_sweeps(sweeps: pd.DataFrame) -> None:
    text = flat(SWEEPS)
    assert "100 seeds per point and condition unless said" in text
    seeds = sweeps.groupby(level="sweep")["seeds"].agg(["min", "max"])
    said = {
        "fig6-replanning": 6,
        "fig7-replanning": 10,
        "fig6-tuning": 30,
        "fig7-tuning": 30,
        "fig6-misspecification": 30,
        "fig6-ablation": 30,
        "thymio-noise": 10,
    }
    assert "`fig6-replanning` (6 seeds), `fig7-replanning` (10 seeds)" in text
    assert "`fig6-misspecification` (a list of points, 30 robots from the prior)" in text
    assert "`fig6-ablation` (30 robots from the prior)" in text
    assert "`thymio-noise` (10 seeds)" in text
    assert "`fig6-tuning`, `fig7-tuning` (30 tuning robots drawn from the filters' prior" in text
    for name, row in seeds.iterrows():
        want = said.get(str(name), 100)
        assert row["min"] == row["max"] == want, name


def test_tuning_roots_and_grid() -> None:
    text = flat(SWEEPS)
    assert "SeedSequence roots 2206 and 2207, disjoint from the evaluation roots 6 and 7" in text
    assert "over a grid from 0 to 0.3 rad²/m (fig7's to 1 rad²/m)" in text
    for name, root, evaluation, top in (("fig6", 2206, 6, 0.3), ("fig7", 2207, 7, 1.0)):
        tuning = sweep_file(f"{name}-tuning")
        assert tuning["seed"] == root
        assert tuning["axes"][0]["values"][0] == 0.0  # type: ignore[index]
        assert max(tuning["axes"][0]["values"]) == top  # type: ignore[index]
        assert scenario(name)["simulation"]["seed"] == evaluation  # type: ignore[index]


def test_the_odometry_only_curve_of_the_beams_sweeps_is_flat(sweeps: pd.DataFrame) -> None:
    assert "the odometry-only curve of the beams sweeps is exactly flat" in flat(SWEEPS)
    for name in ("fig6-beams", "fig7-beams"):
        rows = sweeps.xs((name, "odometry-only"), level=("sweep", "condition"))
        assert len(rows) == 7 and rows["estimate_rms_m_median"].nunique() == 1, name


def test_one_robot_bands_are_narrower_but_one(sweeps: pd.DataFrame) -> None:
    """Points 0 and 1 of the population sweeps are the prior and the cited robot."""
    assert (
        "in the population sweeps the cited robot's interval of the median estimate RMS is"
        " narrower than the prior's for every condition but fig7's tuned pose-only filter"
        in flat(SWEEPS)
    )
    width = sweeps["estimate_rms_m_ci95_high"] - sweeps["estimate_rms_m_ci95_low"]
    for name in ("fig6-population", "fig7-population"):
        points = sweep_file(name)["points"]
        assert points[0]["set"] == {"noise.robots": "prior"}  # type: ignore[index]
        assert points[1]["set"] == {"noise.robots": "cited"}  # type: ignore[index]
        for cond in ("odometry-only", "beam-updates", "self-calibrating"):
            narrower = width[(name, 1, cond)] < width[(name, 0, cond)]
            assert narrower == ((name, cond) != ("fig7-population", "beam-updates")), (name, cond)


def test_the_noise_sweeps_scale_the_cited_robot() -> None:
    text = flat(SWEEPS)
    assert (
        "The noise sweeps (`fig6-noise`, `fig7-noise`) scale the cited robot's deviations"
        ' (`robots = "cited"`), one robot per level' in text
    )
    for name in ("fig6-noise", "fig7-noise"):
        assert sweep_file(name)["set"]["noise.robots"] == "cited"  # type: ignore[index]
