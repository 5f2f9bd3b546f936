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

**The check** (:func:`check_relaxed`). The finest optimum's weights are integrated with a
tight adaptive integrator, interval by interval from the collocated states (the defects) and
from x0 (its J), each field on the branch the NLP used. The optimum of the chase fields rides
the bearing's cut: it steers a landmark to straight behind the robot, where that field turns
hardest, and leaves on the side it came from. An integrator re-reading the branch from the
state picks a side by the last bits of θ, the robot then turns the other way (a jump of about
0.5 rad/s in ω on fig1), and the open-loop J is no longer the optimum's. The reported bound
is the finest optimum less the last mesh change and less the check's J discrepancy.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .relaxed_collocation import WEIGHT_FLOOR, solve_relaxed
from .relaxed_problem import RelaxedBound, RelaxedCheck, RelaxedProblem, RelaxedSolution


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
    check = check_relaxed(problem, fine)
    return RelaxedBound(
        bound=max(0.0, fine.cost - change - abs(check.cost - fine.cost)),
        accuracy=change,
        converged=change <= rtol * abs(fine.cost),
        solutions=sols,
        wall_time=time.perf_counter() - started,
        check=check,
    )


#: The check's integrator tolerances (CVODES, relative and absolute).
CHECK_RTOL, CHECK_ATOL = 1e-10, 1e-12
#: Output points per mesh interval of the check (the cost by Simpson's rule on them; even).
CHECK_SUBSTEPS = 20


def check_relaxed(
    problem: RelaxedProblem, solution: RelaxedSolution, substeps: int = CHECK_SUBSTEPS
) -> RelaxedCheck:
    """The a-posteriori check of a collocation optimum against the relaxed system.

    The weights ``solution.weights``, held on each mesh interval, are integrated with CVODES
    (relative tolerance :data:`CHECK_RTOL`) twice: from each interval's collocated start state
    over that interval alone (multiple shooting: ``defect`` is the largest distance, ∞-norm
    in the state's units, between where the integration ends and the collocated end state),
    and from x0 over the whole horizon (single shooting: ``cost`` is that trajectory's J, by
    Simpson's rule on ``substeps`` points per interval). Each field is evaluated on the
    branch the NLP used on that interval (``solution.branches``): at the bearing's cut
    (φ = ±π) the field is discontinuous and a trajectory touching it from one side is the
    limit of trajectories that stay on that side, while an integrator that re-read the
    branch from the state would take whichever side its last bits fall on. ``guard`` is the
    largest guard value (rad² for the chase fields, ``φ² − π²``) of a field in use along the
    single-shooting trajectory: how far the trajectory went past the cut on a continued
    branch.
    """
    n, m = problem.x0.size, len(problem.fields)
    N, S = solution.intervals, max(2, substeps + substeps % 2)
    h = float(solution.grid[1] - solution.grid[0])
    x, w, b = ca.SX.sym("x", n), ca.SX.sym("w", m), ca.SX.sym("b", m)
    mix = sum((w[i] * problem.fields[i](x, b[i]) for i in range(m)), ca.SX.zeros(n))
    out = list(np.linspace(0.0, h, S + 1)[1:])
    opts = {"abstol": CHECK_ATOL, "reltol": CHECK_RTOL}
    step = ca.integrator(
        "check", "cvodes", {"x": x, "p": ca.vertcat(w, b), "ode": mix}, 0.0, out, opts
    )
    weights = np.clip(solution.weights, 0.0, 1.0)
    branches = (
        np.zeros((N, m)) if solution.branches is None else np.asarray(solution.branches, float)
    )
    params = np.hstack([weights, branches]).T
    ends = np.asarray(step.map(N)(x0=solution.states[:-1].T, p=params)["xf"], dtype=float)
    ends = ends.reshape(n, N, S)[:, :, -1].T
    defect = float(np.max(np.abs(ends - solution.states[1:]))) if N else 0.0
    # single shooting from x0, the states at every output point
    path = np.empty((N, S + 1, n))
    xs = problem.x0.copy()
    for k in range(N):
        xf = np.asarray(step(x0=xs, p=params[:, k])["xf"], dtype=float).T
        path[k, 0], path[k, 1:] = xs, xf
        xs = xf[-1]
    times = solution.grid[:-1, None] + np.linspace(0.0, h, S + 1)[None, :]
    ref = _desired(problem, times.reshape(-1)).reshape(N, S + 1, n)
    e = path - ref
    loss = np.einsum("kpi,ij,kpj->kp", e, problem.cost.matrix(), e)
    simpson = np.ones(S + 1)
    simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
    cost = float(np.sum(loss @ simpson) * h / S / 3.0)
    guard = float("-inf")
    if problem.guard is not None:
        bb = ca.SX.sym("bb", m)
        G = ca.Function("guard", [x, bb], [problem.guard(x, bb)]).map(N * (S + 1))
        pts = path.reshape(-1, n).T
        g = np.asarray(G(pts, np.repeat(branches, S + 1, axis=0).T), dtype=float).T
        used = np.repeat(weights > WEIGHT_FLOOR, S + 1, axis=0)
        guard = float(np.max(np.where(used, g, -np.inf)))
    return RelaxedCheck(cost=cost, defect=defect, guard=guard)


def _desired(problem: RelaxedProblem, times: NDArray[np.float64]) -> NDArray[np.float64]:
    """x_d at ``times`` (P,) s: (P, n), interpolated in its samples where it has them."""
    samples = problem.cost.samples
    if samples is not None:
        ts, xd = samples
        return np.stack([np.interp(times, ts, xd[:, k]) for k in range(xd.shape[1])], axis=1)
    return np.stack([np.asarray(problem.cost.desired(float(t)), dtype=float) for t in times])
