"""``beamtrack replay`` through typer's runner: listing, replaying, converting to a bag, and
one-line errors (exit 2) for bad dataset files."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from pipeline.io.dataset_file import load_dataset

from ..conftest import SCENARIOS
from .conftest import DATASETS, dataset_text, tracking_only_text

runner = CliRunner()


def run(*args: str):  # type: ignore[no-untyped-def]
    return runner.invoke(app, ["--scenarios", str(SCENARIOS), *args])


def test_list_and_help() -> None:
    res = run("replay", "--list")
    assert res.exit_code == 0, res.output
    rows = [ln.split() for ln in res.output.splitlines() if ln.strip()]
    names = [r[0] for r in rows]
    assert names == sorted(p.stem for p in DATASETS.glob("*.toml"))
    split = {r[0]: r[1] for r in rows}
    assert {n for n, s in split.items() if s == "development"} == {
        "random_2",
        "forward_diagonal_minus",
        "forward_x_minus_slow_3",
        "random_long",
    }
    assert {n for n, s in split.items() if s == "held-out"} == {
        "random_1",
        "forward_x_minus_slow_1",
        "forward_x_minus_slow_2",
    }
    assert {"random_1", "random_long", "forward_x_minus_slow_1"} <= set(names)
    text = " ".join(run("replay", "--help").output.split())
    assert "Reads" in text and "writes" in text


def _calibrated_on_random_runs(text: str) -> str:
    """A dataset text whose calibration runs are random_1 and random_2 only (the longest run
    takes seconds to register)."""
    return "\n".join(
        ln
        for ln in text.splitlines()
        if not (ln.startswith('    "') and "random_1" not in ln and "random_2" not in ln)
    )


def test_replay_writes_an_artifact_and_to_bag_writes_a_bag(tmp_path: Path) -> None:
    ds = tmp_path / "forward_x_minus_slow_2.toml"
    text = _calibrated_on_random_runs(dataset_text(DATASETS / "forward_x_minus_slow_2.toml"))
    text = tracking_only_text(text)
    assert 'kind = "markov-grid"' not in text and text.count("[[estimators]]") == 4
    ds.write_text(text + "\n")
    res = run("--results", str(tmp_path / "r"), "replay", str(ds))
    assert res.exit_code == 0, res.output
    art = Path(res.stdout.strip())
    assert (art / "summary.md").is_file() and (art / "log.mcap").is_file()
    assert "beam-updates" in (art / "summary.md").read_text()
    assert (art / "trajectories" / "truth.txt").is_file()
    bag = tmp_path / "run.mcap"
    res = run("replay", "forward_x_minus_slow_2", "--to-bag", str(bag))
    assert res.exit_code == 0, res.output
    assert bag.read_bytes()[:8] == b"\x89MCAP0\r\n"
    # a dataset file reading that bag replays to the same summary
    bag_ds = tmp_path / "bagged.toml"
    text = text.replace('format = "thymio-text"', 'format = "ros2-mcap"')
    text = "\n".join(
        f'path = "{bag}"' if ln.startswith("path = ") and "slow_2" in ln else ln
        for ln in text.splitlines()
        if not ln.startswith("rate = ")
    )
    bag_ds.write_text(text.replace('name = "forward_x_minus_slow_2"', 'name = "bagged"') + "\n")
    res = run("--results", str(tmp_path / "r"), "replay", str(bag_ds))
    assert res.exit_code == 0, res.output
    got = (Path(res.stdout.strip()) / "summary.csv").read_text()
    want = (art / "summary.csv").read_text().replace("forward_x_minus_slow_2", "bagged")
    assert got == want


@pytest.mark.parametrize(
    ("replace", "field", "message"),
    [
        ({"high = ": "high = 100.0"}, "sensor.high", "must be above low (250), got 100"),
        ({"cell = ": "cell = 0.025"}, "map.cell", "must be a whole number of pixels"),
        ({"step = ": "step = -1"}, "registration.step", "must be positive, got -1"),
        ({'kind = "beam-updates"': 'kind = "ukf"'}, "estimators[1].kind", "must be one of"),
        (
            {'kind = "beam-updates"': 'kind = "ekf"'},
            "estimators[1].kind",
            "now called 'beam-updates'",
        ),
        ({'kind = "odometry-only"': 'kind = "odometry"'}, "estimators[0].kind", "now called"),
        ({"format = ": 'format = "rosbag"'}, "log.format", "must be one of"),
        ({"rate = ": "rate = 10.0\ncolour = 1"}, "log.colour", "unknown field"),
        ({'path = "': 'path = "/nonexistent/run"'}, "log.path", "no such directory"),
        ({"split = ": 'split = "test"'}, "split", "must be one of development, held-out"),
        ({"split = ": ""}, "split", "missing required field"),
        ({"method = ": 'method = "per-run"'}, "calibration.method", "must be one of"),
        ({'    "': '    "nope",'}, "calibration.runs[0]", "no such dataset file"),
        ({"method = ": 'method = "fixed"'}, "calibration.offset", "missing required field"),
        ({"lag_max = 3": "lag_max = -4"}, "registration.lag_max", "at least lag_min"),
    ],
)
def test_bad_dataset_is_one_line_exit_2(
    tmp_path: Path, replace: dict[str, str], field: str, message: str
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(dataset_text(DATASETS / "random_1.toml", **replace))
    res = run("--results", str(tmp_path / "r"), "replay", str(bad))
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln]
    assert len(lines) == 1 and lines[0].startswith(f"error: {bad}: {field}: "), lines
    assert message in lines[0] and "Traceback" not in res.output
    assert not (tmp_path / "r").exists()


def test_calibration_runs_must_leave_the_scored_run_out(tmp_path: Path) -> None:
    bad = tmp_path / "random_1.toml"
    text = dataset_text(DATASETS / "random_1.toml", **{"method = ": 'method = "runs"'})
    bad.write_text(text.replace(f'"{DATASETS}/random_1.toml"', f'"{bad}"'))
    res = run("--results", str(tmp_path / "r"), "replay", str(bad))
    assert res.exit_code == 2
    assert res.stderr.strip() == (
        f"error: {bad}: calibration.runs[0]: the run scored cannot be one of its calibration "
        "runs (use leave-one-out)"
    )
    alone = tmp_path / "alone.toml"
    alone.write_text(
        text.replace('method = "runs"', 'method = "leave-one-out"').replace(
            "runs = [\n", f'runs = ["{alone}"]\nunused = [\n'
        )
    )
    res = run("--results", str(tmp_path / "r"), "replay", str(alone))
    assert res.exit_code == 2
    assert "calibration.runs: leave-one-out needs at least one run other than this" in res.stderr


def test_unknown_dataset_name_is_exit_2(tmp_path: Path) -> None:
    res = run("--results", str(tmp_path), "replay", "nope")
    assert res.exit_code == 2
    assert "no dataset of that name (known: forward_diagonal_minus" in res.stderr


@pytest.mark.parametrize(
    ("replace", "field", "message"),
    [
        (
            {"min_particles = ": "min_particles = 200000"},
            "estimators[4].recovery.min_particles",
            "must be at most particles (100000), got 200000",
        ),
        ({"seed = ": "seed = -3"}, "estimators[4].recovery.seed", "-3"),
        ({"seed = ": "seed = 1.5"}, "estimators[4].recovery.seed", "integer"),
        (
            {"max_travel = ": "max_travel = 3.0\nparticle = 5"},
            "estimators[4].recovery.particle",
            "unknown field",
        ),
        ({"hit_sigma = ": "hit_sigma = 0"}, "estimators[4].recovery.hit_sigma", "positive"),
        ({"association = ": 'association = "pda"'}, "estimators[2].association", "one of"),
        ({"extent_update = ": "extent_update = 1"}, "estimators[2].extent_update", "true or false"),
        ({"false_recovery = ": "false_recovery = -1"}, "evaluation.false_recovery", "positive"),
    ],
)
def test_bad_recovery_or_association_field_is_one_line_exit_2(
    tmp_path: Path, replace: dict[str, str], field: str, message: str
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(dataset_text(DATASETS / "random_long.toml", **replace))
    res = run("--results", str(tmp_path / "r"), "replay", str(bad))
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln]
    assert len(lines) == 1 and lines[0].startswith(f"error: {bad}: {field}: "), lines
    assert message in lines[0] and "Traceback" not in res.output


def test_odometry_only_cannot_recover(tmp_path: Path) -> None:
    text = dataset_text(DATASETS / "random_1.toml").replace(
        'kind = "odometry-only"\n', 'kind = "odometry-only"\n\n[estimators.recovery]\nseed = 1\n', 1
    )
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    res = run("--results", str(tmp_path / "r"), "replay", str(bad))
    assert res.exit_code == 2
    assert res.stderr.strip().startswith(f"error: {bad}: estimators[0].recovery: odometry-only")


@pytest.mark.parametrize(
    ("replace", "field", "message"),
    [
        ({"unknown_start = ": "unknown_start = 1"}, "estimators[5].unknown_start", "true or false"),
        ({"headings = ": "headings = 2"}, "estimators[4].markov.headings", "2"),
        ({"sigma_obs = ": "sigma_obs = 0"}, "estimators[4].markov.sigma_obs", "positive"),
        ({"confident = ": "confident = 0.2\nconfidant = 1"}, "estimators[4].markov.confidant", ""),
        (
            {'kind = "markov-grid"': 'kind = "beam-updates"'},
            "estimators[4].markov",
            "only a markov-grid has one",
        ),
        (
            {"track = ": "track = false"},
            "estimators[5].recovery.lost_travel",
            "needs track = true",
        ),
        ({"lost_crossings = ": "lost_crossings = 0"}, "estimators[5].recovery.lost_crossings", "1"),
        (
            {"initial_particles = ": "initial_particles = 3000000"},
            "estimators[5].recovery.initial_particles",
            "at most 2000000",
        ),
        (
            {"lost_colour_likelihood = ": "lost_colour_likelihood = 1.5"},
            "estimators[5].recovery.lost_colour_likelihood",
            "1.5",
        ),
    ],
)
def test_bad_global_localization_field_is_one_line_exit_2(
    tmp_path: Path, replace: dict[str, str], field: str, message: str
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(dataset_text(DATASETS / "random_1.toml", **replace))
    res = run("--results", str(tmp_path / "r"), "replay", str(bad))
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln]
    assert len(lines) == 1 and lines[0].startswith(f"error: {bad}: {field}"), lines
    assert message in lines[0] and "Traceback" not in res.output


def test_an_unknown_start_needs_the_search(tmp_path: Path) -> None:
    text = dataset_text(DATASETS / "random_1.toml")
    text = text.replace(
        'name = "beam-updates"\nkind = "beam-updates"\n',
        'name = "beam-updates"\nkind = "beam-updates"\nunknown_start = true\n',
    )
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    res = run("--results", str(tmp_path / "r"), "replay", str(bad))
    assert res.exit_code == 2
    assert res.stderr.strip() == (
        f"error: {bad}: estimators[1].unknown_start: an unknown start needs the"
        " [estimators.recovery] search"
    )


def test_the_shipped_global_estimators_parse() -> None:
    ds = load_dataset(DATASETS / "random_long.toml")
    by = {e.name: e for e in ds.estimators}
    glob = by["beam-updates-global"]
    assert glob.unknown_start and glob.recovery is not None
    assert glob.recovery.track and glob.recovery.model.particles == 30000
    assert glob.recovery.model.initial_particles == 60000
    assert glob.recovery.lost_travel == 0.02 and glob.recovery.lost_crossings == 3
    recovering = by["beam-updates-recovery"].recovery
    assert recovering is not None and not recovering.track  # the default
    grid = by["markov-grid"]
    assert grid.kind == "markov-grid" and grid.markov is not None
    assert grid.markov.headings == 36 and grid.markov.prob_uniform == 0.1
    assert not by["beam-updates"].unknown_start
