"""The command line through typer's test runner: exit codes, messages, files written."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app

from ..conftest import SCENARIOS

runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args))


def test_help_of_every_command_says_what_it_reads_and_writes() -> None:
    for cmd in (
        ["optimize"],
        ["simulate"],
        ["report"],
        ["reproduce"],
        ["scenario", "build"],
        ["scenario", "validate"],
        ["scenario", "list"],
        ["scenario", "show"],
        ["artifacts", "verify"],
        ["artifacts", "list"],
        ["sweep"],
        ["check-reference"],
        ["claims"],
        ["replay"],
    ):
        res = run(*cmd, "--help")
        assert res.exit_code == 0, res.output
        text = " ".join(res.output.split())
        assert "Reads" in text and "writes" in text, (cmd, text)


def test_scenario_list_and_show() -> None:
    res = run("--scenarios", str(SCENARIOS), "scenario", "list")
    assert res.exit_code == 0
    assert "fig3" in res.output and "fig6" in res.output
    assert re.search(r"fig6-noise +7 points", res.output)
    assert re.search(r"fig7-markings +5 points", res.output)
    res = run("--scenarios", str(SCENARIOS), "scenario", "show", "fig3")
    assert res.exit_code == 0
    assert json.loads(res.output)["trajectory"]["sequence"] == ["C", "A", "B", "C"]


def test_validate_ok_and_bad(tmp_path: Path) -> None:
    res = run("scenario", "validate", *map(str, sorted(SCENARIOS.glob("*.toml"))))
    assert res.exit_code == 0
    assert res.output.count("ok:") == len(list(SCENARIOS.glob("*.toml"))) >= 6
    bad = tmp_path / "bad.toml"
    bad.write_text('[simulation]\ndt = 0.1\nduration = -1\n[trajectory]\nkind = "line"\n')
    res = run("scenario", "validate", str(bad))
    assert res.exit_code == 2
    lines = [ln for ln in res.stderr.splitlines() if ln]
    assert lines == [f"error: {bad}: simulation.duration: must be positive, got -1"]
    assert "Traceback" not in res.output


def test_bad_input_to_a_stage_is_exit_2_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('landmarks = [ { name = "A", x = 0, y = "north" } ]\n')
    res = run("--results", str(tmp_path / "r"), "simulate", str(bad))
    assert res.exit_code == 2
    assert res.stderr.strip() == f"error: {bad}: landmarks[0].y: expected a number, got a string"
    assert not (tmp_path / "r").exists()  # nothing half-written


def test_unknown_scenario_name_is_exit_2(tmp_path: Path) -> None:
    res = run("--scenarios", str(SCENARIOS), "--results", str(tmp_path), "optimize", "nope")
    assert res.exit_code == 2
    assert res.stderr.startswith("error: nope: <name>: no scenario of that name")


def test_missing_schedule_is_a_clear_error(tmp_path: Path) -> None:
    f = tmp_path / "line.toml"
    body = (
        'landmarks = [ { name = "A", x = 1, y = 1 } ]\n[trajectory]\nkind = "line"\n'
        "start = [0, 0]\nheading = 0\nspeed = 1\n[simulation]\ndt = 0.1\nduration = 2\n"
    )
    f.write_text(body + '[optimize]\nmethod = "times"\n')
    res = run("--results", str(tmp_path / "r"), "optimize", str(f))
    assert res.exit_code == 2
    assert res.stderr.strip() == f"error: {f}: optimize.method: 'times' needs a [schedule] table"
    f.write_text(body)  # the default method, the heuristic, needs two landmarks
    res = run("--results", str(tmp_path / "r"), "optimize", str(f))
    assert res.exit_code == 2
    assert "landmarks: the heuristic needs at least two landmarks" in res.stderr


def test_other_failure_is_exit_1_without_traceback(tmp_path: Path) -> None:
    # report with no simulate artifacts: nothing to report
    res = run("--results", str(tmp_path / "empty"), "report")
    assert res.exit_code == 1
    assert res.stderr.startswith("error: nothing to report")
    assert "Traceback" not in res.output


def test_debug_shows_the_traceback(tmp_path: Path) -> None:
    res = run("--debug", "--results", str(tmp_path / "empty"), "report")
    assert res.exit_code == 1
    assert res.exception is not None


def test_stages_then_verify_and_list(tmp_path: Path, small_scenario: Path) -> None:
    r = str(tmp_path / "r")
    res = run("--results", r, "simulate", str(small_scenario))
    assert res.exit_code == 0, res.output
    assert "simulate small: wrote" in res.stderr
    res = run("--results", r, "simulate", str(small_scenario))
    assert "up to date" in res.stderr
    res = run("--results", r, "report", str(small_scenario))
    assert res.exit_code == 0, res.output
    assert (tmp_path / "r" / "report.md").is_file()
    res = run("--results", r, "artifacts", "list")
    assert res.exit_code == 0 and res.output.count("complete") == 4
    res = run("--results", r, "artifacts", "verify")
    assert res.exit_code == 0 and "ok: 4 artifact(s)" in res.output
    sched = next((tmp_path / "r" / "optimize" / "small").glob("*/schedule.json"))
    sched.write_text(sched.read_text().replace("given", "gives"))
    res = run("--results", r, "artifacts", "verify")
    assert res.exit_code == 1
    assert "schedule.json: SHA-256 mismatch" in res.stderr


@pytest.mark.parametrize("opt", ["--seeds", "--seed"])
def test_bad_option_values_are_usage_errors(opt: str, small_scenario: Path) -> None:
    res = run("simulate", str(small_scenario), opt, "-1")
    assert res.exit_code == 2


def test_filtering_command_writes_claims(tmp_path: Path) -> None:
    res = run("--results", str(tmp_path), "claims", "--trials", "10", "--seed", "4")
    assert res.exit_code == 0, res.output
    claims = next((tmp_path / "claims" / "sec3").glob("*/claims.csv"))
    assert "Lemma 2" in claims.read_text()


def test_parallel_reproduce_reports_a_bad_scenario_as_exit_2(tmp_path: Path) -> None:
    import pickle

    from pipeline.errors import InputError

    err = pickle.loads(pickle.dumps(InputError("f.toml", "a.b", "bad")))
    assert (err.source, err.field, err.message) == ("f.toml", "a.b", "bad")
    scen = tmp_path / "scen"
    scen.mkdir()
    (scen / "bad.toml").write_text("[simulation]\ndt = 1\n")
    res = run(
        "--scenarios", str(scen), "--results", str(tmp_path / "r"), "reproduce", "--workers", "2"
    )
    assert res.exit_code == 2
    assert "bad.toml: simulation.duration: missing required field" in res.stderr
    assert not (tmp_path / "r").exists()


def test_threads_option_sets_the_engines_threads_here_and_in_workers(
    small_scenario: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``--threads N`` is what every Monte Carlo run of the command uses, in this process and
    (through the environment they inherit) in the worker processes it starts; below one it is a
    usage error."""
    from pipeline.sim.threads import THREADS_ENV, threads

    monkeypatch.delenv(THREADS_ENV, raising=False)  # restored after the test
    res = run("--threads", "3", "scenario", "validate", str(small_scenario))
    assert res.exit_code == 0, res.output
    assert os.environ[THREADS_ENV] == "3" and threads() == 3
    res = run("--threads", "0", "scenario", "validate", str(small_scenario))
    assert res.exit_code == 2 and "--threads" in res.output
