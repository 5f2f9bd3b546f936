"""The numbers and closed forms that docs/differences.md and docs/method/ state in prose, checked
against the committed reference files and the code, so the prose cannot go stale unnoticed."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import norm

from pipeline.control.chase import DEFAULT_FADE
from pipeline.control.lqr import chase_linear_model, lqr_gain
from pipeline.estimation.compass import MAX_CONDITION, condition_number
from pipeline.estimation.kernel_formulas import edge_geometry
from pipeline.stages.reference.statistics import METRICS, Z
from pipeline.switching.heuristic import HeuristicOptions

# Its module-scoped fixtures are computed once: every test of the module on one worker.
pytestmark = pytest.mark.xdist_group("docs.test_method_numbers")

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "results" / "reference"
DIFFERENCES = (REPO / "docs" / "differences.md").read_text()
REFERENCE_CHECK = (REPO / "docs" / "method" / "reference-check.md").read_text()


def flat(text: str) -> str:
    """``text`` with its line breaks and runs of spaces as single spaces."""
    return " ".join(text.split())


@pytest.fixture(scope="module")
def summary() -> pd.DataFrame:
    return pd.read_csv(REFERENCE / "epuck_summary.csv").set_index(["scenario", "condition"])


@pytest.fixture(scope="module")
def sweeps() -> pd.DataFrame:
    return pd.read_csv(REFERENCE / "sweep_summary.csv").set_index(["sweep", "point", "condition"])


# --------------------------------------------------------------------- docs/differences.md


def test_fig6_schedule_modes() -> None:
    modes = json.loads((REFERENCE / "schedules" / "fig6.json").read_text())["modes"]
    assert f"fig6's reference schedule has {modes}" in flat(DIFFERENCES)
    assert modes == 238


def test_the_dozen_loops_goal_is_declared_on_robots_from_the_prior() -> None:
    """The differences page says fig6 and fig7 run a dozen loops on robots drawn from the prior
    against thresholds declared in `[goals]`: the scenario files say so."""
    from pipeline.io.scenario import load_scenario
    from pipeline.sim.epuck.resolve import loop_period

    text = flat(DIFFERENCES)
    assert '`[noise] robots = "prior"`' in text and "fig6 and fig7 both run a dozen loops" in text
    for name in ("fig6", "fig7"):
        sc = load_scenario(REPO / "scenarios" / f"{name}.toml")
        period = loop_period(sc)
        assert period is not None and round(sc.simulation.duration / period) == 12
        assert sc.noise.robots == "prior"
        raw = (REPO / "scenarios" / f"{name}.toml").read_text()
        assert "[goals]" in raw and "within = 0.05" in raw and "fraction = 0.9" in raw


def test_the_tuned_against_the_untuned_filter(summary: pd.DataFrame) -> None:
    """The shipped 100-robot results of fig6 and fig7, tuned against untuned pose-only filter."""
    text = flat(DIFFERENCES)
    assert (
        "on fig7, whose choice is the grid's largest value (one of the 30 tuning robots diverges"
        " at every value and sets the average), the tuned filter's median estimate RMS is not"
        " distinguishable from the untuned filter's and it loses more robots" in text
    )
    assert (
        "on fig6 its median estimate RMS is below the untuned filter's and the fractions lost"
        " are not distinguishable" in text
    )

    def apart(scen: str, low: str, high: str, m: str) -> bool:
        return bool(
            summary.loc[(scen, low), f"{m}_ci95_high"] < summary.loc[(scen, high), f"{m}_ci95_low"]
        )

    tuned, untuned = "beam-updates", "beam-updates-untuned"
    assert not apart("fig7", tuned, untuned, "estimate_rms_m")
    assert not apart("fig7", untuned, tuned, "estimate_rms_m")
    assert apart("fig7", untuned, tuned, "fraction_lost")
    assert apart("fig6", tuned, untuned, "estimate_rms_m")
    assert not apart("fig6", tuned, untuned, "fraction_lost")
    assert not apart("fig6", untuned, tuned, "fraction_lost")
    fig7 = tomllib.loads((REPO / "scenarios" / "fig7.toml").read_text())
    grid = tomllib.loads((REPO / "scenarios" / "sweeps" / "fig7-tuning.toml").read_text())
    assert fig7["estimator"]["heading_variance"] == max(grid["axes"][0]["values"])


def test_fig6_noise_sweep(sweeps: pd.DataFrame) -> None:
    """Points 0-6 of fig6-noise are 0, 0.25, 0.5, 0.75, 1, 1.5, 2 times the cited noise."""
    text = flat(DIFFERENCES)
    assert "loses no seed of fig6 up to half the cited odometry noise" in text
    assert "and every seed from the cited noise on" in text
    lost = [sweeps.loc[("fig6-noise", p, "beam-updates"), "fraction_lost"] for p in range(7)]
    assert lost[:3] == [0.0, 0.0, 0.0] and 0.0 < lost[3] < 1.0 and lost[4:] == [1.0, 1.0, 1.0]
    assert "at twice the cited noise its estimate is still better than dead reckoning's" in text
    ekf = sweeps.loc[("fig6-noise", 6, "beam-updates"), "estimate_rms_m_median"]
    dead = sweeps.loc[("fig6-noise", 6, "odometry-only"), "estimate_rms_m_median"]
    assert ekf < dead


def apart(sweeps: pd.DataFrame, low: tuple[object, ...], high: tuple[object, ...], m: str) -> bool:
    """The median of metric ``m`` at row ``low`` lies below that at row ``high``, their 95 %
    intervals apart (the upper end of ``low``'s below the lower end of ``high``'s)."""
    return bool(sweeps.loc[low, f"{m}_ci95_high"] < sweeps.loc[high, f"{m}_ci95_low"])


def overlap(sweeps: pd.DataFrame, a: tuple[object, ...], b: tuple[object, ...], m: str) -> bool:
    """The 95 % intervals of the medians of ``m`` at rows ``a`` and ``b`` overlap."""
    return not (apart(sweeps, a, b, m) or apart(sweeps, b, a, m))


def sweep_says(name: str, setting: str) -> bool:
    """The shipped sweep file ``name`` contains ``setting`` (a line of its ``[set]``)."""
    return setting in (REPO / "scenarios" / "sweeps" / f"{name}.toml").read_text()


def test_self_calibrating_below_the_tuned_filter_at_every_noise_level(
    sweeps: pd.DataFrame,
) -> None:
    text = flat(DIFFERENCES)
    assert (
        "At every noise level of both sweeps the self-calibrating filter's median estimate RMS is"
        " below the tuned pose-only filter's, their intervals apart" in text
    )
    for sweep in ("fig6-noise", "fig7-noise"):
        points = sweeps.loc[sweep].index.get_level_values("point").unique()
        assert len(points) == 7 and sweep_says(sweep, '"noise.robots" = "cited"')
        for p in points:
            calib, tuned = (sweep, p, "self-calibrating"), (sweep, p, "beam-updates")
            assert apart(sweeps, calib, tuned, "estimate_rms_m"), (sweep, p)


def test_fig7_vertical_marking_alone(sweeps: pd.DataFrame) -> None:
    """fig7-markings point 0 is the vertical marking v_mid alone."""
    text = flat(DIFFERENCES)
    assert (
        "With fig7's vertical marking alone (`fig7-markings`) neither filter keeps its robots:"
        " both lose at least 98 % of the seeds, and their median estimate RMS are not"
        " distinguishable (the intervals overlap)" in text
    )
    calib, tuned = ("fig7-markings", 0, "self-calibrating"), ("fig7-markings", 0, "beam-updates")
    assert sweeps.loc[calib, "fraction_lost"] >= 0.98 and sweeps.loc[tuned, "fraction_lost"] >= 0.98
    assert overlap(sweeps, calib, tuned, "estimate_rms_m")


def test_replanning(sweeps: pd.DataFrame) -> None:
    """Point 1 of the re-planning sweeps is the cited noise (on the cited robot); fig6-ablation
    has one point, robots from the prior."""
    text = flat(DIFFERENCES)
    assert "helps the self-calibrating filter; for the pose-only filter it goes both ways" in text
    assert (
        "the median tracking error falls below that of the same filter's open-loop schedule, the"
        " intervals apart: on fig6's robots drawn from the prior (`fig6-ablation`) and, at the"
        " cited robot and noise, on fig6 and fig7" in text
    )
    track = "tracking_rms_m"
    for row in (("fig6-ablation", 0), ("fig6-replanning", 1), ("fig7-replanning", 1)):
        assert apart(sweeps, (*row, "replanning-calibrating"), (*row, "self-calibrating"), track)
    assert (
        "the cited robot tracks worse than without re-planning on fig6 and better on fig7, and on"
        " fig6's robots from the prior the medians do not separate" in text
    )
    six, seven, prior = ("fig6-replanning", 1), ("fig7-replanning", 1), ("fig6-ablation", 0)
    assert apart(sweeps, (*six, "beam-updates"), (*six, "replanning"), track)
    assert apart(sweeps, (*seven, "replanning"), (*seven, "beam-updates"), track)
    assert overlap(sweeps, (*prior, "replanning"), (*prior, "beam-updates"), track)
    for row in (six, seven):
        assert sweeps.loc[(*row, "beam-updates"), "seeds"] <= 10  # "few seeds"
        assert sweep_says(row[0], '"noise.robots" = "cited"')  # "one robot"


def test_the_assumptions_are_declared() -> None:
    """The parameters the e-puck bullet calls our assumptions say so where it says they do."""
    from pipeline.specs import SensorSpec

    text = flat(DIFFERENCES)
    assert "there: the initial placement error and the goal" in text
    for name in ("fig6", "fig7"):
        raw = (REPO / "scenarios" / f"{name}.toml").read_text()
        assert "(5 mm, 3°; our assumption)" in raw and "our choice of numbers" in raw
    assert "the ground sensor's entry spread `sensor.sigma`, swept by `fig6-entry-spread`" in text
    meaning = SensorSpec.__dataclass_fields__["sigma"].metadata
    assert "our assumption" in str(meaning)


def test_code_constants_the_prose_names() -> None:
    text = flat(DIFFERENCES)
    assert "1 mm by default" in text and DEFAULT_FADE == 1e-3
    assert "condition number exceeds 100" in text and MAX_CONDITION == 100.0
    assert "four switches" in text and HeuristicOptions().switches_per_segment == 4


# --------------------------------------------------------------------- docs/method


def test_bonferroni_count_of_the_reference_check(summary: pd.DataFrame) -> None:
    """(R.8): per e-puck row 5 level values and len(METRICS) × 2 paired statistics, per sweep
    row 5 level values."""
    sweep_rows = len(pd.read_csv(REFERENCE / "sweep_summary.csv"))
    level = 1 + len(METRICS)
    m = len(summary) * (level + 2 * len(METRICS)) + sweep_rows * level
    text = flat(REFERENCE_CHECK)
    stated = f"{len(summary)} e-puck summary rows and {sweep_rows} sweep rows"
    assert stated in text
    assert f"$M = {len(summary)} \\cdot 13 + {sweep_rows} \\cdot 5 = {m}$" in text
    per = 2.0 * norm.sf(Z)
    assert f"the bound is {100 * m * per:.1f} %" in text
    assert f"would need $Z = {norm.isf(0.05 / m / 2):.2f}$" in text


def test_lqr_gain_closed_form() -> None:
    """(P.5) against the algebraic Riccati solution."""
    qd, qv, qp, qw, rv, rt = 0.02, 0.7, 1.3, 0.4, 0.9, 1.7
    a, b = chase_linear_model()
    K, _ = lqr_gain(a, b, np.diag([qd, qv, qp, qw]), np.diag([rv, rt]))
    kv = math.sqrt((qv + 2 * math.sqrt(qd * rv)) / rv)
    kw = math.sqrt((qw + 2 * math.sqrt(qp * rt)) / rt)
    expected = [[-math.sqrt(qd / rv), kv, 0, 0], [0, 0, -math.sqrt(qp / rt), kw]]
    np.testing.assert_allclose(K, expected, atol=1e-9)


@pytest.mark.parametrize("alpha_deg", [1.2, 10.0, 45.0, 89.0, 90.0])
def test_condition_number_of_two_beams(alpha_deg: float) -> None:
    """(L.5): κ = cot(α/2) for normals at an angle α ≤ 90°."""
    alpha = math.radians(alpha_deg)
    lines = [[1.0, 0.0, 0.3], [math.cos(alpha), math.sin(alpha), -0.2]]
    assert condition_number(lines) == pytest.approx(1.0 / math.tan(alpha / 2), rel=1e-9)


def test_heading_derivative_of_the_sensor_travel_across() -> None:
    """(C.11c): ∂(n·δ)/∂θ = −t·δ, t = (−b, a)."""
    args = dict(x=0.1, y=-0.2, a=0.6, b=0.8, cc=0.05, f=0.03, lat=0.009, ds=0.0016, dth=0.02)
    th, h = 0.7, 1e-6
    _, _, across_p, _ = edge_geometry(th=th + h, **args)
    _, _, across_m, _ = edge_geometry(th=th - h, **args)
    _, _, _, along = edge_geometry(th=th, **args)
    assert (across_p - across_m) / (2 * h) == pytest.approx(-along, rel=1e-6)
