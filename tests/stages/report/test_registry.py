"""The report's sections come from the registry, in its order; a section added there runs."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from pipeline.artifacts import ArtifactStore
from pipeline.errors import StageError
from pipeline.stages.context import StageContext
from pipeline.stages.report import registry, report_inputs, run_report
from pipeline.stages.report.registry import ReportData, SectionEntry
from pipeline.stages.report.section import Section
from pipeline.stages.runner import run_through


def test_the_sections_in_the_report_order() -> None:
    names = [e.name for e in registry.SECTIONS]
    assert names == ["schedules", "tracking", "epuck", "sweeps", "claims", "replay", "design"]


def _toy(data: ReportData) -> Section:
    """A toy section: the reported scenarios and their engines."""
    sec = Section("Toy section")
    sec.text.append(f"{len(data.results)} scenario(s), sweeps {data.sweeps}.")
    sec.tables["toy"] = pd.DataFrame({"scenario": [r.name for r in data.results]})
    return sec


def test_a_section_added_to_the_registry_is_drawn_in_its_place(
    tmp_path: Path, small_scenario: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(registry, "SECTIONS", (*registry.SECTIONS[:1], SectionEntry("toy", _toy)))
    ctx = StageContext(ArtifactStore(tmp_path / "results"), echo=lambda m: None)
    run_through(ctx, small_scenario, "simulate")
    res = run_report(ctx, ["small"])
    text = (res.path / "report.md").read_text()
    titles = [line for line in text.splitlines() if line.startswith("## ")]
    assert titles == ["## Switching schedules (sec. IV)", "## Toy section"]
    assert "1 scenario(s), sweeps []." in text
    assert pd.read_csv(res.path / "toy.csv")["scenario"].tolist() == ["small"]


def test_a_new_design_sweep_makes_the_report_again(tmp_path: Path) -> None:
    """The design section reads the newest design-sweep artifact, so it is one of the report's
    inputs: a newer design changes the report's key instead of finding the stale report."""
    store = ArtifactStore(tmp_path / "results")
    ctx = StageContext(store, echo=lambda m: None)
    assert report_inputs(ctx, []) == {}
    for key in ("a" * 64, "b" * 64):
        with store.open("design-sweep", "fig6", key) as w:
            w.write_text("note.txt", key)
            store.commit(w, params={}, inputs={})
        store.mark_latest("design-sweep", "fig6", key)
        assert report_inputs(ctx, []) == {"design-sweep/fig6": key}


def test_a_report_needs_something_to_report(tmp_path: Path) -> None:
    ctx = StageContext(ArtifactStore(tmp_path / "results"), echo=lambda m: None)
    with pytest.raises(StageError, match=r"^nothing to report: no simulated scenario"):
        run_report(ctx, [])
