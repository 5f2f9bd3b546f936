"""What the shipped sweeps show, checked on a short version through the sweep command.

Two loops of the fig6 world with a hand-written schedule (a cycle through the landmarks, as in
``test_paper_claims``), 6 seeds per point, through ``beamtrack sweep`` itself:

* noise level 0 (ideal wheels): dead reckoning stays within the 5 cm lost threshold;
* at the cited noise (level 1) beam updates cut the estimate error several-fold, to 0.050 m
  (median estimate RMS; 0.062 m when the crossing update took the side of the marking from
  where the estimate put the sensor, the defect these bounds would catch);
* the beam-update error grows with the noise level, and at twice the cited noise the gain has
  mostly gone (the fixed-model filter no longer covers the systematic errors);
* the odometry-only rows do not depend on the markings (common random numbers), and three
  concurrent markings beat one;
* the self-calibrating filter: at the cited noise five times below the pose-only filter
  (0.010 m against 0.052 m) and within 5 cm after the first loop in every seed; at twice the
  cited noise still 0.022 m (the pose-only filter 0.256 m); with one marking 0.051 m against
  0.096 m; without markings it is dead reckoning with nominal ratios.

The pose-only filter of these claims is the untuned, paper-like one (``beam-updates-untuned``:
wheel σ 0.05, no heading random walk), whose numbers the docstrings record; the tuned
``beam-updates`` (eq. (E.8)) is judged on the baseline results page.

A change of the model that alters one of these conclusions fails here.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from cli.main import app
from pipeline.artifacts import ArtifactStore

from ..conftest import SCENARIOS

COMMON = f"""
base = "{SCENARIOS / "fig6.toml"}"
seeds = 6
chunk = 6
[set]
"simulation.duration" = 37.7
"optimize.method" = "given"
"schedule.sequence" = ["E", "N", "W", "S"]
"schedule.dwell" = 4.7
"noise.robots" = "cited"
"""
NOISE = (
    COMMON
    + """
[[axes]]
name = "noise_level"
values = [0.0, 1.0, 2.0]
[axes.set]
"noise.wheel_speed_sigma" = [0.0, 0.0289, 0.0578]
"noise.left_wheel_scale" = [1.0, 1.0146, 1.0292]
"noise.right_wheel_scale" = [1.0, 0.9854, 0.9708]
"noise.axle_scale" = [1.0, 1.0566, 1.1132]
"""
)
BEAMS = (
    COMMON
    + """
[[axes]]
name = "beams"
values = [0, 1, 3]
[axes.set]
beams = [[], ["m0"], ["m0", "m60", "m120"]]
"""
)


def summary(tmp_path: Path, name: str, text: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    results = tmp_path / "results"
    res = CliRunner().invoke(
        app, ["--results", str(results), "sweep", str(path), "--executor", "serial"]
    )
    assert res.exit_code == 0, res.output
    store = ArtifactStore(results)
    d = store.directory("sweep", name, store.latest("sweep", name) or "")
    return pd.read_csv(d / "summary.csv"), pd.read_csv(d / "runs.csv")


def median(s: pd.DataFrame, axis: str, value: float, condition: str) -> float:
    row = s[(s[axis] == value) & (s["condition"] == condition)]
    return float(row["estimate_rms_m_median"].iloc[0])


@pytest.mark.slow
def test_noise_sweep_conclusions(tmp_path: Path) -> None:
    s, _ = summary(tmp_path, "noise", NOISE)
    lost = s.set_index(["noise_level", "condition"])["fraction_lost"]
    assert lost[(0.0, "odometry-only")] == 0.0
    assert median(s, "noise_level", 0.0, "odometry-only") < 0.02
    odo1, kf1 = (
        median(s, "noise_level", 1.0, c) for c in ("odometry-only", "beam-updates-untuned")
    )
    assert kf1 < odo1 / 3  # a large gain at the cited noise (measured 0.050 against 0.171)
    assert kf1 < 0.057
    kf = [median(s, "noise_level", x, "beam-updates-untuned") for x in (0.0, 1.0, 2.0)]
    assert kf[0] < kf[1] < kf[2]
    odo2 = median(s, "noise_level", 2.0, "odometry-only")
    assert odo2 - kf[2] < 0.5 * (odo1 - kf1)  # most of the gain is gone at twice the noise
    cal = [median(s, "noise_level", x, "self-calibrating") for x in (0.0, 1.0, 2.0)]
    assert cal[0] < 0.02
    assert cal[1] < kf1 / 3 and cal[1] < 0.015  # measured 0.010
    assert cal[2] < 0.2 * odo2 and cal[2] < 0.035  # measured 0.022
    within = s.set_index(["noise_level", "condition"])["fraction_within_settled"]
    assert within[(1.0, "self-calibrating")] == within[(2.0, "self-calibrating")] == 1.0
    assert within[(1.0, "beam-updates-untuned")] == 0.0


@pytest.mark.slow
def test_beams_sweep_conclusions(tmp_path: Path) -> None:
    s, runs = summary(tmp_path, "beams", BEAMS)
    odo = runs[runs["condition"] == "odometry-only"].pivot_table(
        index="seed", columns="beams", values="estimate_rms_m"
    )
    assert (odo.max(axis=1) - odo.min(axis=1)).max() == 0.0
    none = s[s["beams"] == 0].set_index("condition")["estimate_rms_m_median"]
    assert none["odometry-only"] == none["beam-updates-untuned"]
    assert median(s, "beams", 3, "beam-updates-untuned") < 0.057  # the base world: measured 0.050
    assert median(s, "beams", 3, "beam-updates-untuned") < median(
        s, "beams", 1, "beam-updates-untuned"
    )
    assert median(s, "beams", 1, "beam-updates-untuned") < median(
        s, "beams", 0, "beam-updates-untuned"
    )
    cal = {b: median(s, "beams", b, "self-calibrating") for b in (0, 1, 3)}
    assert cal[0] == none["odometry-only"]  # no update: nominal ratios, dead reckoning
    assert cal[1] < 0.7 * median(s, "beams", 1, "beam-updates-untuned")  # measured 0.051 and 0.096
    assert cal[3] < 0.015  # measured 0.010
