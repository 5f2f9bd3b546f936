"""The relaxed (convexified) switching problem and its optimum: a lower bound on J.

A switched schedule applies one mode's field at each instant, ``ẋ = f_{σ(t)}(x)`` (eq. 9). The
relaxed problem lets the robot apply any convex combination of the m fields,

    ẋ = Σ_i w_i(t) f_i(x),   w(t) ∈ Δ = {w ≥ 0, Σ_i w_i = 1},

under the same cost ``J = ∫_{t0}^{tf} (x − x_d)ᵀ W (x − x_d) dt`` (eq. 16, squared) from the same
x0 on the same horizon. Every switched schedule is a relaxed control (w a vertex of Δ at each
instant), so the relaxed infimum bounds every schedule's J from below; and the trajectories of
switched schedules come arbitrarily close to every relaxed one (the chattering lemma; Sager's
sum-up rounding, :mod:`pipeline.switching.rounding`), so the bound is tight: it is the
infimum of J over switched schedules with any number of switches.

**Discretization** (direct collocation). ``[t0, tf]`` is split into N equal intervals; on each,
w is constant and x is the degree-3 polynomial through the interval's start and the three
Radau IIA points, the dynamics holding there (the scheme is of order 5 in the state at interval
ends and A- and L-stable). J is an extra state collocated alongside x, so its quadrature is the
scheme's too. The nonlinear program, sparse with exact second derivatives by CasADi's automatic
differentiation, is solved by IPOPT. Direct collocation rather than multiple shooting: every
collocation state is a variable, so the chase fields (unstable far from a landmark, sharp near
one) are never integrated forward over a long stretch from a poor initial guess, and the
NLP's Jacobian and Hessian are block-sparse with one small block per interval.

The discretized optimum ``J_N`` approximates the continuous bound: restricting w to be
piecewise constant raises it, the collocation error moves it either way. :func:`relaxed_bound`
refines the mesh (N doubled) until two successive optima agree to a relative tolerance, and
reports the finest optimum less the last change as the bound, with that change as its
accuracy. IPOPT finds a local optimum of a nonconvex program: the value is a certified bound
where that optimum is global, which is checked against the schedules found (none may lie
below it).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .relaxed_collocation import solve_relaxed
from .relaxed_problem import RelaxedBound, RelaxedProblem, RelaxedSolution


def relaxed_bound(
    problem: RelaxedProblem,
    intervals: int,
    *,
    rtol: float = 1e-3,
    refinements: int = 2,
    tol: float = 1e-9,
    start: RelaxedSolution | None = None,
) -> RelaxedBound:
    """The relaxed lower bound on J by mesh refinement (see the module).

    The relaxed problem is solved on N = ``intervals`` intervals, then on 2N, 4N, … (each
    warm-started from the last) until two successive optima agree to ``rtol`` relative or
    ``refinements`` doublings were made. The bound is the finest optimum less their change.

    Parameters
    ----------
    problem
        Fields, start, horizon and cost.
    intervals
        N of the coarsest mesh.
    rtol
        Relative change of the optimum at which the mesh counts as fine enough.
    refinements
        Most doublings of the mesh (at least one is made, to measure the change).
    tol
        IPOPT's tolerance.
    start
        Where the coarsest solve starts (:func:`solve_relaxed`), e.g. a switched schedule
        (:func:`~.relaxed_collocation.schedule_start`).
    """
    started = time.perf_counter()
    sols = [solve_relaxed(problem, intervals, tol=tol, start=start)]
    change = float("inf")
    for _ in range(max(1, refinements)):
        sols.append(solve_relaxed(problem, 2 * sols[-1].intervals, start=sols[-1], tol=tol))
        change = abs(sols[-1].cost - sols[-2].cost)
        if change <= rtol * abs(sols[-1].cost):
            break
    fine = sols[-1]
    return RelaxedBound(
        bound=max(0.0, fine.cost - change),
        accuracy=change,
        converged=change <= rtol * abs(fine.cost),
        solutions=sols,
        wall_time=time.perf_counter() - started,
        simulated=simulate_relaxed(problem, fine),
    )


def simulate_relaxed(
    problem: RelaxedProblem, solution: RelaxedSolution, substeps: int = 20
) -> float:
    """J of the relaxed control ``solution.weights`` (held on each mesh interval) integrated
    from x0 by classical RK4, ``substeps`` steps per interval, with every field on its true
    branch at every stage (the branches re-read from the state): the check of a collocation
    optimum against the system it discretizes."""
    n, m = problem.x0.size, len(problem.fields)
    x, w, b = ca.SX.sym("x", n), ca.SX.sym("w", m), ca.SX.sym("b", m)
    mix = sum((w[i] * problem.fields[i](x, b[i]) for i in range(m)), ca.SX.zeros(n))
    F = ca.Function("F", [x, w, b], [mix])
    W = problem.cost.matrix()

    def rhs(xx: NDArray[np.float64], ww: NDArray[np.float64]) -> NDArray[np.float64]:
        br = problem.branch_values(xx[None, :])[:, 0]
        return np.asarray(F(xx, ww, br), dtype=float).reshape(-1)

    def loss(t: float, xx: NDArray[np.float64]) -> float:
        e = xx - np.asarray(problem.cost.desired(t), dtype=float)
        return float(e @ W @ e)

    xs = problem.x0.copy()
    J = 0.0
    for k in range(solution.intervals):
        ww = solution.weights[k]
        a, h = solution.grid[k], (solution.grid[k + 1] - solution.grid[k]) / substeps
        for s in range(substeps):
            t = a + s * h
            k1 = rhs(xs, ww)
            k2 = rhs(xs + h / 2 * k1, ww)
            k3 = rhs(xs + h / 2 * k2, ww)
            k4 = rhs(xs + h * k3, ww)
            J += (
                h
                / 6
                * (
                    loss(t, xs)
                    + 2 * loss(t + h / 2, xs + h / 2 * k1)
                    + 2 * loss(t + h / 2, xs + h / 2 * k2)
                    + loss(t + h, xs + h * k3)
                )
            )
            xs = xs + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return float(J)
