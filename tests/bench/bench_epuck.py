"""e-puck engine throughput (``make bench``): robot-steps per second (one robot advanced one
control period, estimator included) of the batched engine at 1, 100 and 1000 seeds and of the
single-run filterpy reference engine, in one run. Writes results/bench/epuck_throughput.csv."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.sim.epuck_engine import run_epuck
from pipeline.sim.epuck_reference import run_reference

from ..sim.test_epuck_engine import loop_config

OUT = Path(os.environ.get("BEAMTRACK_RESULTS", "results")) / "bench"


def test_bench_epuck_throughput() -> None:
    rows = []
    for seeds, steps in ((1, 2000), (100, 3000), (1000, 3000)):
        cfg = loop_config(steps=steps)
        ss = np.random.SeedSequence(1).spawn(seeds)
        start = time.perf_counter()
        run_epuck(cfg, ss, "beam-updates")
        wall = time.perf_counter() - start
        rows.append(
            {
                "engine": "batched numpy",
                "seeds": seeds,
                "steps": steps,
                "wall_time_s": wall,
                "robot_steps_per_s": seeds * steps / wall,
            }
        )
    cfg = loop_config(steps=1000)
    start = time.perf_counter()
    run_reference(cfg, np.random.SeedSequence(1).spawn(1)[0], "beam-updates")
    wall = time.perf_counter() - start
    ref = 1000 / wall
    rows.append(
        {
            "engine": "reference (filterpy, one seed)",
            "seeds": 1,
            "steps": 1000,
            "wall_time_s": wall,
            "robot_steps_per_s": ref,
        }
    )
    df = pd.DataFrame(rows)
    df["speedup_over_reference"] = df["robot_steps_per_s"] / ref
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "epuck_throughput.csv", index=False)
    print("\n" + df.to_string(index=False))
