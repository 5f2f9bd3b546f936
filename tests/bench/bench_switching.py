"""Switching-time optimizer benchmarks (``make bench``): the trust-region Newton method beside
the baselines an expert would use instead (SciPy L-BFGS-B with the exact gradient, SciPy
trust-constr with the exact gradient and Hessian, BFGS with finite differences), one run, side
by side, on fig3, the linear benchmark, fishing from three starts and fig6's schedule (about 190
modes), with SwitchTimeOpt.jl's published figures as a labelled row; and how the cost
of a simulation grows with the number of modes on both derivative routes.

The user-mode targets (``test_bench_user_mode_target``): modes written as Python callables (and
the library's ``linear_mode``), in units u of one SciPy DOP853 simulation of the fishing problem
measured in the same process, each beside L-BFGS-B and trust-constr on the same problem; their
times, evaluations, iterations, final J and the target go in pytest-benchmark's JSON
(``extra_info``) and in a table printed at the end.

Writes ``results/bench/switching_baselines.csv``, ``switching_scaling.csv``,
``switching_scaling.png`` and ``switching_user_modes.csv``.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import Bounds, LinearConstraint, minimize

from pipeline.control import ChaseParameters, chase_modes
from pipeline.io.scenario import load_scenario
from pipeline.scenario_numerics import (
    desired_trajectory,
    initial_state,
    scenario_modes,
    sequence_indices,
)
from pipeline.switching import (
    Mode,
    QuadraticTracking,
    SwitchingProblem,
    evaluate_switching_cost,
    linear_mode,
    optimize_switching_times,
)
from pipeline.switching.kernels import CompiledMode, kernel_callables
from pipeline.switching.simulate import time_grid
from pipeline.trajectories import LineTrajectory

from ..conftest import SCENARIOS
from ..switching.python_modes import python_linear_mode
from ..switching.test_adjoint import fishing_kernel
from ..switching.test_cost import A1, A2, fishing_modes
from ..switching.test_optimize import FISH_TAU

OUT = Path(os.environ.get("BEAMTRACK_RESULTS", "results")) / "bench"


def compiled_fishing() -> list[Mode]:
    """The fishing modes as a compiled family (the costate route)."""
    modes = []
    for u in (0.0, 1.0):
        c = CompiledMode(fishing_kernel, np.array([u]))
        f, jac, hess, both = kernel_callables(c, 2)
        modes.append(Mode(f, jac, hess, f"u={u}", both, compiled=c))
    return modes


def fig6_schedule() -> dict:  # type: ignore[type-arg]
    """fig6's committed heuristic schedule (about 190 chase modes over 226 s), its times moved by
    up to 0.05 s: a large problem from a start near a good local optimum."""
    sc = load_scenario(SCENARIOS / "fig6.toml")
    ref = json.loads((SCENARIOS.parent / "results/reference/schedules/fig6.json").read_text())
    _, desired = desired_trajectory(sc)
    t = time_grid(0.0, sc.simulation.duration, sc.simulation.dt, [])
    tau = np.array(ref["times"])
    gaps = np.diff(np.concatenate([[0.0], tau, [sc.simulation.duration]]))
    shift = 0.05 * np.sin(np.arange(1.0, tau.size + 1.0)) * np.minimum(gaps[:-1], gaps[1:])
    return {
        "modes": scenario_modes(sc),
        "seq": sequence_indices(sc, ref["sequence"]),
        "x0": initial_state(sc, desired),
        "t0": 0.0,
        "tf": sc.simulation.duration,
        "tau0": tau + shift,
        "cost": QuadraticTracking.sampled(np.array(sc.optimize.weight), t, desired.sample(t)),
        "steps": sc.optimize.steps,
    }


def problems() -> list[tuple[str, dict]]:  # type: ignore[type-arg]
    sc = load_scenario(SCENARIOS / "fig3.toml")
    traj, _ = desired_trajectory(sc)
    assert sc.schedule is not None and traj is not None
    fig3 = {
        "modes": scenario_modes(sc),
        "seq": sequence_indices(sc, sc.schedule.sequence),
        "x0": initial_state(sc),
        "t0": 0.0,
        "tf": sc.simulation.duration,
        "tau0": np.array(sc.schedule.times),
        "cost": QuadraticTracking.sampled(np.array(sc.optimize.weight), traj.t, traj.x),
        "steps": 30,
    }
    zero = QuadraticTracking.constant(np.eye(2), np.zeros(2))
    lin2 = {
        "modes": [linear_mode(A1), linear_mode(A2)],
        "seq": [0, 1],
        "x0": [1.0, 1.0],
        "t0": 0.0,
        "tf": 1.0,
        "tau0": np.array([0.5]),
        "cost": zero,
        "steps": 40,
    }
    lin4 = {**lin2, "seq": [0, 1, 0, 1], "tau0": np.array([0.2, 0.5, 0.8]), "steps": 100}
    fish = {
        "modes": compiled_fishing(),
        "seq": [0, 1] * 4 + [0],
        "x0": [0.5, 0.7],
        "t0": 0.0,
        "tf": 12.0,
        "tau0": np.linspace(0, 12, 10)[1:-1],
        "cost": QuadraticTracking.constant(np.eye(2), np.ones(2)),
        "steps": 60,
    }
    fish_pub = {**fish, "tau0": np.array(FISH_TAU)}
    fish_near = {**fish, "tau0": np.array(FISH_TAU) + 0.03 * np.sin(np.arange(1.0, 9.0))}
    return [
        ("fig3 (4 modes)", fig3),
        ("linear, 2 modes", lin2),
        ("linear, 4 modes", lin4),
        ("fishing, 9 modes, equal spacing", fish),
        ("fishing, from SwitchTimeOpt.jl's optimum", fish_pub),
        ("fishing, 0.03 s from that optimum", fish_near),
        ("fig6 schedule, times moved (about 190 modes)", fig6_schedule()),
    ]


#: SwitchTimeOpt.jl's own figures for its fishing example (its paper and README: 51-177 cost
#: evaluations, 0.27-0.65 s, on its authors' machine): quoted, not a run here.
PUBLISHED = [
    {
        "problem": "fishing, 9 modes (published)",
        "method": "SwitchTimeOpt.jl (Ipopt, exact Hessian), reported",
        "simulations": "51-177",
        "wall_time_s": "0.27-0.65",
    }
]


class Counted:
    """J, ∂J/∂τ and ∂²J/∂τ² of one problem at sorted, clipped τ, counting simulations."""

    def __init__(self, p: dict) -> None:  # type: ignore[type-arg]
        self.p = p
        self.n = 0

    def ev(self, tau: np.ndarray, order: int):  # type: ignore[no-untyped-def]
        p = self.p
        self.n += 1
        order_idx = np.argsort(tau, kind="stable")
        srt = np.clip(tau[order_idx], p["t0"], p["tf"])
        e = evaluate_switching_cost(
            SwitchingProblem(p["modes"], p["seq"], p["x0"], p["t0"], p["tf"], p["cost"]),
            srt,
            order=order,
            steps=p["steps"],
        )
        return e, order_idx

    def J(self, tau: np.ndarray) -> float:
        return float(self.ev(tau, 0)[0].cost)

    def grad(self, tau: np.ndarray) -> np.ndarray:
        e, idx = self.ev(tau, 1)
        g = np.empty_like(e.gradient)
        g[idx] = e.gradient
        return g

    def hess(self, tau: np.ndarray) -> np.ndarray:
        e, idx = self.ev(tau, 2)
        H = np.empty_like(e.hessian)
        H[np.ix_(idx, idx)] = e.hessian
        return H


def baselines(p: dict) -> list[tuple[str, object]]:  # type: ignore[type-arg]
    """SciPy's methods, each with what an expert would feed it."""
    k = len(p["tau0"])
    order = LinearConstraint(np.eye(k)[1:] - np.eye(k)[:-1], 0.0, np.inf) if k > 1 else ()
    bounds = Bounds(p["t0"], p["tf"])

    def lbfgsb(c: Counted):  # type: ignore[no-untyped-def]
        return minimize(
            c.J,
            p["tau0"],
            jac=c.grad,
            method="L-BFGS-B",
            bounds=bounds,
            options={"maxiter": 2000, "ftol": 1e-15, "gtol": 1e-9},
        )

    def trust_constr(c: Counted):  # type: ignore[no-untyped-def]
        return minimize(
            c.J,
            p["tau0"],
            jac=c.grad,
            hess=c.hess,
            method="trust-constr",
            bounds=bounds,
            constraints=order,
            options={"maxiter": 1000, "gtol": 1e-9, "xtol": 1e-12},
        )

    def bfgs_fd(c: Counted):  # type: ignore[no-untyped-def]
        return minimize(c.J, p["tau0"], method="BFGS", options={"gtol": 1e-9, "maxiter": 500})

    out: list[tuple[str, object]] = [
        ("scipy L-BFGS-B, exact gradient", lbfgsb),
        ("scipy trust-constr, exact gradient and Hessian", trust_constr),
    ]
    if k <= 20:
        out.append(("scipy BFGS, finite-difference gradient", bfgs_fd))
    return out


def test_bench_newton_vs_baselines() -> None:
    rows: list[dict[str, object]] = []
    for name, p in problems():
        optimize_switching_times(
            SwitchingProblem(p["modes"], p["seq"], p["x0"], p["t0"], p["tf"], p["cost"]),
            p["tau0"],
            steps=p["steps"],
            max_iter=1,
        )
        t = time.perf_counter()
        ours = optimize_switching_times(
            SwitchingProblem(p["modes"], p["seq"], p["x0"], p["t0"], p["tf"], p["cost"]),
            p["tau0"],
            steps=p["steps"],
        )
        rows.append(
            {
                "problem": name,
                "method": "trust-region Newton, exact Hessian (this project)",
                "iterations": ours.iterations,
                "simulations": ours.evaluations,
                "final_cost": ours.cost,
                "wall_time_s": time.perf_counter() - t,
            }
        )
        for label, run in baselines(p):
            c = Counted(p)
            t = time.perf_counter()
            res = run(c)  # type: ignore[operator]
            rows.append(
                {
                    "problem": name,
                    "method": label,
                    "iterations": int(res.nit),
                    "simulations": c.n,
                    "final_cost": float(res.fun),
                    "wall_time_s": time.perf_counter() - t,
                }
            )
    df = pd.concat([pd.DataFrame(rows), pd.DataFrame(PUBLISHED)], ignore_index=True)
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "switching_baselines.csv", index=False)
    print("\n" + df.to_string(index=False))


def test_bench_scaling_with_modes() -> None:
    lms = np.array([[-0.5, 3.0], [0.5, 3.0]])
    modes = chase_modes(lms, ChaseParameters(q=(0.002, 1, 1, 1)))
    ref_fn = LineTrajectory((0.0, 0.0), np.pi / 2, 0.1)
    T = 20.0
    t = np.linspace(0, T, 1001)
    cost = QuadraticTracking.sampled(np.array([1.0, 1, 0, 0, 0]), t, ref_fn.sample(t))
    x0 = np.array([0.0, 0.0, np.pi / 2, 0.1, 0.0])
    rows = []
    for m in (5, 10, 20, 40, 60, 100, 200):
        seq = [i % 2 for i in range(m)]
        tau0 = np.linspace(0, T, m + 1)[1:-1]
        for method in ("forward", "adjoint"):
            if method == "forward" and m > 60:
                continue
            problem = SwitchingProblem(modes, seq, x0, 0.0, T, cost)
            evaluate_switching_cost(problem, tau0, order=2, steps=10, method=method)  # compiles
            reps = 3 if method == "forward" else 20
            start = time.perf_counter()
            for _ in range(reps):
                evaluate_switching_cost(problem, tau0, order=2, steps=10, method=method)
            rows.append(
                {
                    "modes": m,
                    "method": method,
                    "seconds_per_simulation_with_hessian": (time.perf_counter() - start) / reps,
                }
            )
    df = pd.DataFrame(rows)
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "switching_scaling.csv", index=False)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for method, g in df.groupby("method"):
        ax.loglog(g["modes"], g["seconds_per_simulation_with_hessian"], "o-", label=method)
    ax.set_xlabel("modes")
    ax.set_ylabel("s per simulation with exact Hessian")
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "switching_scaling.png", dpi=100)
    plt.close(fig)
    print("\n" + df.to_string(index=False))


# --- user-written modes against the targets, in units of one DOP853 simulation -----------------

#: The targets (u), from the issue that set them.
TARGETS = {
    "fishing, Python modes, equal spacing": 14.0,
    "fishing, Python modes, from SwitchTimeOpt.jl's times": 5.0,
    "linear, 2 Python modes": 1.0,
    "linear, 2 modes, linear_mode": 0.2,
}
USER_ROWS: list[dict[str, Any]] = []


def fishing_dop853() -> float:
    """One simulation of the fishing problem by SciPy's DOP853 at its default tolerances: state
    and cost J together, segment by segment under SwitchTimeOpt.jl's schedule; returns J."""
    bounds = np.concatenate([[0.0], FISH_TAU, [12.0]])
    y = np.array([0.5, 0.7, 0.0])
    for s in range(bounds.size - 1):
        u = float(s % 2)

        def rhs(t: float, z: np.ndarray, u: float = u) -> list[float]:
            return [
                z[0] - z[0] * z[1] - 0.4 * z[0] * u,
                -z[1] + z[0] * z[1] - 0.2 * z[1] * u,
                (z[0] - 1.0) ** 2 + (z[1] - 1.0) ** 2,
            ]

        y = solve_ivp(rhs, (bounds[s], bounds[s + 1]), y, method="DOP853").y[:, -1]
    return float(y[2])


@pytest.fixture(scope="module")
def unit() -> float:
    """u (s): the fastest of 30 DOP853 simulations of the fishing problem in this process."""
    fishing_dop853()
    best = np.inf
    for _ in range(30):
        t = time.perf_counter()
        fishing_dop853()
        best = min(best, time.perf_counter() - t)
    return float(best)


def user_problems() -> dict[str, dict[str, Any]]:
    fish = {
        "modes": fishing_modes(),
        "seq": [0, 1] * 4 + [0],
        "x0": [0.5, 0.7],
        "t0": 0.0,
        "tf": 12.0,
        "tau0": np.linspace(0, 12, 10)[1:-1],
        "cost": QuadraticTracking.constant(np.eye(2), np.ones(2)),
        "steps": 60,
    }
    lin = {
        "modes": [python_linear_mode(A1), python_linear_mode(A2)],
        "seq": [0, 1],
        "x0": [1.0, 1.0],
        "t0": 0.0,
        "tf": 1.0,
        "tau0": np.array([0.5]),
        "cost": QuadraticTracking.constant(np.eye(2), np.zeros(2)),
        "steps": 40,
    }
    names = list(TARGETS)
    return {
        names[0]: fish,
        names[1]: {**fish, "tau0": np.array(FISH_TAU)},
        names[2]: lin,
        names[3]: {**lin, "modes": [linear_mode(A1), linear_mode(A2)]},
    }


def _ours(p: dict[str, Any]) -> Callable[[], dict[str, Any]]:
    problem = SwitchingProblem(p["modes"], p["seq"], p["x0"], p["t0"], p["tf"], p["cost"])

    def run() -> dict[str, Any]:
        r = optimize_switching_times(problem, p["tau0"], steps=p["steps"])
        return {"iterations": r.iterations, "evaluations": r.evaluations, "final_cost": r.cost}

    return run


def _scipy(p: dict[str, Any], label: str) -> Callable[[], dict[str, Any]]:
    method = dict(baselines(p))[label]

    def run() -> dict[str, Any]:
        c = Counted(p)
        res = method(c)  # type: ignore[operator]
        return {"iterations": int(res.nit), "evaluations": c.n, "final_cost": float(res.fun)}

    return run


USER_METHODS = [
    "trust-region Newton, exact Hessian (this project)",
    "scipy L-BFGS-B, exact gradient",
    "scipy trust-constr, exact gradient and Hessian",
]


@pytest.mark.parametrize("method", USER_METHODS)
@pytest.mark.parametrize("name", list(TARGETS))
def test_bench_user_mode_target(benchmark, unit: float, name: str, method: str) -> None:  # type: ignore[no-untyped-def]
    p = user_problems()[name]
    run = _ours(p) if method == USER_METHODS[0] else _scipy(p, method)
    run()  # compiles, or loads the compiled cost kernel from the on-disk cache
    times: list[float] = []

    def timed() -> dict[str, Any]:
        t = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t)
        return out

    rounds = 20 if name.startswith("linear") else 3
    out = benchmark.pedantic(timed, rounds=rounds, iterations=1)
    best = min(times)
    row = {
        "problem": name,
        "method": method,
        "iterations": out["iterations"],
        "evaluations": out["evaluations"],
        "final_cost": out["final_cost"],
        "best_s": best,
        "best_u": best / unit,
        "target_u": TARGETS[name] if method == USER_METHODS[0] else float("nan"),
        "u_s": unit,
    }
    benchmark.extra_info.update(row)
    USER_ROWS.append(row)


def test_bench_user_mode_table() -> None:
    """The rows of :func:`test_bench_user_mode_target` as one table (printed and written)."""
    df = pd.DataFrame(USER_ROWS)
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "switching_user_modes.csv", index=False)
    if not df.empty:
        u = float(df["u_s"].iloc[0])
        print(f"\nu = one DOP853 simulation of the fishing problem = {u * 1e3:.2f} ms")
        cols = ["problem", "method", "iterations", "evaluations", "final_cost", "best_u"]
        print(df[[*cols, "target_u"]].to_string(index=False, float_format=lambda v: f"{v:.6g}"))
