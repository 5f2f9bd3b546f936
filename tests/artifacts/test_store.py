"""The artifact store: stable keys, skipping, --force, interrupted writes, verification."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.artifacts import ArtifactStore, artifact_key, canonical_json
from pipeline.artifacts.store import MANIFEST, STAGING_PREFIX
from pipeline.errors import StageError
from pipeline.io.scenario import load_scenario
from pipeline.stages import StageContext, run_build


def test_key_is_stable_and_order_independent() -> None:
    k1 = artifact_key("build", {"a": "1", "b": "2"}, {"x": 1.5, "y": [1, 2]})
    k2 = artifact_key("build", {"b": "2", "a": "1"}, {"y": [1, 2], "x": 1.5})
    assert k1 == k2 and len(k1) == 64
    assert artifact_key("build", {}, {"x": 1.5000001}) != artifact_key("build", {}, {"x": 1.5})
    assert artifact_key("optimize", {}, {}) != artifact_key("build", {}, {})


def test_canonical_json_refuses_nan() -> None:
    with pytest.raises(ValueError):
        canonical_json({"x": float("nan")})


def write_one(store: ArtifactStore, key: str = "k" * 64, text: str = "hello") -> Path:
    with store.open("stage", "scen", key) as w:
        w.write_text("a.txt", text)
        w.write_text("sub/b.txt", text * 2)
        return store.commit(w, params={"p": 1}, inputs={}, seed=5)


def test_commit_writes_manifest_last_and_latest(tmp_path: Path) -> None:
    store = ArtifactStore(tmp_path, ["beamtrack", "test"])
    path = write_one(store)
    manifest = json.loads((path / MANIFEST).read_text())
    assert manifest["outputs"]["a.txt"]["size"] == 5
    assert set(manifest["outputs"]) == {"a.txt", "sub/b.txt"}
    for field in (
        "stage",
        "argv",
        "params",
        "inputs",
        "git",
        "environment",
        "seed",
        "started",
        "finished",
        "code_version",
    ):
        assert field in manifest
    assert manifest["argv"] == ["beamtrack", "test"]
    assert store.latest("stage", "scen") == "k" * 64
    assert store.verify() == []


def test_exception_inside_leaves_nothing(tmp_path: Path) -> None:
    store = ArtifactStore(tmp_path)
    with pytest.raises(RuntimeError), store.open("stage", "scen", "x" * 64) as w:
        w.write_text("a.txt", "partial")
        raise RuntimeError("boom")
    assert list((tmp_path / "stage" / "scen").iterdir()) == []
    assert not store.exists("stage", "scen", "x" * 64)


def test_oserror_while_writing_is_a_stage_error(tmp_path: Path) -> None:
    store = ArtifactStore(tmp_path)
    with pytest.raises(StageError, match="cannot write"), store.open("s", "c", "y" * 64) as w:
        w.write_text("a.txt", "x")
        raise OSError(28, "No space left on device")
    assert store.iter_artifacts() == []


KILLER = r"""
import os, signal, sys
from pathlib import Path
from pipeline.artifacts import ArtifactStore
store = ArtifactStore(Path(sys.argv[1]))
with store.open("stage", "scen", "z" * 64) as w:
    w.write_text("a.txt", "half done")
    os.kill(os.getpid(), signal.SIGKILL)
"""


def test_killed_writer_leaves_no_complete_directory_and_is_cleaned(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-c", KILLER, str(tmp_path)], check=False)
    assert proc.returncode == -signal.SIGKILL
    parent = tmp_path / "stage" / "scen"
    leftovers = list(parent.iterdir())
    assert leftovers and all(p.name.startswith(STAGING_PREFIX) for p in leftovers)
    store = ArtifactStore(tmp_path)
    assert not store.exists("stage", "scen", "z" * 64)
    assert store.latest("stage", "scen") is None
    write_one(store)  # the next run cleans the dead writer's staging directory
    assert sorted(p.name for p in parent.iterdir()) == ["k" * 64, "latest"]


def test_directory_without_manifest_is_incomplete(tmp_path: Path) -> None:
    store = ArtifactStore(tmp_path)
    fake = tmp_path / "stage" / "scen" / ("q" * 64)
    fake.mkdir(parents=True)
    (fake / "a.txt").write_text("?")
    assert not store.exists("stage", "scen", "q" * 64)
    assert any("incomplete" in p for p in store.verify())


def test_verify_detects_flipped_byte_and_extra_file(tmp_path: Path) -> None:
    store = ArtifactStore(tmp_path)
    path = write_one(store)
    data = bytearray((path / "a.txt").read_bytes())
    data[0] ^= 0x01
    (path / "a.txt").write_bytes(bytes(data))
    problems = store.verify()
    assert len(problems) == 1 and "a.txt: SHA-256 mismatch" in problems[0]
    (path / "extra.txt").write_text("x")
    assert any("not in the manifest" in p for p in store.verify())


def test_stage_skips_existing_and_force_recomputes(tmp_path: Path, small_scenario: Path) -> None:
    messages: list[str] = []
    ctx = StageContext(ArtifactStore(tmp_path), echo=messages.append)
    sc = load_scenario(small_scenario)
    first = run_build(ctx, sc)
    mtime = (first.path / MANIFEST).stat().st_mtime_ns
    again = run_build(ctx, sc)
    assert again.skipped and again.key == first.key
    assert (first.path / MANIFEST).stat().st_mtime_ns == mtime
    assert "skipped" in messages[-1]
    ctx.force = True
    forced = run_build(ctx, sc)
    assert not forced.skipped and forced.key == first.key


def test_changing_a_parameter_changes_the_key(tmp_path: Path, small_scenario: Path) -> None:
    ctx = StageContext(ArtifactStore(tmp_path), echo=lambda m: None)
    k1 = run_build(ctx, load_scenario(small_scenario)).key
    small_scenario.write_text(small_scenario.read_text().replace("dt = 0.02", "dt = 0.01"))
    k2 = run_build(ctx, load_scenario(small_scenario)).key
    assert k1 != k2
    assert ArtifactStore(tmp_path).latest("build", "small") == k2


def test_read_only_results_is_a_stage_error(tmp_path: Path) -> None:
    if os.geteuid() == 0:
        target = tmp_path / "file-not-dir"
        target.write_text("")  # root ignores permissions: use a path that cannot be a dir
        store = ArtifactStore(target)
    else:
        tmp_path.chmod(0o500)
        store = ArtifactStore(tmp_path / "results")
    with pytest.raises(StageError, match="cannot write"):
        write_one(store)


def test_names_and_iter_artifacts_stay_inside_the_store(tmp_path: Path) -> None:
    store = ArtifactStore(tmp_path)
    write_one(store)
    (tmp_path / "stage" / "unfinished").mkdir()  # a name without a complete artifact
    (tmp_path / "reference" / "schedules" / "notakey").mkdir(parents=True)  # not the store's
    (tmp_path / "bench").mkdir()
    (tmp_path / "bench" / "sweep.csv").write_text("x\n")
    assert store.names("stage") == ["scen"]
    assert store.names("stage", complete=False) == ["scen", "unfinished"]
    assert store.names("missing") == []
    assert [(a.stage, a.scenario, a.key) for a in store.iter_artifacts()] == [
        ("stage", "scen", "k" * 64)
    ]
    assert store.verify() == []
