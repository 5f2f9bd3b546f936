"""The sweep stage: identical tables whatever the executor, workers and chunk size; resuming
after a failure; agreement with the simulate stage; the report section."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

import pipeline.stages.sweep as sweep_stage
from cli.main import app
from pipeline.artifacts import ArtifactStore
from pipeline.sweeps.chunks import ChunkTask, run_chunk

from ..conftest import TINY_SWEEP, TINYPUCK

# Its module-scoped fixtures are computed once: every test of the module on one worker.
pytestmark = pytest.mark.xdist_group("stages.test_sweep")

runner = CliRunner()
TABLES = ("runs.csv", "summary.csv", "paired.csv", "points.csv")


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(world directory, results) of one serial run of the tiny sweep, shared by the tests."""
    root = tmp_path_factory.mktemp("sweep-serial-run")
    world = root / "world"
    world.mkdir()
    (world / "tinypuck.toml").write_text(TINYPUCK)
    (world / "tiny-sweep.toml").write_text(TINY_SWEEP)
    run_sweep(root / "results", world / "tiny-sweep.toml", "--executor", "serial")
    return world, root / "results"


def sweep_dir(results: Path, name: str = "tiny-sweep") -> Path:
    store = ArtifactStore(results)
    key = store.latest("sweep", name)
    assert key is not None
    return store.directory("sweep", name, key)


def run_sweep(results: Path, sweep: Path, *extra: str) -> str:
    res = runner.invoke(app, ["--results", str(results), "sweep", str(sweep), *extra])
    assert res.exit_code == 0, res.output
    return res.output


@pytest.mark.slow
def test_tables_are_identical_whatever_the_executor_and_chunking(
    serial_run: tuple[Path, Path], tmp_path: Path
) -> None:
    world, serial = serial_run
    sweep = world / "tiny-sweep.toml"
    variants = {
        "processes-2x3": ("--executor", "processes", "--workers", "2", "--chunk", "3"),
        "dask-local-2x12": ("--executor", "dask", "--workers", "2", "--chunk", "12"),
    }
    dirs = {"serial-5": sweep_dir(serial)}
    for name, opts in variants.items():
        run_sweep(tmp_path / name, sweep, *opts)
        dirs[name] = sweep_dir(tmp_path / name)
    first = dirs["serial-5"]
    runs = pd.read_csv(first / "runs.csv")
    assert len(runs) == 4 * 3 * 12  # points × conditions × seeds
    for name, d in dirs.items():
        assert d.name == first.name, name  # the same artifact key
        for table in TABLES:
            assert (d / table).read_bytes() == (first / table).read_bytes(), (name, table)
    n_chunks = {
        name: len(list((d.parents[2] / "sweep-chunks" / "tiny-sweep").glob("*/manifest.json")))
        for name, d in dirs.items()
    }
    assert n_chunks == {"serial-5": 12, "processes-2x3": 16, "dask-local-2x12": 4}


def test_without_markings_every_condition_agrees_and_odometry_ignores_markings(
    serial_run: tuple[Path, Path],
) -> None:
    runs = pd.read_csv(sweep_dir(serial_run[1]) / "runs.csv")
    assert list(dict.fromkeys(runs["condition"])) == [
        "odometry-only",
        "beam-updates",
        "self-calibrating",
    ]
    metric = "estimate_rms_m"
    none = runs[runs["beams"] == 0]
    odo = none[none["condition"] == "odometry-only"].set_index(["point", "seed"])[metric]
    for cond in ("beam-updates", "self-calibrating"):  # no update: nominal ratios, dead reckoning
        kf = none[none["condition"] == cond].set_index(["point", "seed"])[metric]
        pd.testing.assert_series_equal(odo, kf.rename(metric), check_names=False)
    odometry = runs[runs["condition"] == "odometry-only"].pivot_table(
        index="seed", columns="point", values=metric
    )
    assert (odometry.max(axis=1) - odometry.min(axis=1)).max() == 0.0  # common random numbers
    with_beams = runs[(runs["beams"] == 2) & (runs["sensor.miss_probability"] == 0.0)]
    gain = with_beams.pivot_table(index="seed", columns="condition", values=metric)
    assert (gain["odometry-only"] > gain["beam-updates"]).mean() > 0.5


def test_a_point_equal_to_the_base_repeats_the_simulate_stage(
    tiny_world: Path, tmp_path: Path
) -> None:
    results = tmp_path / "r"
    sweep = tiny_world / "base.toml"
    sweep.write_text('base = "tinypuck.toml"\nchunk = 4\n[[points]]\nlabel = "base"\n')
    run_sweep(results, sweep, "--executor", "serial")
    res = runner.invoke(
        app, ["--results", str(results), "simulate", str(tiny_world / "tinypuck.toml")]
    )
    assert res.exit_code == 0, res.output
    store = ArtifactStore(results)
    sim = store.directory("simulate", "tinypuck", store.latest("simulate", "tinypuck") or "")
    a = pd.read_csv(sim / "runs.csv").drop(columns=["scenario"])
    b = pd.read_csv(sweep_dir(results, "base") / "runs.csv")
    b = b.drop(columns=["point", "point_label", "scenario"])
    key = ["condition", "seed"]
    pd.testing.assert_frame_equal(
        a.sort_values(key).reset_index(drop=True), b.sort_values(key).reset_index(drop=True)
    )


def test_a_failing_chunk_is_named_and_a_rerun_computes_only_the_missing_ones(
    serial_run: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sweep = serial_run[0] / "tiny-sweep.toml"

    def broken(task: ChunkTask) -> pd.DataFrame:
        if task.point == 2 and task.start == 5:
            raise RuntimeError("simulated fault")
        return run_chunk(task)

    results = tmp_path / "r"
    monkeypatch.setattr(sweep_stage, "run_chunk", broken)
    res = runner.invoke(
        app,
        ["--results", str(results), "sweep", str(sweep), "--executor", "serial", "--retries", "1"],
    )
    assert res.exit_code == 1
    lines = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and "Traceback" not in res.output
    assert "chunk tiny-sweep point 2 seeds 5-9 failed after 2 attempts" in lines[0]
    assert "RuntimeError: simulated fault" in lines[0]
    stored = list((results / "sweep-chunks" / "tiny-sweep").glob("*/manifest.json"))
    assert len(stored) == 7  # points 0 and 1 (3 chunks each) and point 2's first chunk
    assert not (results / "sweep" / "tiny-sweep").exists() or not list(
        (results / "sweep" / "tiny-sweep").glob("*/manifest.json")
    )
    monkeypatch.undo()
    out = run_sweep(results, sweep, "--executor", "serial")
    assert "12 chunks (7 stored), computing 5" in out
    for table in TABLES:
        assert (sweep_dir(results) / table).read_bytes() == (
            sweep_dir(serial_run[1]) / table
        ).read_bytes()


def test_more_seeds_reuse_the_stored_chunks(
    serial_run: tuple[Path, Path], tiny_world: Path, tmp_path: Path
) -> None:
    results = tmp_path / "r"
    shutil.copytree(serial_run[1], results)  # 12 seeds in chunks of 5
    sweep = tiny_world / "tiny-sweep.toml"
    sweep.write_text(sweep.read_text().replace("seeds = 12", "seeds = 15"))
    out = run_sweep(results, sweep, "--executor", "serial")
    # per point: 0-4 and 5-9 reused; 10-14 new
    assert "12 chunks (8 stored), computing 4" in out
    assert len(pd.read_csv(sweep_dir(results) / "runs.csv")) == 4 * 3 * 15


def test_dry_run_validates_and_writes_nothing(tiny_world: Path, tmp_path: Path) -> None:
    results = tmp_path / "r"
    res = runner.invoke(
        app, ["--results", str(results), "sweep", str(tiny_world / "tiny-sweep.toml"), "--dry-run"]
    )
    assert res.exit_code == 0 and "4 points" in res.output and "beams" in res.output
    assert not results.exists()


def test_a_bad_point_stops_everything_before_running(tiny_world: Path, tmp_path: Path) -> None:
    bad = tiny_world / "bad.toml"
    bad.write_text(
        'base = "tinypuck.toml"\n[[axes]]\npath = "sensor.miss_probability"\n'
        "values = [0.0, 0.2, 2.0]\n"
    )
    results = tmp_path / "r"
    res = runner.invoke(app, ["--results", str(results), "sweep", str(bad)])
    assert res.exit_code == 2
    assert res.output.strip().startswith("error: ") and len(res.output.strip().splitlines()) == 1
    assert f"{bad}: axes[0].values[2]" in res.output and "at most 1" in res.output
    assert not results.exists()


def test_the_report_includes_the_sweep(serial_run: tuple[Path, Path], tmp_path: Path) -> None:
    results = tmp_path / "r"
    shutil.copytree(serial_run[1], results)
    tiny_world = serial_run[0]
    res = runner.invoke(
        app, ["--results", str(results), "simulate", str(tiny_world / "tinypuck.toml")]
    )
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["--results", str(results), "report"])
    assert res.exit_code == 0, res.output
    text = (results / "report.md").read_text()
    assert "Parameter sweeps" in text and "sweep_tiny-sweep" in text
    assert "tiny-sweep-beams.png" in text and "tiny-sweep-sensor.miss_probability.png" in text


@pytest.mark.slow
def test_a_running_dask_cluster_given_by_address_gives_the_same_tables(
    serial_run: tuple[Path, Path], tmp_path: Path
) -> None:
    import logging

    from distributed import LocalCluster

    world, serial = serial_run
    with LocalCluster(
        n_workers=2, threads_per_worker=1, dashboard_address=None, silence_logs=logging.ERROR
    ) as cluster:
        address = cluster.scheduler_address
        out = run_sweep(
            tmp_path / "r", world / "tiny-sweep.toml", "--executor", "dask", "--scheduler", address
        )
    assert f"dask at {address}" in out
    for table in TABLES:
        assert (sweep_dir(tmp_path / "r") / table).read_bytes() == (
            sweep_dir(serial) / table
        ).read_bytes()


def test_a_bad_scheduler_is_one_line_exit_1(serial_run: tuple[Path, Path], tmp_path: Path) -> None:
    res = runner.invoke(
        app,
        [
            "--results",
            str(tmp_path / "r"),
            "sweep",
            str(serial_run[0] / "tiny-sweep.toml"),
            "--executor",
            "dask",
            "--scheduler",
            "nonsense://nowhere",
        ],
    )
    assert res.exit_code == 1
    errors = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and "cannot reach the dask scheduler nonsense://nowhere" in errors[0]
    assert "Traceback" not in res.output
    res = runner.invoke(
        app, ["sweep", str(serial_run[0] / "tiny-sweep.toml"), "--scheduler", "tcp://h:1"]
    )
    assert res.exit_code == 2 and "needs --executor dask" in res.output


def test_progress_is_reported_over_chunks(tiny_world: Path, tmp_path: Path) -> None:
    from pipeline.io.sweep_file import load_sweep
    from pipeline.stages.context import StageContext
    from pipeline.stages.sweep import run_sweep as run_sweep_stage
    from pipeline.sweeps.executors import ExecutorSpec

    from ..conftest import SCENARIOS

    calls: list[tuple[str, int, int]] = []
    ctx = StageContext(
        ArtifactStore(tmp_path / "r"),
        echo=lambda m: None,
        progress=lambda d, done, total: calls.append((d, done, total)),
    )
    sweep = load_sweep(tiny_world / "tiny-sweep.toml", SCENARIOS)
    run_sweep_stage(ctx, dataclasses.replace(sweep, chunk=6), ExecutorSpec("serial"))
    assert calls == [("sweep tiny-sweep", i, 8) for i in range(9)]


def test_distinct_schedules_are_computed_by_the_workers(
    tiny_world: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Points that change the schedule (x_d's radius) get their schedules from the executor's
    workers: with planning broken in this process, a serial run fails and a run on worker
    processes (which import it afresh) succeeds, with one schedule per radius."""
    import pipeline.stages.optimize as optimize_stage

    sweep = tiny_world / "radius.toml"
    sweep.write_text(
        'base = "tinypuck.toml"\nseeds = 2\nchunk = 2\n'
        '[[axes]]\npath = "trajectory.radius"\nvalues = [0.15, 0.12]\n'
    )

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("planning in the parent process")

    monkeypatch.setattr(optimize_stage, "plan_schedule", broken)
    res = runner.invoke(
        app,
        ["--results", str(tmp_path / "serial"), "sweep", str(sweep), "--executor", "serial"],
    )
    assert res.exit_code != 0 and "optimize tinypuck failed" in res.output
    out = run_sweep(tmp_path / "r", sweep, "--executor", "processes", "--workers", "1")
    assert "computing 2 schedules (processes, 1)" in out
    store = ArtifactStore(tmp_path / "r")
    assert len(list((tmp_path / "r" / "optimize" / "tinypuck").glob("*/manifest.json"))) == 2
    runs = pd.read_csv(sweep_dir(tmp_path / "r", "radius") / "runs.csv")
    assert sorted(runs["point"].unique()) == [0, 1]
    assert store.latest("sweep", "radius") is not None
