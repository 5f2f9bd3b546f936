"""The report's real-data section, read from stored replay artifacts."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from pipeline.artifacts import ArtifactStore
from pipeline.stages import StageContext
from pipeline.stages.replay import run_replay
from pipeline.stages.report import render, replay_section, run_report

from .conftest import load_quick


def test_real_data_section_lists_every_replayed_dataset(tmp_path: Path) -> None:
    ctx = StageContext(ArtifactStore(tmp_path, ["test"]), echo=lambda m: None)
    assert replay_section(ctx) is None
    ds, _ = load_quick("forward_x_minus_slow_1")
    res = run_replay(ctx, ds)
    found = replay_section(ctx)
    assert found is not None
    sec, keys = found
    assert keys == {"replay/forward_x_minus_slow_1": res.key}
    summary = sec.tables["replay_summary"]
    assert summary["estimator"].tolist() == [
        "odometry-only",
        "beam-updates",
        "beam-updates-crossing",
        "self-calibrating",
        "markov-grid",
        "beam-updates-global",
    ]
    assert "replay_kidnap_recoveries" not in sec.tables  # no kidnapping, no recovery
    glob = sec.tables["replay_global_localization"]
    assert set(glob.loc[glob["start"] == "unknown", "estimator"]) == {
        "markov-grid",
        "beam-updates-global",
    }
    assert (glob["after"] == "start").all()  # one segment: no kidnapping
    summary_g = sec.tables["replay_global_summary"]
    assert set(summary_g["split"]) == {"held-out", "all"}
    reg = sec.tables["replay_registration"].iloc[0]
    assert reg["registration"] == "runs"  # calibrated on random_2
    assert reg["per_run_agreement"] > 0.85 > reg["agreement"]  # its own fit agrees more
    assert summary["split"].unique().tolist() == ["held-out"]
    assert {"whole_position_rms_m", "whole_heading_rms_deg", "evo_ape_translation_rms_m"} <= set(
        summary.columns
    )
    splits = sec.tables["replay_split_summary"]
    assert splits["split"].tolist() == ["held-out"] * 6 and splits["runs"].tolist() == [1] * 6
    per_run = sec.tables["replay_per_run_fit"]
    tracking = summary[~summary["estimator"].isin(["markov-grid", "beam-updates-global"])]
    assert per_run["estimator"].tolist() == tracking["estimator"].tolist()  # not the global ones
    assert (per_run["position_rms_m"].to_numpy() == tracking["position_rms_m"].to_numpy()).all()
    assert "fitted-from-truth" in set(sec.tables["replay_ratios"]["source"])
    text = render([sec], prefix="")
    assert "## Real data" in text and "replay_forward_x_minus_slow_1_errors.png" in text
    for fig in sec.figures.values():
        plt.close(fig)
    # A user who only replays their robot's logs gets a report of the replay alone.
    report = (run_report(ctx, []).path / "report.md").read_text()
    titles = [line for line in report.splitlines() if line.startswith("## ")]
    assert titles == [f"## {sec.title}"]
