"""Sweep throughput and executor overhead (``make bench``), in one run.

1. Throughput: a 4-point sweep (detection misses × 2 beam sets) of 64 seeds per point on the
   fig6 world, 60 s of e-puck motion (1875 steps) per trial, chunks of 32 seeds, with the
   processes executor at 1 and 2 workers. A trial is one seed of one point, both conditions.
2. Overhead: the tests' tiny sweep (4 points × 12 seeds, 250 steps) with serial, processes (2)
   and a dask LocalCluster (2 workers): wall time including pool or cluster start-up.

Every run starts from an empty results directory (no stored chunk is reused). Writes
results/bench/sweep.csv.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import pandas as pd

from pipeline.artifacts import ArtifactStore
from pipeline.io.sweep_file import load_sweep
from pipeline.stages.context import StageContext
from pipeline.stages.sweep import run_sweep
from pipeline.sweeps.executors import ExecutorSpec

from ..conftest import SCENARIOS, TINY_SWEEP, TINYPUCK

OUT = Path(os.environ.get("BEAMTRACK_RESULTS", "results")) / "bench"


def timed(sweep_file: Path, spec: ExecutorSpec) -> tuple[float, int]:
    """Wall time (s) of one sweep from an empty results directory, and its trial count."""
    sweep = load_sweep(sweep_file, SCENARIOS)
    with tempfile.TemporaryDirectory() as d:
        ctx = StageContext(ArtifactStore(Path(d) / "results"), echo=lambda m: None)
        start = time.perf_counter()
        run_sweep(ctx, sweep, spec)
        wall = time.perf_counter() - start
    return wall, sum(p.scenario.simulation.seeds for p in sweep.points)


def test_bench_sweep_throughput_and_executor_overhead(tmp_path: Path) -> None:
    (tmp_path / "tinypuck.toml").write_text(TINYPUCK)
    (tmp_path / "tiny.toml").write_text(TINY_SWEEP)
    long_base = TINYPUCK.replace("duration = 8.0", "duration = 60.0").replace(
        'name = "tinypuck"', 'name = "benchpuck"'
    )
    (tmp_path / "benchpuck.toml").write_text(long_base)
    (tmp_path / "throughput.toml").write_text(
        TINY_SWEEP.replace("tinypuck.toml", "benchpuck.toml")
        .replace("seeds = 12", "seeds = 64")
        .replace("chunk = 5", "chunk = 32")
        .replace('name = "tiny-sweep"', 'name = "bench-sweep"')
    )
    rows = []
    for workers in (1, 2):
        wall, trials = timed(tmp_path / "throughput.toml", ExecutorSpec("processes", workers))
        rows.append(
            {
                "benchmark": "throughput",
                "executor": "processes",
                "workers": workers,
                "trials": trials,
                "steps_per_trial": 1875,
                "wall_time_s": wall,
                "trials_per_s": trials / wall,
            }
        )
    for kind, workers in (("serial", 1), ("processes", 2), ("dask", 2)):
        wall, trials = timed(tmp_path / "tiny.toml", ExecutorSpec(kind, workers))
        rows.append(
            {
                "benchmark": "overhead (tiny sweep)",
                "executor": "dask LocalCluster" if kind == "dask" else kind,
                "workers": workers,
                "trials": trials,
                "steps_per_trial": 250,
                "wall_time_s": wall,
                "trials_per_s": trials / wall,
            }
        )
    df = pd.DataFrame(rows)
    serial = float(df.loc[df["executor"] == "serial", "wall_time_s"].iloc[0])
    df["overhead_vs_serial_s"] = df["wall_time_s"] - serial
    df.loc[df["benchmark"] == "throughput", "overhead_vs_serial_s"] = float("nan")
    one = float(
        df.loc[(df["benchmark"] == "throughput") & (df["workers"] == 1), "wall_time_s"].iloc[0]
    )
    df["speedup_over_1_worker"] = float("nan")
    df.loc[df["benchmark"] == "throughput", "speedup_over_1_worker"] = (
        one / df.loc[df["benchmark"] == "throughput", "wall_time_s"]
    )
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "sweep.csv", index=False)
    print("\n" + df.to_string(index=False))
