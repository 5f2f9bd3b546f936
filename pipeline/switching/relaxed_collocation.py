"""The relaxed problem transcribed by direct collocation on one mesh and solved by IPOPT.

On each of N equal intervals of ``[t0, tf]`` the weights w are constant and x is the degree-3
polynomial through the interval's start and the three Radau IIA points, the dynamics
``ẋ = Σ_i w_i f_i(x)`` holding there; J is an extra state collocated alongside x, so its
quadrature is the scheme's too (the derivation is in :mod:`pipeline.switching.relaxed`). The
fields' branches are a parameter of the NLP, re-read from each solution until every field in
use is on its true branch (at most :data:`BRANCH_PASSES` solves).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .relaxed_problem import RelaxedProblem, RelaxedSolution

#: Radau IIA collocation points of degree 3 on [0, 1].
DEGREE = 3
#: Solves with the branches re-read from the last solution, at most (see :func:`solve_relaxed`).
BRANCH_PASSES = 4
#: A mode's weight above which its field's branch must be the true one.
WEIGHT_FLOOR = 1e-6


def _collocation(degree: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Radau IIA points ``τ_1 … τ_d`` (τ_d = 1) and the derivative matrix ``C`` (d + 1, d):
    ``p'(τ_j) = Σ_r C[r, j] p(τ_r)`` for the polynomial p through ``τ_0 = 0, τ_1, …, τ_d``."""
    tau = np.append(0.0, np.asarray(ca.collocation_points(degree, "radau"), dtype=float))
    C = np.zeros((degree + 1, degree))
    for r in range(degree + 1):
        basis = np.poly1d([1.0])
        for s in range(degree + 1):
            if s != r:
                basis *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
        dbasis = np.polyder(basis)
        for j in range(1, degree + 1):
            C[r, j - 1] = dbasis(tau[j])
    return tau[1:], C


def _interval_function(problem: RelaxedProblem, degree: int) -> Any:
    """The CasADi function of one interval: (x_start, collocation states, w, h, x_d at the
    points) → (collocation residuals, the interval's J by the scheme's quadrature)."""
    n, m = problem.x0.size, len(problem.fields)
    _, C = _collocation(degree)
    W = ca.DM(problem.cost.matrix())
    xs = ca.SX.sym("x", n)
    z = ca.SX.sym("z", n, degree)
    w = ca.SX.sym("w", m)
    h = ca.SX.sym("h")
    ref = ca.SX.sym("r", n, degree)
    br = ca.SX.sym("b", m, degree)
    x = ca.SX.sym("xx", n)
    b = ca.SX.sym("bb", m)
    mix = sum((w[i] * problem.fields[i](x, b[i]) for i in range(m)), ca.SX.zeros(n))
    F = ca.Function("F", [x, w, b], [mix])
    points = ca.horzcat(xs, z)
    # the cost as a collocated state c with c(0) = 0: c_j solve C[0, j]·0 + Σ C[r, j] c_r = h L_j
    Ls = []
    res = []
    guards = []
    for j in range(degree):
        xp = points @ ca.DM(C[:, j])
        res.append(xp - h * F(z[:, j], w, br[:, j]))
        if problem.guard is not None:
            guards.append(w * problem.guard(z[:, j], br[:, j]))
        else:
            guards.append(ca.SX.zeros(m))
        e = z[:, j] - ref[:, j]
        Ls.append(ca.mtimes([e.T, W, e]))
    Cc = C[1:, :]  # the cost polynomial's coefficients at τ_1..τ_d
    c_vals = ca.solve(ca.DM(Cc.T), h * ca.vertcat(*Ls))
    return ca.Function(
        "interval",
        [xs, z, w, h, ref, br],
        [ca.horzcat(*res), c_vals[degree - 1], ca.horzcat(*guards)],
    ).expand()


def _reference(
    problem: RelaxedProblem, grid: NDArray[np.float64], points: NDArray[np.float64]
) -> NDArray[np.float64]:
    """x_d at every collocation point: (n, d·N), interval by interval."""
    h = np.diff(grid)
    times = (grid[:-1, None] + h[:, None] * points[None, :]).reshape(-1)
    samples = problem.cost.samples
    if samples is not None:
        ts, xs = samples
        ref = np.stack([np.interp(times, ts, xs[:, k]) for k in range(xs.shape[1])])
    else:
        ref = np.stack([problem.cost.desired(float(t)) for t in times], axis=1)
    return np.asarray(ref, dtype=float)


def solve_relaxed(
    problem: RelaxedProblem,
    intervals: int,
    *,
    start: RelaxedSolution | None = None,
    tol: float = 1e-9,
    max_iter: int = 3000,
    max_time: float = 600.0,
) -> RelaxedSolution:
    """The discretized relaxed optimum on N = ``intervals`` equal intervals (see the module).

    Parameters
    ----------
    problem
        Fields, start, horizon and cost.
    intervals
        N, the number of mesh intervals (w is constant on each).
    start
        A solution on a coarser mesh to start from (its w and x interpolated onto this one);
        default: equal weights, x = x_d.
    tol
        IPOPT's tolerance.
    max_iter, max_time
        IPOPT's iteration and CPU-time (s) limits.
    """
    started = time.perf_counter()
    N = int(intervals)
    if N < 1:
        raise ValueError(f"need at least one interval, got {N}")
    n, m, d = problem.x0.size, len(problem.fields), DEGREE
    points, _ = _collocation(d)
    grid = np.linspace(problem.t0, problem.tf, N + 1)
    ref = _reference(problem, grid, points)
    step = (problem.tf - problem.t0) / N

    P = ca.MX.sym("P", n, d * N)  # the Radau points, interval by interval; the last is its end
    Wv = ca.MX.sym("W", m, N)
    B = ca.MX.sym("B", m, d * N)  # the fields' branches at the points (a parameter)
    ends = P[:, list(range(d - 1, d * N, d))]
    starts = ca.horzcat(ca.DM(problem.x0), ends[:, : N - 1]) if N > 1 else ca.DM(problem.x0)
    interval = _interval_function(problem, d).map(N, "serial")
    res, cost, guards = interval(starts, P, Wv, step, ca.DM(ref), B)
    J = ca.sum2(cost)
    g = ca.vertcat(ca.vec(res), ca.vec(ca.sum1(Wv)), ca.vec(guards))
    v = ca.vertcat(ca.vec(P), ca.vec(Wv))
    nlp = {"x": v, "p": ca.vec(B), "f": J, "g": g}
    opts: dict[str, Any] = {
        "ipopt.print_level": 0,
        "ipopt.tol": tol,
        "ipopt.max_iter": max_iter,
        "ipopt.sb": "yes",
        "ipopt.max_cpu_time": max_time,
        "print_time": False,
    }
    solver = ca.nlpsol("relaxed", "ipopt", nlp, opts)
    nres = n * d * N
    lbg = np.concatenate([np.zeros(nres), np.ones(N), np.full(m * d * N, -np.inf)])
    ubg = np.concatenate([np.zeros(nres), np.ones(N), np.zeros(m * d * N)])
    lbx = np.concatenate([np.full(n * d * N, -np.inf), np.zeros(m * N)])
    ubx = np.concatenate([np.full(n * d * N, np.inf), np.ones(m * N)])
    guess = _initial_guess(grid, points, ref, start, m)
    iterations = 0
    for _ in range(BRANCH_PASSES):
        pts = guess[: n * d * N].reshape(N * d, n)
        branches = problem.branch_values(pts)
        sol = solver(x0=guess, p=branches.T.reshape(-1), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        iterations += int(stats.get("iter_count", 0))
        guess = np.asarray(sol["x"], dtype=float).reshape(-1)
        pts = guess[: n * d * N].reshape(N * d, n)
        used = np.repeat(guess[n * d * N :].reshape(N, m), d, axis=0).T > WEIGHT_FLOOR
        true = problem.branch_values(pts)
        continued = branches + np.arctan2(np.sin(true - branches), np.cos(true - branches))
        if not np.any((np.abs(continued - true) > np.pi) & used):
            break  # every field in use is on its true branch
    pts = guess[: n * d * N].reshape(N * d, n)
    weights = guess[n * d * N :].reshape(N, m)
    states = np.vstack([problem.x0, pts[d - 1 :: d]])
    return RelaxedSolution(
        cost=float(sol["f"]),
        grid=grid,
        weights=weights,
        states=states,
        iterations=iterations,
        status=str(stats.get("return_status", "")),
        success=bool(stats.get("success", False)),
        wall_time=time.perf_counter() - started,
        branches=continued[:, d - 1 :: d].T.copy(),
    )


def _initial_guess(
    grid: NDArray[np.float64],
    points: NDArray[np.float64],
    ref: NDArray[np.float64],
    start: RelaxedSolution | None,
    m: int,
) -> NDArray[np.float64]:
    """The NLP's starting point: x = x_d at the points and equal weights, or ``start``'s x
    (linear between its boundaries) and w (held on each of its intervals)."""
    N = grid.size - 1
    times = (grid[:-1, None] + np.diff(grid)[:, None] * points[None, :]).reshape(-1)
    if start is None:
        pts = ref.T
        weights = np.full((N, m), 1.0 / m)
    else:
        pts = np.stack(
            [np.interp(times, start.grid, start.states[:, k]) for k in range(ref.shape[0])],
            axis=1,
        )
        mid = 0.5 * (grid[:-1] + grid[1:])
        idx = np.clip(np.searchsorted(start.grid, mid, side="right") - 1, 0, start.intervals - 1)
        weights = start.weights[idx]
    return np.concatenate([pts.reshape(-1), weights.reshape(-1)])


def schedule_start(
    grid: ArrayLike,
    states: ArrayLike,
    sequence: Sequence[int],
    tau: ArrayLike,
    modes: int,
) -> RelaxedSolution:
    """A switched schedule as a relaxed starting point: w the indicator of the mode active at
    each interval's midpoint, x its trajectory at the ``grid`` boundaries (``states``,
    (N + 1, n)); the schedule is ``sequence`` with interior switching times ``tau`` (s)."""
    g = np.asarray(grid, dtype=float).reshape(-1)
    mid = 0.5 * (g[:-1] + g[1:])
    seg = np.searchsorted(np.asarray(tau, dtype=float).reshape(-1), mid, side="right")
    weights = np.zeros((g.size - 1, modes))
    weights[np.arange(g.size - 1), np.asarray(sequence, dtype=int)[seg]] = 1.0
    return RelaxedSolution(
        cost=float("nan"),
        grid=g,
        weights=weights,
        states=np.asarray(states, dtype=float),
        iterations=0,
        status="schedule",
        success=True,
        wall_time=0.0,
    )
