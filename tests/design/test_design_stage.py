"""``beamtrack design`` through typer's runner: the artifact, the design sweep, design files and
one-line errors."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from pipeline.design.request import DesignRequest
from pipeline.io.design_file import load_design
from pipeline.io.scenario import load_scenario
from pipeline.stages.design import DesignTask

from ..conftest import SCENARIOS, SMALL

runner = CliRunner()
FAST = ["--restarts", "1", "--generations", "2", "--validate-seeds", "3", "--random-layouts", "2"]


def run(*args: str):  # type: ignore[no-untyped-def]
    return runner.invoke(app, list(args))


@pytest.mark.slow
def test_design_writes_a_layout_to_paste_and_a_sweep(tiny_world: Path, tmp_path: Path) -> None:
    results = tmp_path / "results"
    res = run(
        "--results",
        str(results),
        "--scenarios",
        str(tiny_world),
        "design",
        "tinypuck",
        "--markings",
        "1-2",
        *FAST,
    )
    assert res.exit_code == 0, res.output
    designs = sorted((results / "design" / "tinypuck").glob("*/design.json"))
    assert len(designs) == 2
    for d in designs:
        art = d.parent
        for name in (
            "layout.toml",
            "history.csv",
            "layouts.csv",
            "paired.csv",
            "ranking.csv",
            "runs.csv",
            "series.csv",
            "figures/layout.png",
            "figures/covariance.png",
        ):
            assert (art / name).is_file(), name
        summary = json.loads(d.read_text())
        k = summary["markings"]
        # the layout pastes into a scenario file: the scenario with these beams reads back
        text = (tiny_world / "tinypuck.toml").read_text().split("beams = [")[0]
        rest = (tiny_world / "tinypuck.toml").read_text().split("]\n[robot]", 1)[1]
        pasted = tmp_path / f"pasted{k}.toml"
        pasted.write_text(text + "\n[robot]" + rest + "\n" + (art / "layout.toml").read_text())
        beams = load_scenario(pasted).beams
        assert len(beams) == k
    sweep = list((results / "design-sweep" / "tinypuck").glob("*/needed.csv"))
    assert len(sweep) == 1 and (sweep[0].parent / "figures" / "markings.png").is_file()
    again = run(
        "--results",
        str(results),
        "--scenarios",
        str(tiny_world),
        "design",
        "tinypuck",
        "--markings",
        "1-2",
        *FAST,
    )
    assert again.exit_code == 0 and "up to date" in again.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--markings", "0"], "--markings: must be at least 1"),
        (["--markings", "x"], "--markings: expected K"),
        (["--markings", "3", "--min-angle", "80"], "--min-angle"),
        (["--markings", "2", "--floor", "0,0,0,1"], "--floor: the floor has no area"),
        (["--markings", "2", "--kind", "segment"], "--max-length"),
        (["--markings", "2", "--filter", "odometry-only"], "--filter"),
        (["--markings", "2", "--filter", "nope"], "unknown condition"),
        ([], "--markings: missing"),
    ],
)
def test_bad_input_is_one_line_exit_2(
    tiny_world: Path, tmp_path: Path, args: list[str], message: str
) -> None:
    results = tmp_path / "results"
    res = run(
        "--results", str(results), "--scenarios", str(tiny_world), "design", "tinypuck", *args
    )
    assert res.exit_code == 2, res.output
    line = res.output.strip()
    assert "\n" not in line and line.startswith("error:") and message in line
    assert not (results / "design").exists()


def test_a_unicycle_scenario_is_refused(tmp_path: Path) -> None:
    small = tmp_path / "small.toml"
    small.write_text(SMALL)
    res = run("--results", str(tmp_path / "r"), "design", str(small), "--markings", "1")
    assert res.exit_code == 2 and "needs an e-puck scenario" in res.output


def test_the_shipped_design_files_read(tmp_path: Path) -> None:
    for path in sorted((SCENARIOS / "designs").glob("*.toml")):
        d = load_design(path)
        assert (SCENARIOS / f"{d.scenario}.toml").is_file()
        assert d.request.markings == (1, 2, 3, 4, 5, 6)


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ('scenario = "fig6"\nmarkings = 0\n', "markings"),
        ('scenario = "fig6"\nmarkings = [3]\nfloor = [1, 0, 0, 1]\n', "floor"),
        ('scenario = "fig6"\nmarkings = [3]\nmin_angle = 80.0\n', "min_angle"),
        ('scenario = "fig6"\nmarkings = [3]\n[search]\nrestarts = 0\n', "search.restarts"),
        ('scenario = "fig6"\nmarkings = [3]\ncolour = "red"\n', "colour"),
        ('scenario = "fig6"\nmarkings = [3]\n[validation]\nseedz = 3\n', "validation.seedz"),
    ],
)
def test_bad_design_files_name_the_file_and_field(tmp_path: Path, text: str, field: str) -> None:
    path = tmp_path / "designs" / "bad.toml"
    path.parent.mkdir()
    path.write_text(text)
    from pipeline.errors import InputError

    with pytest.raises(InputError) as err:
        load_design(path)
    assert err.value.source == str(path) and err.value.field == field


def test_design_tasks_cross_process_boundaries(tmp_path: Path) -> None:
    task = DesignTask(tmp_path, SCENARIOS / "fig6.toml", DesignRequest(markings=(2,)), ("x",))
    assert pickle.loads(pickle.dumps(task)) == task
    assert task.describe() == "design fig6 K=2"
