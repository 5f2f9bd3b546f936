"""The compiled e-puck implementation against the batched numpy implementation: the same runs to
1e-9 (values) and exactly (counts, update order, event logs), for every estimator with a compiled
kernel and every part of the detection model; batching independence; the same bits on any number of
threads and as the engine gave before its seeds ran on threads; the engine dispatch rule."""

from __future__ import annotations

import dataclasses
import hashlib
import os
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipeline.estimation import registry
from pipeline.estimation.kernels import KERNELS
from pipeline.geometry import Beam
from pipeline.sim.epuck import config as epuck_config
from pipeline.sim.epuck import seeding
from pipeline.sim.epuck.batched import EpuckRun, run_epuck
from pipeline.sim.epuck.compiled import (
    BLOCK_SEEDS,
    available_threads,
    has_kernel,
    run_epuck_compiled,
)
from pipeline.sim.epuck.compiled_draws import _SeedDraws
from pipeline.sim.epuck.config import MarkingSet
from pipeline.sim.montecarlo import NoCompiledFormWarning, implementation_for, run_monte_carlo

from .test_batched import loop_config

CONDITIONS = list(KERNELS)
TOL = 1e-9

VALUES = (
    "position_error",
    "heading_error",
    "tracking_error",
    "ratios",
    "nees",
    "state",
    "state_variance",
    "state_nees",
)
COUNTS = (
    "detected",
    "missed",
    "false_detections",
    "misassociated",
    "rejected",
    "grazing",
    "replans",
    "nis_seed",
    "nis_step",
    "state_steps",
)


def assert_same_run(ref: EpuckRun, run: EpuckRun) -> None:
    """Every field of ``run`` against the numpy implementation's ``ref``: values to 1e-9 (absolute,
    or relative for the NEES and NIS, which grow large), counts, update order and event logs
    exactly."""
    assert run.condition == ref.condition and run.state_names == ref.state_names
    assert np.array_equal(run.t, ref.t)
    for name in VALUES:
        a, b = getattr(ref, name), getattr(run, name)
        assert a.shape == b.shape, name
        assert np.allclose(a, b, rtol=TOL if "nees" in name else 0.0, atol=TOL), name
    for name in COUNTS:
        a, b = getattr(ref, name), getattr(run, name)
        assert a.shape == b.shape and np.array_equal(a, b), name
    assert np.allclose(ref.nis, run.nis, rtol=TOL, atol=1e-12)
    assert ref.recorded.keys() == run.recorded.keys()
    for i, rec in ref.recorded.items():
        got = run.recorded[i]
        for key in ("truth", "estimate", "covariance"):
            assert got[key].shape == rec[key].shape
            assert np.abs(got[key] - rec[key]).max() < TOL, key
        assert len(got["events"]) == len(rec["events"])
        for e_ref, e_got in zip(rec["events"], got["events"], strict=True):
            assert e_ref.keys() == e_got.keys()
            for key, value in e_ref.items():
                if key == "nis":
                    assert e_got[key] == pytest.approx(value, rel=TOL, abs=1e-12)
                else:
                    assert e_got[key] == value and type(e_got[key]) is type(value), key


def both(cfg: Any, seeds: int, condition: str, entropy: int) -> tuple[EpuckRun, EpuckRun]:
    ss = np.random.SeedSequence(entropy).spawn(seeds)
    record = tuple(range(0, seeds, 2))
    return run_epuck(cfg, ss, condition, record), run_epuck_compiled(cfg, ss, condition, record)


@pytest.mark.parametrize("condition", CONDITIONS)
def test_labelled_markings(condition: str) -> None:
    ref, run = both(loop_config(steps=400), 3, condition, 11)
    assert_same_run(ref, run)
    assert run.detected.sum() > 0
    if KERNELS[condition].estimator.uses_detections:
        assert run.nis.size == run.detected.sum()


@pytest.mark.parametrize("condition", CONDITIONS)
def test_anonymous_markings_misses_and_false_detections(condition: str) -> None:
    """Association (misassociations and rejections), missed entries, false detections."""
    cfg = loop_config(steps=900, labelled=False, false_rate=1.0, miss_probability=0.2)
    ref, run = both(cfg, 4, condition, 5)
    assert_same_run(ref, run)
    assert run.missed.sum() > 0 and run.false_detections.sum() > 0
    if KERNELS[condition].estimator.uses_detections:
        assert run.rejected.sum() > 0 and run.misassociated.sum() > 0


@pytest.mark.parametrize("condition", CONDITIONS)
def test_segments_and_rays(condition: str) -> None:
    """A segment and a ray that the loops cross on and off their extents."""
    base = loop_config(steps=600)
    beams = [
        Beam.from_points("seg", (0.0, 0.0), (0.5, 0.0), kind="segment"),
        Beam.ray("ray", (0.0, 0.0), (0.5, np.sqrt(3) / 2)),
        Beam.from_coefficients("line", *base.markings.lines[2]),
    ]
    cfg = dataclasses.replace(base, markings=MarkingSet.from_beams(beams))
    ref, run = both(cfg, 3, condition, 3)
    assert_same_run(ref, run)
    full, _ = both(base, 3, condition, 3)
    assert 0 < run.detected.sum() < full.detected.sum()  # some crossings off the extents


@pytest.mark.parametrize("condition", CONDITIONS)
def test_population(condition: str) -> None:
    cfg = loop_config(
        steps=400, population=True, wheel_scale_spread=0.0146, axle_scale_spread=0.0566
    )
    ref, run = both(cfg, 3, condition, 2)
    assert_same_run(ref, run)
    assert np.unique(run.ratios[:, 2]).size == 3


@pytest.mark.parametrize("condition", CONDITIONS)
def test_entry_normal_refills(condition: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Blocks of two entry normals: a seed's entries run out (and its block is redrawn, all
    columns reset) every other pass over a marking, within a few hundred steps."""
    monkeypatch.setattr(epuck_config, "ENTRY_BLOCK", 2)
    blocks = []
    draw = _SeedDraws.entry_block

    def counted(self: _SeedDraws) -> Any:
        blocks.append(1)
        return draw(self)

    monkeypatch.setattr(_SeedDraws, "entry_block", counted)
    ref, run = both(loop_config(steps=700, miss_probability=0.1), 3, condition, 7)
    assert_same_run(ref, run)
    assert len(blocks) >= 2 * 3 + 3  # two blocks per seed to start, then refills


@pytest.mark.parametrize("condition", ["beam-updates", "self-calibrating"])
def test_results_do_not_depend_on_batching(condition: str) -> None:
    """A seed's run is the same, bit for bit, alone and in a batch of seven."""
    cfg = loop_config(steps=300, labelled=False, false_rate=0.5, miss_probability=0.2)
    seeds = np.random.SeedSequence(9).spawn(7)
    whole = run_epuck_compiled(cfg, seeds, condition, record=(3,))
    alone = run_epuck_compiled(cfg, seeds[3:4], condition, record=(0,))
    for name in VALUES:
        assert np.array_equal(getattr(whole, name)[3], getattr(alone, name)[0]), name
    for name in ("detected", "missed", "false_detections", "misassociated", "rejected"):
        assert getattr(whole, name)[3] == getattr(alone, name)[0], name
    assert np.array_equal(whole.nis[whole.nis_seed == 3], alone.nis)
    assert np.array_equal(whole.nis_step[whole.nis_seed == 3], alone.nis_step)
    assert whole.recorded[3]["events"] == alone.recorded[0]["events"]
    for key in ("truth", "estimate", "covariance"):
        assert np.array_equal(whole.recorded[3][key], alone.recorded[0][key])


def test_dispatch_rule() -> None:
    assert all(has_kernel(c) for c in ("odometry-only", "beam-updates", "self-calibrating"))
    assert not has_kernel("replanning")
    assert implementation_for("beam-updates") is run_epuck_compiled
    assert implementation_for("beam-updates", "numpy") is run_epuck
    assert implementation_for("replanning") is run_epuck  # no kernel, and it says why
    with pytest.raises(ValueError, match="no compiled kernel"):
        implementation_for("replanning", "compiled")
    with pytest.raises(ValueError, match="unknown implementation"):
        implementation_for("beam-updates", "fortran")
    with pytest.raises(ValueError, match="no compiled kernel"):
        run_epuck_compiled(loop_config(steps=10), np.random.SeedSequence(0).spawn(1), "replanning")
    cfg = loop_config(steps=120)
    seeds = np.random.SeedSequence(4).spawn(2)
    with pytest.raises(ValueError, match="no compiled kernel"):
        run_monte_carlo(
            cfg, seeds, np.arange(2), "loops", conditions=["replanning"], implementation="compiled"
        )
    tables = [
        run_monte_carlo(
            cfg, seeds, np.arange(2), "loops", conditions=CONDITIONS, implementation=e
        ).runs
        for e in ("numpy", "auto")
    ]
    numeric = tables[0].select_dtypes("number").columns
    assert np.allclose(tables[0][numeric], tables[1][numeric], rtol=TOL, atol=TOL, equal_nan=True)


def test_a_condition_without_a_kernel_or_a_reason_warns_under_auto(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A filter registered anew (here beam-updates' class under another name) has no kernel;
    without a declared reason ``auto`` runs it on numpy and warns; the re-planning conditions,
    which declare theirs, run on numpy without a warning."""
    entry = registry.ESTIMATORS["beam-updates"]
    toy = type("ToyEKF", (entry.batched,), {"name": "toy"})
    monkeypatch.setitem(registry.ESTIMATORS, "toy", dataclasses.replace(entry, batched=toy))
    with pytest.warns(NoCompiledFormWarning, match="'toy' has no compiled kernel"):
        assert implementation_for("toy") is run_epuck
    assert registry.ESTIMATORS["replanning"].numpy_only
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert implementation_for("replanning") is run_epuck


def test_no_seeds() -> None:
    cfg = loop_config(steps=20)
    assert_same_run(run_epuck(cfg, [], "beam-updates"), run_epuck_compiled(cfg, [], "beam-updates"))


def run_digest(run: EpuckRun) -> str:
    """SHA-256 (first 16 hex digits) of every array of ``run`` but the :data:`DERIVED` ones
    (name, dtype, shape and bytes) and of its recorded trajectories and event logs."""
    h = hashlib.sha256()
    for f in dataclasses.fields(run):
        value = getattr(run, f.name)
        if isinstance(value, np.ndarray) and f.name not in DERIVED:
            for part in (f.name, str(value.dtype), str(value.shape)):
                h.update(part.encode())
            h.update(np.ascontiguousarray(value).tobytes())
    for i in sorted(run.recorded):
        rec = run.recorded[i]
        for key in ("truth", "estimate", "covariance"):
            h.update(np.ascontiguousarray(rec[key]).tobytes())
        h.update(repr(rec["events"]).encode())
    return h.hexdigest()[:16]


#: Fields computed from the others after the run (left out of the digest, so that the digests
#: pin the model and its draws; :func:`assert_same_run` checks them against the numpy engine).
DERIVED = frozenset({"state_nees"})


def assert_identical(a: EpuckRun, b: EpuckRun) -> None:
    """Every array of two runs equal bit for bit (np.array_equal), and the recorded seeds."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), f.name
        elif f.name != "recorded":
            assert x == y, f.name
    assert a.recorded.keys() == b.recorded.keys()
    for i, rec in a.recorded.items():
        for key in ("truth", "estimate", "covariance"):
            assert np.array_equal(rec[key], b.recorded[i][key]), key
        assert rec["events"] == b.recorded[i]["events"]


#: The compiled implementation's runs of
#: :func:`test_the_runs_are_those_of_the_single_threaded_implementation` as :func:`run_digest` gives
#: them, computed with the single-threaded implementation (one loop over the seeds in Python)
#: before the seeds ran on threads. A change of the model (or of its draws) changes them:
#: recompute them then, and say why in the commit.
DIGESTS = {
    ("labelled", "odometry-only"): "8728241aa6b7bb4c",
    ("labelled", "beam-updates"): "c3484c9c13e9cb8d",
    ("labelled", "self-calibrating"): "27c447b381d6741c",
    ("anonymous", "odometry-only"): "c641c12809dcea98",
    ("anonymous", "beam-updates"): "40e0834e91365822",
    ("anonymous", "self-calibrating"): "6127a54eb3096c06",
    ("population", "odometry-only"): "702f048dcd6952a4",
    ("population", "beam-updates"): "2aa906166b4db63d",
    ("population", "self-calibrating"): "c1f30f94b0615638",
}
DIGEST_CASES: dict[str, dict[str, Any]] = {
    "labelled": {"steps": 400},
    "anonymous": {"steps": 600, "labelled": False, "false_rate": 1.0, "miss_probability": 0.2},
    "population": {
        "steps": 300,
        "population": True,
        "wheel_scale_spread": 0.0146,
        "axle_scale_spread": 0.0566,
    },
}


@pytest.mark.parametrize(("case", "condition"), list(DIGESTS))
def test_the_runs_are_those_of_the_single_threaded_implementation(
    case: str, condition: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On 1 and 2 threads, the generators seeded by numpy and by the engine's own run of
    numpy's hash (:mod:`pipeline.sim.epuck.seeding`, from any number of seeds)."""
    cfg = loop_config(**DIGEST_CASES[case])
    seeds = np.random.SeedSequence(2024).spawn(5)
    for hash_from in (len(seeds) + 1, 1):
        monkeypatch.setattr(seeding, "HASH_SEEDS", hash_from)
        for threads in (1, 2):
            run = run_epuck_compiled(cfg, seeds, condition, record=(0, 3), threads=threads)
            assert run_digest(run) == DIGESTS[case, condition], (threads, hash_from)


@pytest.mark.parametrize("condition", ["beam-updates", "self-calibrating"])
def test_the_same_bits_on_any_number_of_threads(condition: str) -> None:
    """Blocks of seeds on 1, 2 and 3 threads (more blocks than threads, of sizes that depend
    on the count, a short last block), with every kind of event: every output array equal."""
    cfg = loop_config(steps=500, labelled=False, false_rate=0.5, miss_probability=0.2)
    seeds = np.random.SeedSequence(12).spawn(2 * BLOCK_SEEDS + 3)
    record = (0, BLOCK_SEEDS + 1, 2 * BLOCK_SEEDS + 2)
    one = run_epuck_compiled(cfg, seeds, condition, record, threads=1)
    assert one.nis.size > 0 and one.false_detections.sum() > 0
    for threads in (2, 3):
        assert_identical(one, run_epuck_compiled(cfg, seeds, condition, record, threads=threads))


def test_threads_below_one_are_refused() -> None:
    with pytest.raises(ValueError, match="at least 1"):
        run_epuck_compiled(
            loop_config(steps=10), np.random.SeedSequence(0).spawn(1), "beam-updates", threads=0
        )


def test_the_default_is_every_core_the_process_may_run_on() -> None:
    assert available_threads() == len(os.sched_getaffinity(0))


LOADS_THE_CACHE = """
import numpy as np
from pipeline.sim.epuck import compiled_step as step
from pipeline.sim.epuck.compiled import run_epuck_compiled
from tests.sim.epuck.test_batched import loop_config
run_epuck_compiled(loop_config(steps=10), np.random.SeedSequence(0).spawn(20), "beam-updates",
                   threads=2)
print(len(step.advance.stats.cache_hits), len(step.advance.stats.cache_misses))
"""


def test_a_second_process_loads_the_step_loop_from_the_cache() -> None:
    """The step loop (``nogil``) is cached on disk: a fresh process after one that compiled or
    loaded it loads it (a cache hit, no miss)."""
    root = Path(__file__).resolve().parents[3]
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    runs = [
        subprocess.run(
            [sys.executable, "-c", LOADS_THE_CACHE],
            cwd=root,
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        for _ in range(2)
    ]
    assert runs[1] == ["1", "0"]
