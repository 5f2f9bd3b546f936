"""The simulate stage's per-loop table and the largest tracking error, and the report's per-loop
section, on a short e-puck scenario of two loops."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from typer.testing import CliRunner

from cli.main import app
from pipeline.artifacts import ArtifactStore
from pipeline.estimation.registry import DEFAULT_CONDITIONS

from ..conftest import TINYPUCK

runner = CliRunner()
#: TINYPUCK over 24 s: its circle's period is 2π·0.15 / 0.05 = 18.85 s, so a loop and a part.
TWO_LOOPS = TINYPUCK.replace("duration = 8.0", "duration = 24.0")


def simulate(results: Path, scenario: Path) -> Path:
    res = runner.invoke(app, ["--results", str(results), "simulate", str(scenario)])
    assert res.exit_code == 0, res.output
    store = ArtifactStore(results)
    key = store.latest("simulate", "tinypuck")
    assert key is not None
    return store.directory("simulate", "tinypuck", key)


def test_loops_table_is_deterministic_and_reported(tmp_path: Path) -> None:
    scenario = tmp_path / "tinypuck.toml"
    scenario.write_text(TWO_LOOPS)
    sim = simulate(tmp_path / "a", scenario)
    loops = pd.read_csv(sim / "loops.csv")
    assert (sim / "loops.md").is_file()
    assert list(loops["condition"]) == [c for c in DEFAULT_CONDITIONS for _ in (1, 2)]
    assert list(loops["loop"]) == [1, 2] * len(DEFAULT_CONDITIONS)
    assert (loops["scenario"] == "tinypuck").all() and (loops["seeds"] == 12).all()
    for m in ("tracking_rms_m", "estimate_rms_m"):
        assert (loops[f"{m}_ci95_low"] <= loops[f"{m}_median"]).all()
        assert (loops[f"{m}_median"] <= loops[f"{m}_ci95_high"]).all()
    runs = pd.read_csv(sim / "runs.csv")
    assert (runs["tracking_max_m"] >= runs["tracking_rms_m"]).all()
    # the same seeds give the same bytes (no wall-clock values, intervals from the seeds)
    again = simulate(tmp_path / "b", scenario)
    for name in ("loops.csv", "runs.csv", "summary.csv"):
        assert (again / name).read_bytes() == (sim / name).read_bytes(), name

    res = runner.invoke(app, ["--results", str(tmp_path / "a"), "report"])
    assert res.exit_code == 0, res.output
    text = (tmp_path / "a" / "report.md").read_text()
    assert "Table `epuck_loops`" in text and "tinypuck_epuck_loop_rms.png" in text
    report = ArtifactStore(tmp_path / "a")
    key = report.latest("report", "all")
    assert key is not None
    table = pd.read_csv(report.directory("report", "all", key) / "epuck_loops.csv")
    assert table[["condition", "loop"]].equals(loops[["condition", "loop"]])
    assert table["tracking_rms_m_median"].equals(loops["tracking_rms_m_median"])
    summary = pd.read_csv(report.directory("report", "all", key) / "epuck_summary.csv")
    assert "tracking_max_m_median" in summary.columns
