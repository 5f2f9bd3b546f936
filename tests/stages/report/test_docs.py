"""The documentation's results pages (``beamtrack report --docs``), rendered from small results
made here: every placeholder filled, every number of the prose equal to its table's cell, a
section without results one line naming its command, and no results at all exit 2."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from cli.main import app
from pipeline.artifacts import ArtifactStore
from pipeline.stages.report.docs import TEMPLATES, render_pages, report_artifact
from pipeline.stages.report.page_specs import PAGES
from pipeline.stages.report.quoting import Quote, Source

from ...conftest import REPO, SMALL, TINYPUCK

# Its module-scoped fixtures are computed once: every test of the module on one worker.
pytestmark = pytest.mark.xdist_group("stages.report.test_docs")

runner = CliRunner()
#: TINYPUCK named like the paper's fig6, over a loop and a part (its circle's period is 18.85 s)
#: and with few seeds: the e-puck page's scenario-specific sentences are then rendered too.
FIG6 = (
    TINYPUCK.replace('name = "tinypuck"', 'name = "fig6"')
    .replace("duration = 8.0", "duration = 20.0")
    .replace("seeds = 12", "seeds = 4")
)
#: A sweep of two points on it, four seeds in one chunk.
SWEEP = """
name = "tiny-misses"
description = "misses on the tiny e-puck world"
base = "fig6.toml"
seeds = 4
chunk = 4
[set]
"simulation.duration" = 8.0
[[axes]]
path = "sensor.miss_probability"
values = [0.0, 0.5]
"""
#: A tuning sweep on it (its name ends in -tuning: the report adds the rule's table).
TUNING = """
name = "tiny-tuning"
description = "the pose-only filter's heading random walk on the tiny e-puck world"
base = "fig6.toml"
seeds = 4
chunk = 4
conditions = ["beam-updates"]
[set]
"simulation.duration" = 8.0
[[axes]]
name = "heading_variance"
path = "estimator.heading_variance"
values = [0.0, 0.03]
"""
DATASET = REPO / "scenarios" / "datasets" / "forward_x_minus_slow_1.toml"


def invoke(results: Path, *args: str) -> str:
    res = runner.invoke(app, ["--results", str(results), *args])
    assert res.exit_code == 0, res.output
    return res.output


@pytest.fixture(scope="module")
def full(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Results with every section (scenarios small and fig6, the filtering checks, one sweep,
    one replay) and the pages made from them: (results, docs)."""
    root = tmp_path_factory.mktemp("docs")
    (root / "fig6.toml").write_text(FIG6)
    (root / "small.toml").write_text(SMALL)
    (root / "tiny-misses.toml").write_text(SWEEP)
    (root / "tiny-tuning.toml").write_text(TUNING)
    results = root / "results"
    invoke(results, "simulate", str(root / "small.toml"))
    invoke(results, "simulate", str(root / "fig6.toml"))
    invoke(results, "claims", "--trials", "10")
    invoke(results, "sweep", str(root / "tiny-misses.toml"), "--executor", "serial")
    invoke(results, "sweep", str(root / "tiny-tuning.toml"), "--executor", "serial")
    invoke(results, "replay", str(DATASET))
    invoke(results, "report", "--docs", str(root / "docs"))
    return results, root / "docs"


def report_of(results: Path) -> Path:
    store = ArtifactStore(results)
    key = store.latest("report", "all")
    assert key is not None
    return store.directory("report", "all", key)


def test_every_page_is_written_and_every_placeholder_filled(full: tuple[Path, Path]) -> None:
    results, docs = full
    index = (docs / "index.md").read_text()
    for spec in PAGES:
        text = (docs / f"{spec.name}.md").read_text()
        assert text.startswith(f"# {spec.title}\n"), spec.name
        assert "No results for this section" not in text, spec.name
        assert "{{" not in text and "{%" not in text and "{#" not in text, spec.name
        assert f"]({spec.name}.md)" in index and "not run" not in index
        for link in re.findall(r"\]\(((?:data|figures)/[^)]+)\)", text):
            assert (docs / link).is_file(), (spec.name, link)
    report = report_of(results)
    assert report.name in index
    # the report's own tables are copied as they are
    for name in ("claims", "epuck_goal", "replay_summary", "sweep_tiny-misses"):
        assert (docs / "data" / f"{name}.csv").read_bytes() == (report / f"{name}.csv").read_bytes()
    # its figures too
    assert (docs / "figures" / "fig6_epuck_paths.png").read_bytes() == (
        report / "figures" / "fig6_epuck_paths.png"
    ).read_bytes()


def lookup(docs: Path, src: Source) -> float:
    """The value ``src`` names, read afresh from the page's CSV table."""
    if src.reduce == "ratio":
        return lookup(docs, src.parts[0]) / lookup(docs, src.parts[1])
    if src.reduce == "count" and not src.column and not src.match:
        return 0.0  # no rows picked
    df = pd.read_csv(docs / "data" / f"{src.table}.csv")
    if src.reduce == "count" and not src.column:  # rows a template picked
        rows = [i for _, i in src.match]
        assert all(0 <= int(i) < len(df) for i in rows)
        return float(len(rows))
    sel = df
    for key, val in src.match:
        if key == "_row":
            sel = sel.loc[[int(val)]]
        elif key.endswith(">="):
            sel = sel[sel[key[:-2]] >= val]
        else:
            sel = sel[sel[key] == val]
    values = sel[src.column].dropna().astype(float)
    if src.reduce == "cell":
        assert len(sel) == 1, src
        return float(sel[src.column].iloc[0])
    if src.reduce == "min":
        return float(values.min())
    if src.reduce == "max":
        return float(values.max())
    if src.reduce == "count":
        return float(len(sel))
    raise AssertionError(f"unknown reduction {src.reduce}")


def printed_equals(quote: Quote, value: float) -> bool:
    """``quote.text`` is ``value`` × ``quote.scale`` rounded to the digits it prints."""
    text = quote.text
    target = value * quote.scale
    if "e" in text:
        mantissa = text.split("e")[0]
        digits = len(mantissa.split(".")[1]) if "." in mantissa else 0
        return math.isclose(float(text), target, rel_tol=0.51 * 10.0**-digits + 1e-12)
    decimals = len(text.split(".")[1]) if "." in text else 0
    return abs(float(text) - target) <= 0.5 * 10.0**-decimals * (1 + 1e-9) + 1e-12 * abs(target)


def test_every_number_of_the_prose_equals_its_table(full: tuple[Path, Path]) -> None:
    results, docs = full
    pages = render_pages(report_artifact(ArtifactStore(results), report_of(results)), str(docs))
    total = 0
    for page in pages:
        assert page.quotes, page.spec.name  # every page quotes its tables
        for q in page.quotes:
            assert printed_equals(q, lookup(docs, q.source)), (
                page.spec.name,
                q.text,
                str(q.source),
            )
            assert q.text in page.text, (page.spec.name, q.text)
        total += len(page.quotes)
    assert total > 100


#: What the templates' prose may spell with digits: equation, section and figure names, the
#: χ² notation and the names of 95 % intervals and bands, the dataset's citation.
ALLOWED = re.compile(
    r"eqs?\. \(\d+\)(-\(\d+\))?|\(\d+\)|fig\d|χ²₁?|95 %|DARS 2016|LGPL v3|\(k − 1\)|k_[lrb]"
    r"|\(3N\)|Lemma \d|Corollary \d|Cor\. \d|IV-C|sec\. [IVX]+|ψ|_95|nis_above_95|SCENARIO"
    r"|\([A-Z]\.\d+[a-z]?\)|fig\d-[a-z]+"
)


def test_the_templates_type_no_number(tmp_path: Path) -> None:
    for spec in PAGES:
        text = (TEMPLATES / f"{spec.name}.md").read_text()
        prose = re.sub(r"\{#.*?#\}|\{\{.*?\}\}|\{%.*?%\}", " ", text, flags=re.S)
        prose = ALLOWED.sub(" ", prose)
        assert not re.findall(r"\d", prose), (spec.name, re.findall(r".{20}\d.{20}", prose))


def test_a_section_without_results_is_one_line_naming_its_command(tmp_path: Path) -> None:
    (tmp_path / "small.toml").write_text(SMALL)
    results = tmp_path / "results"
    invoke(results, "simulate", str(tmp_path / "small.toml"))
    invoke(results, "report")  # the report as before ...
    before = report_of(results)
    out = invoke(results, "report", "--docs", str(tmp_path / "docs"))
    assert report_of(results) == before  # ... is found, not remade, by --docs
    assert "report all: up to date" in out
    docs = tmp_path / "docs"
    hints = {
        "filtering": "beamtrack claims",
        "epuck": "beamtrack simulate fig6",
        "sweeps": "beamtrack sweep SWEEP",
        "baseline": "beamtrack sweep fig6-tuning",
        "real-robot-data": "beamtrack replay DATASET",
    }
    for name, command in hints.items():
        title, blank, hint, *rest = (docs / f"{name}.md").read_text().split("\n")
        assert title.startswith("# ") and blank == "" and rest == [""], name
        assert f"run `{command}" in hint and f"report --docs {docs}" in hint, name
    assert "No results" not in (docs / "switching.md").read_text()
    assert "(not run: `beamtrack claims`)" in (docs / "index.md").read_text()


def test_no_results_at_all_is_exit_2_naming_the_directory(tmp_path: Path) -> None:
    results = tmp_path / "results"
    res = runner.invoke(app, ["--results", str(results), "report", "--docs", str(tmp_path / "d")])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and str(results) in lines[0] and "make reproduce" in lines[0]
    assert not (tmp_path / "d").exists()
