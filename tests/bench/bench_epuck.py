"""e-puck engine throughput (``make bench``): robot-steps per second (one robot advanced one
control period, estimator included) of the compiled implementation (on one thread) and the batched
numpy engine at 1, 32, 100 and 1000 seeds for ``beam-updates`` and ``self-calibrating``, and of the
single-run filterpy form, in one run (best of two runs each; the machine may be shared: compare
rows of one run, and the rates per CPU second); and the compiled implementation's first call in a
fresh process, on a cold numba cache (compilation) and on a warm one (loading the cache). Writes
results/bench/epuck_throughput.csv.

The compiled implementation on threads (:func:`test_bench_epuck_threads`): 1000 seeds of both
conditions on 1 and 2 threads, :data:`REPEATS` runs each (alternating), the minimum and median wall
time, the rate per wall second and per CPU second (per core: the CPU time sums over the threads),
the speed-up of 2 threads over 1 (minimum over minimum, median over median), an estimate of the
wall time on an idle machine from the threads' schedstat (:class:`ThreadClock`) and the speed-up
it gives, and the load average (``os.getloadavg``) before and after. Writes
results/bench/epuck_threads.csv."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pipeline.sim.epuck.batched import run_epuck
from pipeline.sim.epuck.compiled import run_epuck_compiled
from pipeline.sim.epuck.compiled_blocks import _Job
from pipeline.sim.epuck.filterpy_form import run_filterpy_form
from pipeline.sim.threads import available_threads

from ..sim.epuck.test_batched import loop_config

OUT = Path(os.environ.get("BEAMTRACK_RESULTS", "results")) / "bench"
ROOT = Path(__file__).resolve().parents[2]
SEEDS = (1, 32, 100, 1000)
STEPS = 3000
CONDITIONS = ("beam-updates", "self-calibrating")
#: Runs per thread count in the threads benchmark.
REPEATS = 5
#: Seeds of the threads benchmark.
THREAD_SEEDS = 1000

#: A fresh process's first call of the compiled implementation: import time and first-call time (s).
FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from pipeline.sim.epuck.compiled import run_epuck_compiled
from tests.sim.epuck.test_batched import loop_config
cfg = loop_config(steps=10)
t1 = time.perf_counter()
for cond in ("beam-updates", "self-calibrating"):
    run_epuck_compiled(cfg, np.random.SeedSequence(0).spawn(1), cond)
print(t1 - t0, time.perf_counter() - t1)
"""


def first_call(cache: str) -> tuple[float, float]:
    """``(import s, first call s)`` of :data:`FIRST_CALL` with numba's cache in ``cache``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CALL],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    return float(out[-2]), float(out[-1])


def one_thread(cfg: Any, seeds: Any, condition: str) -> Any:
    """The compiled implementation on one thread (the per-core rate)."""
    return run_epuck_compiled(cfg, seeds, condition, threads=1)


def timed(engine: str, run: Any, condition: str, seeds: int, steps: int) -> dict[str, Any]:
    """The best of two runs (the first may pay for the process's first touch of fresh memory,
    which the machine makes expensive)."""
    cfg = loop_config(steps=steps)
    ss = np.random.SeedSequence(1).spawn(seeds)
    times = []
    for _ in range(2):
        wall, cpu = time.perf_counter(), time.process_time()
        run(cfg, ss, condition)
        times.append((time.perf_counter() - wall, time.process_time() - cpu))
    wall, cpu = min(times)
    return {
        "engine": engine,
        "condition": condition,
        "seeds": seeds,
        "steps": steps,
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "robot_steps_per_s": seeds * steps / wall,
        "robot_steps_per_cpu_s": seeds * steps / cpu,
    }


def test_bench_epuck_throughput() -> None:
    with tempfile.TemporaryDirectory() as cache:
        cold = first_call(cache)  # compiles and fills the cache
        warm = first_call(cache)  # loads it
    run_epuck_compiled(loop_config(steps=10), np.random.SeedSequence(0).spawn(1), CONDITIONS[0])
    rows = []
    for condition in CONDITIONS:
        for seeds in SEEDS:
            rows.append(timed("compiled (numba)", one_thread, condition, seeds, STEPS))
            rows.append(timed("batched numpy", run_epuck, condition, seeds, STEPS))
    cfg = loop_config(steps=1000)
    start = time.perf_counter()
    run_filterpy_form(cfg, np.random.SeedSequence(1).spawn(1)[0], "beam-updates")
    wall = time.perf_counter() - start
    rows.append(
        {
            "engine": "filterpy (one seed)",
            "condition": "beam-updates",
            "seeds": 1,
            "steps": 1000,
            "wall_time_s": wall,
            "robot_steps_per_s": 1000 / wall,
        }
    )
    df = pd.DataFrame(rows)
    ref = df["robot_steps_per_s"].iloc[-1]
    df["speedup_over_filterpy"] = df["robot_steps_per_s"] / ref
    numpy_rate = df[df.engine == "batched numpy"].set_index(["condition", "seeds"])
    df["speedup_over_numpy"] = [
        r.robot_steps_per_s / numpy_rate.loc[(r.condition, r.seeds), "robot_steps_per_s"]
        if r.engine == "compiled (numba)"
        else np.nan
        for r in df.itertuples()
    ]
    df["compile_cold_s"] = np.where(df.engine == "compiled (numba)", cold[1], np.nan)
    df["first_call_cached_s"] = np.where(df.engine == "compiled (numba)", warm[1], np.nan)
    df["import_s"] = np.where(df.engine == "compiled (numba)", warm[0], np.nan)
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "epuck_throughput.csv", index=False)
    print("\n" + df.to_string(index=False))


def schedstat() -> tuple[int, int, int]:
    """``(wall ns, run ns, run-queue ns)`` of the calling thread (Linux ``schedstat``: time on
    a CPU, and time runnable but waiting for one)."""
    with open(f"/proc/self/task/{threading.get_native_id()}/schedstat") as f:
        run, queued, _ = (int(v) for v in f.read().split())
    return time.perf_counter_ns(), run, queued


class ThreadClock:
    """Per-thread schedstat of the compiled implementation's blocks of seeds (a wrapper of
    ``_Job.run_block``), to estimate the wall time on an idle machine: a thread's *busy* time
    is its blocks' wall time less the time it was runnable but waiting for a CPU (so: on a CPU,
    or blocked on the GIL), and a call's estimate is its serial part in the calling thread plus
    the busiest thread's busy time. Under load a thread that holds the GIL may be preempted,
    which blocks the other: the estimate is pessimistic."""

    def __init__(self) -> None:
        self.busy: dict[int, float] = {}
        self.run: dict[int, float] = {}

    def wrap(self, run_block: Any) -> Any:
        def timed_block(job: Any, block: range, ws: Any) -> Any:
            w0, r0, q0 = schedstat()
            out = run_block(job, block, ws)
            w1, r1, q1 = schedstat()
            tid = threading.get_native_id()
            self.busy[tid] = self.busy.get(tid, 0.0) + ((w1 - w0) - (q1 - q0)) / 1e9
            self.run[tid] = self.run.get(tid, 0.0) + (r1 - r0) / 1e9
            return out

        return timed_block

    def call(self, fn: Any) -> float:
        """Run ``fn()``; the estimated wall time (s) on an idle machine."""
        self.busy.clear()
        self.run.clear()
        main = threading.get_native_id()
        _, r0, _ = schedstat()
        fn()
        _, r1, _ = schedstat()
        serial = (r1 - r0) / 1e9 - self.run.get(main, 0.0)
        return serial + max(self.busy.values(), default=0.0)


def test_bench_epuck_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = loop_config(steps=STEPS)
    ss = np.random.SeedSequence(1).spawn(THREAD_SEEDS)
    run_epuck_compiled(loop_config(steps=10), ss[:1], CONDITIONS[0], threads=1)
    clock = ThreadClock()
    monkeypatch.setattr(_Job, "run_block", clock.wrap(_Job.run_block))
    load_before = os.getloadavg()
    rows = []
    for condition in CONDITIONS:
        times: dict[int, list[tuple[float, float, float]]] = {1: [], 2: []}
        for _ in range(REPEATS):
            for threads in (1, 2):
                wall, cpu = time.perf_counter(), time.process_time()
                idle = clock.call(partial(run_epuck_compiled, cfg, ss, condition, threads=threads))
                elapsed = (time.perf_counter() - wall, time.process_time() - cpu, idle)
                times[threads].append(elapsed)
        steps = THREAD_SEEDS * STEPS
        for threads, runs in times.items():
            walls, cpus = np.array([w for w, _, _ in runs]), np.array([c for _, c, _ in runs])
            idles = np.array([i for _, _, i in runs])
            rows.append(
                {
                    "condition": condition,
                    "seeds": THREAD_SEEDS,
                    "steps": STEPS,
                    "threads": threads,
                    "runs": REPEATS,
                    "wall_min_s": walls.min(),
                    "wall_median_s": float(np.median(walls)),
                    "cpu_min_s": cpus.min(),
                    "idle_estimate_min_s": idles.min(),
                    "idle_estimate_median_s": float(np.median(idles)),
                    "robot_steps_per_s_min_wall": steps / walls.min(),
                    "robot_steps_per_s_median_wall": steps / float(np.median(walls)),
                    "robot_steps_per_cpu_s": steps / cpus.min(),
                }
            )
    load_after = os.getloadavg()
    df = pd.DataFrame(rows)
    base = df[df.threads == 1].set_index("condition")
    for col, of in (
        ("speedup_min", "wall_min_s"),
        ("speedup_median", "wall_median_s"),
        ("speedup_idle_estimate_median", "idle_estimate_median_s"),
    ):
        df[col] = [base.loc[r.condition, of] / getattr(r, of) for r in df.itertuples()]
    df["cores_available"] = available_threads()
    df["load_1min_before"], df["load_1min_after"] = load_before[0], load_after[0]
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "epuck_threads.csv", index=False)
    print("\n" + df.to_string(index=False))
