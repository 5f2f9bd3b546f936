"""Kill a real ``beamtrack`` process (SIGKILL) at random points of each stage, rerun, compare.

Two kinds of kill per stage: at a random moment of the run, and in the middle of the k-th file
the store writes (half the bytes on disk, then SIGKILL), with k drawn at random from the files
the stage writes. The rerun must succeed, leave no staging directory, pass ``artifacts verify``
and give the same artifacts (same keys, same tables) as an uninterrupted run.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
from typer.testing import CliRunner

from cli.main import app
from pipeline.artifacts import ArtifactStore

from ..conftest import SMALL, TINY_SWEEP, TINYPUCK

#: These tests race real processes: they share one xdist worker (`make test` runs -n 2).
pytestmark = pytest.mark.xdist_group("faults")

runner = CliRunner()

#: Runs the CLI with the store's atomic writes wrapped: the K-th write puts half its bytes in the
#: temporary file and then kills the process, as a power cut or ``kill -9`` would.
KILL_AT_WRITE = r"""
import os, signal, sys
import pipeline.artifacts.store as store
kill_at = int(sys.argv.pop(1))
original = store.atomic_write_bytes
count = 0
def wrapped(path, data):
    global count
    count += 1
    if count == kill_at:
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        tmp.write_bytes(data[: len(data) // 2])
        os.kill(os.getpid(), signal.SIGKILL)
    return original(path, data)
store.atomic_write_bytes = wrapped
from cli.main import main
sys.argv[0] = "beamtrack"
main()
"""

#: Files whose bytes record wall time (everything else must match byte for byte).
VOLATILE = {"schedule.json", "schedules.csv", "schedules.md", "report.md"}


def stage_commands(world: Path) -> dict[str, list[str]]:
    return {
        "build": ["scenario", "build", str(world / "small.toml")],
        "optimize": ["optimize", str(world / "small.toml")],
        "simulate": ["simulate", str(world / "tinypuck.toml")],
        "sweep": ["sweep", str(world / "tiny-sweep.toml"), "--executor", "serial"],
        "report": ["report"],
    }


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("kill-world")
    (d / "small.toml").write_text(SMALL.replace('method = "given"', 'method = "times"'))
    (d / "tinypuck.toml").write_text(TINYPUCK)
    (d / "tiny-sweep.toml").write_text(TINY_SWEEP)
    return d


def invoke(results: Path, args: list[str]) -> str:
    res = runner.invoke(app, ["--results", str(results), *args])
    assert res.exit_code == 0, res.output
    return res.output


@pytest.fixture(scope="module")
def report_inputs(world: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Results holding what the report reads: a simulate and a sweep artifact."""
    results = tmp_path_factory.mktemp("report-inputs") / "results"
    cmds = stage_commands(world)
    invoke(results, cmds["simulate"])
    invoke(results, cmds["sweep"])
    return results


def prepare(results: Path, stage: str, report_inputs: Path) -> None:
    """Put in place what the stage reads (the report reads simulate and sweep artifacts)."""
    if stage == "report":
        shutil.copytree(report_inputs, results)


@pytest.fixture(scope="module")
def uninterrupted(
    world: Path, report_inputs: Path, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    """Results of every stage run once without interruption (in this process)."""
    out = {}
    for stage, args in stage_commands(world).items():
        results = tmp_path_factory.mktemp(f"clean-{stage}") / "results"
        prepare(results, stage, report_inputs)
        invoke(results, args)
        out[stage] = results
    return out


def complete_artifacts(results: Path) -> dict[tuple[str, str, str], dict[str, str]]:
    """(stage, scenario, key) → {file: sha256} of every complete artifact."""
    out = {}
    for art in ArtifactStore(results).iter_artifacts():
        assert art.complete, f"incomplete artifact left: {art.path}"
        assert art.manifest is not None
        out[(art.stage, art.scenario, art.key)] = {
            name: meta["sha256"]
            for name, meta in art.manifest["outputs"].items()
            if Path(name).name not in VOLATILE
        }
    return out


def beamtrack(results: Path, args: list[str], kill_at_write: int | None) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    if kill_at_write is None:
        cmd = [sys.executable, "-m", "cli.main", "--results", str(results), *args]
    else:
        cmd = [sys.executable, "-c", KILL_AT_WRITE, str(kill_at_write), "--results", str(results)]
        cmd += args
    return subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )


def writes_of(results: Path) -> int:
    """How many files the store wrote for a run (its outputs, manifests and markers)."""
    total = 0
    for art in ArtifactStore(results).iter_artifacts():
        assert art.manifest is not None
        total += len(art.manifest["outputs"]) + 2  # + manifest + latest
    return total


def stage_seconds(results: Path, stage: str) -> float:
    """How long the stage spent writing in an uninterrupted run (its manifests' wall times)."""
    name = STAGE_DIRECTORY[stage]
    total = sum(
        float(art.manifest["wall_time_s"])
        for art in ArtifactStore(results).iter_artifacts()
        if art.stage == name and art.manifest is not None
    )
    return max(total, 0.005)


def check_rerun(results: Path, world: Path, stage: str, clean: Path) -> None:
    invoke(results, stage_commands(world)[stage])
    leftovers = [p for p in results.rglob(".staging-*")] + [p for p in results.rglob("*.tmp-*")]
    assert not leftovers, leftovers
    res = runner.invoke(app, ["--results", str(results), "artifacts", "verify"])
    assert res.exit_code == 0, res.output
    assert complete_artifacts(results) == complete_artifacts(clean)
    if stage == "report":
        assert (results / "report.md").is_file()


STAGES = ["build", "optimize", "simulate", "sweep", "report"]
#: The directory a stage creates when it starts (the sweep's chunks come before its artifact).
STAGE_DIRECTORY = {
    "build": "build",
    "optimize": "optimize",
    "simulate": "simulate",
    "sweep": "sweep-chunks",
    "report": "report",
}


@pytest.mark.slow
@pytest.mark.parametrize("stage", STAGES)
def test_killed_mid_write_then_rerun_gives_the_same_artifacts(
    stage: str,
    world: Path,
    uninterrupted: dict[str, Path],
    report_inputs: Path,
    tmp_path: Path,
) -> None:
    rng = random.Random(f"write-{stage}")
    results = tmp_path / "results"
    prepare(results, stage, report_inputs)
    # the store writes at least this many files in the stage's own process (it counts those)
    k = rng.randint(1, writes_of(uninterrupted[stage]) - writes_of(results))
    proc = beamtrack(results, stage_commands(world)[stage], kill_at_write=k)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == -signal.SIGKILL, err.decode()
    check_rerun(results, world, stage, uninterrupted[stage])


@pytest.mark.slow
@pytest.mark.parametrize("stage", STAGES)
def test_killed_at_a_random_moment_then_rerun_gives_the_same_artifacts(
    stage: str,
    world: Path,
    uninterrupted: dict[str, Path],
    report_inputs: Path,
    tmp_path: Path,
) -> None:
    rng = random.Random(f"time-{stage}")
    results = tmp_path / "results"
    prepare(results, stage, report_inputs)
    proc = beamtrack(results, stage_commands(world)[stage], kill_at_write=None)
    # wait until the stage itself has started (its directory appears), then kill it at a
    # random moment of its work
    started = results / STAGE_DIRECTORY[stage]
    deadline = time.monotonic() + 60
    while not started.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.001)
    time.sleep(rng.uniform(0.0, stage_seconds(uninterrupted[stage], stage)))
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL, "the stage finished before the kill"
    check_rerun(results, world, stage, uninterrupted[stage])


@pytest.mark.slow
def test_a_killed_sweep_resumes_from_its_stored_chunks(
    world: Path, uninterrupted: dict[str, Path], tmp_path: Path
) -> None:
    """Killed after its 5th chunk: the rerun computes only the 7 missing ones."""
    results = tmp_path / "results"
    invoke(results, ["optimize", str(world / "tinypuck.toml")])
    # two writes mark the stored build and optimize artifacts as latest; then each chunk writes
    # runs.csv, its manifest and its latest marker: write 18 is the 6th chunk's first
    proc = beamtrack(results, stage_commands(world)["sweep"], kill_at_write=2 + 5 * 3 + 1)
    proc.communicate(timeout=120)
    assert proc.returncode == -signal.SIGKILL
    out = invoke(results, stage_commands(world)["sweep"])
    assert "12 chunks (5 stored), computing 7" in out
    check_rerun(results, world, "sweep", uninterrupted["sweep"])


def test_the_wrapper_kills_where_it_says(world: Path, tmp_path: Path) -> None:
    """The mid-write kill leaves a half-written temporary file and no artifact of that stage."""
    results = tmp_path / "results"
    proc = beamtrack(results, stage_commands(world)["build"], kill_at_write=1)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert list(results.rglob("*.tmp-*")) and not list(results.rglob("manifest.json"))
    shutil.rmtree(results)


@pytest.mark.slow
def test_ctrl_c_stops_a_parallel_sweep_at_once_and_the_rerun_resumes(
    world: Path, tmp_path: Path
) -> None:
    """SIGINT to the process group (what Ctrl-C in a terminal does): exit 130 with one line,
    no worker left behind, the finished chunks kept; the rerun computes only the rest."""
    sweep = world / "long-sweep.toml"
    sweep.write_text(
        TINY_SWEEP.replace("seeds = 12", "seeds = 20").replace("chunk = 5", "chunk = 4")
    )
    results = tmp_path / "results"
    proc = beamtrack(
        results, ["sweep", str(sweep), "--executor", "processes", "--workers", "2"], None
    )
    chunks = results / "sweep-chunks" / "tiny-sweep"
    deadline = time.monotonic() + 120
    while len(list(chunks.glob("*/manifest.json"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.1)
    workers = psutil.Process(proc.pid).children(recursive=True)
    assert workers  # the pool's processes
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    text = err.decode()
    _, alive = psutil.wait_procs(workers, timeout=5)
    assert not alive, alive
    assert proc.returncode == 130, text
    assert text.strip().splitlines()[-1] == "error: interrupted" and "Traceback" not in text
    stored = len(list(chunks.glob("*/manifest.json")))
    assert 3 <= stored < 20
    out = invoke(results, ["sweep", str(sweep), "--executor", "serial"])
    assert f"20 chunks ({stored} stored), computing {20 - stored}" in out
    whole = tmp_path / "whole"
    invoke(whole, ["sweep", str(sweep), "--executor", "serial", "--chunk", "20"])
    store = ArtifactStore(results)
    a = store.directory("sweep", "tiny-sweep", store.latest("sweep", "tiny-sweep") or "")
    b = ArtifactStore(whole)
    b_dir = b.directory("sweep", "tiny-sweep", b.latest("sweep", "tiny-sweep") or "")
    assert (a / "runs.csv").read_bytes() == (b_dir / "runs.csv").read_bytes()
