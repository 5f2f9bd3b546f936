"""Switching-time optimizer benchmarks (``make bench``): against BFGS with finite differences,
and how the cost of a Newton iteration grows with the number of modes.

Writes ``results/bench/switching_vs_bfgs.csv``, ``switching_scaling.csv`` and
``switching_scaling.png``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy.optimize import minimize

from pipeline.control import ChaseParameters, chase_modes
from pipeline.io.scenario import load_scenario
from pipeline.switching import (
    QuadraticTracking,
    evaluate_switching_cost,
    linear_mode,
    optimize_switching_times,
)
from pipeline.trajectories import LineReference, SampledReference, reference_function
from pipeline.world import desired_trajectory, initial_state, scenario_modes, sequence_indices

from ..conftest import SCENARIOS
from ..switching.test_cost import A1, A2, ZERO, fishing_modes

OUT = Path(os.environ.get("BEAMTRACK_RESULTS", "results")) / "bench"


def problems() -> list[tuple[str, dict]]:  # type: ignore[type-arg]
    sc = load_scenario(SCENARIOS / "fig3.toml")
    _, ref = desired_trajectory(sc)
    assert sc.schedule is not None
    fig3 = {
        "modes": scenario_modes(sc),
        "seq": sequence_indices(sc, sc.schedule.sequence),
        "x0": initial_state(sc),
        "t0": 0.0,
        "tf": sc.simulation.duration,
        "tau0": np.array(sc.schedule.times),
        "cost": QuadraticTracking(np.array(sc.optimize.weight), reference_function(ref)),
        "steps": 30,
    }
    lin = {
        "modes": [linear_mode(A1), linear_mode(A2)],
        "seq": [0, 1, 0, 1],
        "x0": [1.0, 1.0],
        "t0": 0.0,
        "tf": 1.0,
        "tau0": np.array([0.2, 0.5, 0.8]),
        "cost": ZERO,
        "steps": 100,
    }
    fish = {
        "modes": fishing_modes(),
        "seq": [0, 1] * 4 + [0],
        "x0": [0.5, 0.7],
        "t0": 0.0,
        "tf": 12.0,
        "tau0": np.linspace(0, 12, 10)[1:-1],
        "cost": QuadraticTracking(np.eye(2), lambda t: np.ones(2)),
        "steps": 60,
    }
    return [("fig3", fig3), ("linear 4 modes", lin), ("fishing 9 modes", fish)]


def test_bench_newton_vs_bfgs_fd() -> None:
    rows = []
    for name, p in problems():
        t = time.perf_counter()
        ours = optimize_switching_times(
            p["modes"], p["seq"], p["x0"], p["t0"], p["tf"], p["tau0"], p["cost"], steps=p["steps"]
        )
        t_ours = time.perf_counter() - t
        count = {"n": 0}

        def J(tau: np.ndarray, p: dict = p, count: dict = count) -> float:  # type: ignore[type-arg]
            count["n"] += 1
            srt = np.clip(np.sort(tau), p["t0"], p["tf"])
            return evaluate_switching_cost(
                p["modes"], p["seq"], p["x0"], p["t0"], p["tf"], srt, p["cost"], 0, p["steps"]
            ).cost

        target = ours.cost
        t = time.perf_counter()
        bfgs = minimize(J, p["tau0"], method="BFGS", options={"gtol": 1e-9, "maxiter": 500})
        t_bfgs = time.perf_counter() - t
        rows.append(
            {
                "problem": name,
                "method": "trust-region Newton (exact Hessian)",
                "iterations": ours.iterations,
                "simulations": ours.evaluations,
                "final_cost": ours.cost,
                "wall_time_s": t_ours,
            }
        )
        rows.append(
            {
                "problem": name,
                "method": "scipy BFGS, finite-difference gradient",
                "iterations": int(bfgs.nit),
                "simulations": count["n"],
                "final_cost": float(bfgs.fun),
                "wall_time_s": t_bfgs,
            }
        )
        assert bfgs.fun >= target - 1e-6 * max(1.0, abs(target))  # equal or worse accuracy
    df = pd.DataFrame(rows)
    ours_sims = df[df["method"].str.startswith("trust")].set_index("problem")["simulations"]
    bfgs_sims = df[df["method"].str.startswith("scipy")].set_index("problem")["simulations"]
    df["simulation_ratio_bfgs_over_newton"] = df["problem"].map(bfgs_sims / ours_sims)
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "switching_vs_bfgs.csv", index=False)
    print("\n" + df.to_string(index=False))


def test_bench_scaling_with_modes() -> None:
    lms = np.array([[-0.5, 3.0], [0.5, 3.0]])
    modes = chase_modes(lms, ChaseParameters(q=(0.002, 1, 1, 1)))
    ref_fn = LineReference((0.0, 0.0), np.pi / 2, 0.1)
    T = 20.0
    t = np.linspace(0, T, 1001)
    cost = QuadraticTracking(
        np.array([1.0, 1, 0, 0, 0]), reference_function(SampledReference(t, ref_fn.sample(t)))
    )
    x0 = np.array([0.0, 0.0, np.pi / 2, 0.1, 0.0])
    rows = []
    for m in (5, 10, 20, 30, 40, 60):
        seq = [i % 2 for i in range(m)]
        tau0 = np.linspace(0, T, m + 1)[1:-1]
        start = time.perf_counter()
        r = optimize_switching_times(modes, seq, x0, 0.0, T, tau0, cost, steps=10, max_iter=3)
        wall = time.perf_counter() - start
        rows.append(
            {
                "modes": m,
                "iterations": r.iterations,
                "simulations": r.evaluations,
                "wall_time_s": wall,
                "seconds_per_simulation": wall / r.evaluations,
            }
        )
    df = pd.DataFrame(rows)
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "switching_scaling.csv", index=False)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.loglog(df["modes"], df["seconds_per_simulation"], "o-", label="measured")
    ref = df["seconds_per_simulation"].iloc[0] * (df["modes"] / df["modes"].iloc[0]) ** 2
    ax.loglog(df["modes"], ref, "--", color="0.5", label="∝ modes²")
    ax.set_xlabel("modes")
    ax.set_ylabel("s per simulation with exact Hessian")
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "switching_scaling.png", dpi=100)
    plt.close(fig)
    print("\n" + df.to_string(index=False))
