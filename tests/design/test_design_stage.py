"""``beamtrack design`` through typer's runner: the artifact, the design sweep, design files and
one-line errors."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from cli.main import app
from pipeline.artifacts import ArtifactStore
from pipeline.design.request import DesignRequest
from pipeline.io.design_file import load_design
from pipeline.io.scenario import load_scenario
from pipeline.stages.design_sweep import DesignTask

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
            "layout-beam-updates.toml",
            "layout-self-calibrating.toml",
            "figures/layout-beam-updates.png",
            "figures/history-self-calibrating.png",
            "history.csv",
            "layouts.csv",
            "paired.csv",
            "ranking.csv",
            "runs.csv",
            "series.csv",
            "figures/covariance.png",
        ):
            assert (art / name).is_file(), name
        summary = json.loads(d.read_text())
        k = summary["markings"]
        # one layout per filter designed for, each validated with both filters
        assert summary["filters"] == ["beam-updates", "self-calibrating"]
        table = pd.read_csv(art / "layouts.csv", keep_default_na=False)
        made = table[table["designed_for"] != ""]
        assert sorted(
            zip(made["layout"], made["designed_for"], made["condition"], strict=True)
        ) == [
            ("designed-beam-updates", "beam-updates", "beam-updates"),
            ("designed-beam-updates", "beam-updates", "self-calibrating"),
            ("designed-self-calibrating", "self-calibrating", "beam-updates"),
            ("designed-self-calibrating", "self-calibrating", "self-calibrating"),
        ]
        # a layout's objective under its own filter is the search's score
        own = made[made["designed_for"] == made["condition"]].set_index("designed_for")
        for f, obj in summary["objective_m"].items():
            assert own.loc[f, "objective_m"] == pytest.approx(obj["designed"], rel=1e-9)
        pairs = {(r["designed_for"], r["condition"]) for r in summary["designed_vs_scenario"]}
        assert len(pairs) == 4
        assert set(summary["spearman"]) == {"beam-updates", "self-calibrating"}
        # the layout pastes into a scenario file: the scenario with these beams reads back
        text = (tiny_world / "tinypuck.toml").read_text().split("beams = [")[0]
        rest = (tiny_world / "tinypuck.toml").read_text().split("]\n[robot]", 1)[1]
        pasted = tmp_path / f"pasted{k}.toml"
        layout = (art / "layout-beam-updates.toml").read_text()
        pasted.write_text(text + "\n[robot]" + rest + "\n" + layout)
        beams = load_scenario(pasted).beams
        assert len(beams) == k
    sweep = list((results / "design-sweep" / "tinypuck").glob("*/needed.csv"))
    assert len(sweep) == 1 and (sweep[0].parent / "figures" / "markings.png").is_file()
    needed = pd.read_csv(sweep[0])
    assert set(zip(needed["designed_for"], needed["condition"], strict=True)) == {
        (f, c)
        for f in ("beam-updates", "self-calibrating")
        for c in ("beam-updates", "self-calibrating")
    }
    # latest names the largest K, whichever finished last
    by_k = {json.loads(d.read_text())["markings"]: d.parent.name for d in designs}
    assert (results / "design" / "tinypuck" / "latest").read_text().strip() == by_k[2]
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
    # the report's design section: the K needed, the RMS against K, every K's paired rows
    sim = ("--results", str(results), "--scenarios", str(tiny_world), "simulate", "tinypuck")
    assert run(*sim, "--seeds", "2").exit_code == 0  # a report is over scenarios
    res = run("--results", str(results), "report")
    assert res.exit_code == 0, res.output
    text = (results / "report.md").read_text()
    assert "## Where to put the markings" in text and "design_tinypuck_markings.png" in text
    store = ArtifactStore(results)
    key = store.latest("report", "all")
    assert key is not None
    report = store.directory("report", "all", key)
    assert (report / "design_tinypuck_needed.csv").read_bytes() == sweep[0].read_bytes()
    paired = pd.read_csv(report / "design_tinypuck_paired.csv")
    assert sorted(set(paired["markings"])) == [1, 2] and (paired["against"] == "scenario").all()
    assert len(paired) == 2 * 2 * 2  # per K: each filter's layout, run with each filter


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
        (["--markings", "2", "--objective", "mc"], "--objective: expected one of auto, linear"),
        (["--markings", "2", "--objective", "sampled", "--design-robots", "1"], "--design-robots"),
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
        ('scenario = "fig6"\nmarkings = [3]\n[search]\nobjective = "mc"\n', "search.objective"),
        ('scenario = "fig6"\nmarkings = [3]\n[search]\nobjective = 1\n', "search.objective"),
        ('scenario = "fig6"\nmarkings = [3]\n[search]\nrobots = 1\n', "search.robots"),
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


def test_latest_is_the_largest_k_whichever_finished_last(
    tiny_world: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """K values on an executor finish in any order; ``design/NAME/latest`` is the largest K's
    design once all are done (here the executor delivers them in reverse)."""
    from pipeline.artifacts import ArtifactStore
    from pipeline.stages import design_sweep as stage
    from pipeline.stages.context import StageContext, StageResult
    from pipeline.sweeps import executors

    ctx = StageContext(ArtifactStore(tmp_path / "results", []))

    def stand_in(task: DesignTask) -> StageResult:  # an artifact for the task's K, at once
        k = task.request.markings[0]
        key = f"{k:064x}"
        with ctx.store.open(stage.STAGE, "tinypuck", key) as w:
            w.write_json("design.json", {"markings": k})
            path = ctx.store.commit(w, params={"k": k}, inputs={}, seed=0)
        return StageResult(stage.STAGE, "tinypuck", key, path, False)

    def in_reverse(tasks, run, executor, deliver, describe):  # type: ignore[no-untyped-def]
        for task in reversed(tasks):
            deliver(task, run(task))

    monkeypatch.setattr(stage, "run_design_task", stand_in)
    monkeypatch.setattr(executors, "run_tasks", in_reverse)
    monkeypatch.setattr(stage, "write_sweep", lambda *a: None)
    results, _ = stage.design_over_markings(
        ctx, tiny_world / "tinypuck.toml", DesignRequest(markings=(1, 3, 2)), executor=object()
    )
    assert [r.key for r in results] == [f"{k:064x}" for k in (1, 3, 2)]
    assert ctx.store.latest(stage.STAGE, "tinypuck") == f"{3:064x}"


def test_the_filter_field_takes_a_name_or_names(tmp_path: Path) -> None:
    path = tmp_path / "designs" / "one.toml"
    path.parent.mkdir()
    path.write_text('scenario = "fig6"\nmarkings = [3]\nfilter = "beam-updates"\n')
    assert load_design(path).request.filters == ("beam-updates",)
    path.write_text('scenario = "fig6"\nmarkings = [3]\nfilter = ["self-calibrating"]\n')
    assert load_design(path).request.filters == ("self-calibrating",)
    path.write_text('scenario = "fig6"\nmarkings = [3]\n')
    assert load_design(path).request.filters == ("beam-updates", "self-calibrating")


@pytest.mark.slow
def test_a_sampled_design_records_its_objective(tiny_world: Path, tmp_path: Path) -> None:
    results = tmp_path / "results"
    args = ["design", "tinypuck", "--markings", "1", "--filter", "beam-updates", *FAST]
    base = ("--results", str(results), "--scenarios", str(tiny_world))
    # no random layouts: a rank correlation over two layouts or fewer has no p-value (null)
    extra = ["--objective", "sampled", "--design-robots", "2", "--random-layouts", "0"]
    res = run(*base, *args, *extra)
    assert res.exit_code == 0, res.output
    (art,) = [Path(p).parent for p in (results / "design" / "tinypuck").glob("*/design.json")]
    summary = json.loads((art / "design.json").read_text())
    assert summary["search_objective"] == "sampled"
    sampled = summary["sampled_m"]["beam-updates"]
    assert sampled["robots"] == 2 and sampled["designed"] > 0.0
    history = pd.read_csv(art / "history.csv")
    assert list(dict.fromkeys(history["objective"])) == ["linear", "sampled"]
    assert "Monte Carlo RMS" in (art / "layout-beam-updates.toml").read_text()
    # the linear design is another artifact (the objective is in the key)
    assert run(*base, *args).exit_code == 0
    assert len(list((results / "design" / "tinypuck").glob("*/design.json"))) == 2


def test_the_layout_space_keeps_clear_of_the_start_sensors() -> None:
    """Every K's markings keep half a marking's width from the ground sensors at the planned
    path's start (no sensor starts on a marking)."""
    from pipeline.design.crossings import start_sensors
    from pipeline.design.layouts import Box
    from pipeline.design.nominal import nominal_path
    from pipeline.stages.design import layout_space

    from .conftest import short_config

    cfg = short_config(50)
    pose = nominal_path(cfg).pose
    space = layout_space(DesignRequest(markings=(2,)), 2, Box(-0.4, 0.4, -0.4, 0.4), cfg, pose)
    assert space.clear_of == start_sensors(pose, cfg.params.sensor_offsets())
    assert len(space.clear_of) == cfg.params.sensor_offsets().shape[0]
    assert space.clearance == 0.5 * cfg.width > 0.0
