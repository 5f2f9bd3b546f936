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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kernels import chase_kernel
from .modes import Mode
from .problem import QuadraticTracking

#: A mode's vector field as a CasADi expression: (state x (n,), branch b) → ẋ (n,). The scalar
#: b picks the branch of a field that is discontinuous along a surface (the chase field's
#: bearing at φ = ±π): the field is the smooth continuation, around b, of the branch there;
#: fields without such a surface ignore it.
SymbolicField = Callable[[Any, Any], Any]

#: (state x (n,), branches b (m,)) → (m,) CasADi expression, ≤ 0 where each field's continuation
#: around its branch is the true field (the chase fields: φ² − π² of the continued bearing).
Guard = Callable[[Any, Any], Any]

#: The branch values of the m fields at states (P, n): (m, P) (the chase fields' bearings).
Branches = Callable[[NDArray[np.float64]], NDArray[np.float64]]

#: Radau IIA collocation points of degree 3 on [0, 1].
DEGREE = 3
#: Solves with the branches re-read from the last solution, at most (see :func:`solve_relaxed`).
BRANCH_PASSES = 4
#: A mode's weight above which its field's branch must be the true one.
WEIGHT_FLOOR = 1e-6


@dataclass(frozen=True)
class RelaxedProblem:
    """The relaxed problem: the m mode fields, the start and the horizon, the cost.

    Attributes
    ----------
    fields
        The m mode fields as CasADi expressions (:data:`SymbolicField`), in mode order.
    x0
        State at ``t0``, shape (n,).
    t0, tf
        The horizon (s).
    cost
        The tracking cost of eq. (16), squared (W and x_d).
    branches
        The fields' branch values at given states (:data:`Branches`); None for fields that
        are smooth everywhere.
    guard
        Where each field's continuation around its branch is the true field
        (:data:`Guard`): a field may carry weight only where its guard is ≤ 0, imposed as
        ``w_i · guard_i ≤ 0`` at every collocation point; None for smooth fields.
    """

    fields: tuple[SymbolicField, ...]
    x0: NDArray[np.float64]
    t0: float
    tf: float
    cost: QuadraticTracking
    branches: Branches | None = None
    guard: Guard | None = None

    def branch_values(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """The branch of each field at ``states`` (P, n): (m, P); zeros without branches."""
        if self.branches is None:
            return np.zeros((len(self.fields), states.shape[0]))
        return np.asarray(self.branches(states), dtype=float)

    def __post_init__(self) -> None:
        if not self.fields:
            raise ValueError("the relaxed problem needs at least one mode")
        if self.tf <= self.t0:
            raise ValueError(f"the horizon must end after it starts, got [{self.t0}, {self.tf}]")
        object.__setattr__(self, "fields", tuple(self.fields))
        object.__setattr__(self, "x0", np.ascontiguousarray(self.x0, dtype=float).reshape(-1))
        object.__setattr__(self, "t0", float(self.t0))
        object.__setattr__(self, "tf", float(self.tf))


@dataclass(frozen=True)
class RelaxedSolution:
    """The discretized relaxed optimum on one mesh.

    Attributes
    ----------
    cost
        ``J_N``, the discretized optimum (units of J).
    grid
        Interval boundaries (N + 1,), s.
    weights
        w on each interval (N, m), rows on the simplex.
    states
        x at the interval boundaries (N + 1, n).
    iterations
        IPOPT iterations.
    status
        IPOPT's return status.
    success
        Whether IPOPT reports a (locally) optimal point.
    wall_time
        Seconds spent (building and solving).
    """

    cost: float
    grid: NDArray[np.float64]
    weights: NDArray[np.float64]
    states: NDArray[np.float64]
    iterations: int
    status: str
    success: bool
    wall_time: float

    @property
    def intervals(self) -> int:
        """N, the number of mesh intervals."""
        return int(self.weights.shape[0])


@dataclass(frozen=True)
class RelaxedBound:
    """The lower bound on J with its accuracy, from a sequence of refined meshes.

    Attributes
    ----------
    bound
        The reported bound: the finest optimum less the last change between meshes (units
        of J).
    accuracy
        ``|J_{2N} − J_N|`` of the last refinement: the estimated discretization error.
    converged
        Whether the last change met the relative tolerance.
    solutions
        The optimum on each mesh, coarsest first; the last is the finest.
    wall_time
        Seconds spent over all meshes.
    simulated
        J of the finest optimum's weights simulated with the true fields
        (:func:`simulate_relaxed`): the a-posteriori check that the collocation optimum is a
        trajectory of the relaxed system.
    """

    bound: float
    accuracy: float
    converged: bool
    solutions: list[RelaxedSolution] = field(default_factory=list)
    wall_time: float = 0.0
    simulated: float = float("nan")

    @property
    def validated(self) -> bool:
        """Whether the simulated J agrees with the finest optimum to within the accuracy
        (at least 1 % of it): only then is the collocation optimum a relaxed trajectory."""
        fine = self.finest.cost
        return bool(abs(self.simulated - fine) <= max(self.accuracy, 0.01 * abs(fine)))

    @property
    def finest(self) -> RelaxedSolution:
        """The solution on the finest mesh."""
        return self.solutions[-1]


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
        (:func:`schedule_start`).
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


def chase_field_expression(row: ArrayLike) -> SymbolicField:
    """The chase field of :func:`pipeline.switching.kernels.chase_kernel` as a CasADi
    expression, for the parameter row ``row`` (:func:`~.kernels.chase_parameters_row`):
    landmark (m), LQR gain K (2, 4), exponent k of eq. (17), fade radius ε (m) and the body
    kinematics (a, b, c, e). The bearing φ = wrap(β − θ) jumps by 2π where the landmark is
    straight behind; the expression is its continuation around the branch value b (rad),
    ``b + wrap(β − θ − b)``, smooth except at φ = b ± π, and equal to φ while
    ``b + wrap(β − θ − b)`` stays in (−π, π] (:func:`chase_bearings` gives the true values)."""
    p = np.asarray(row, dtype=float).reshape(-1)
    px, py = float(p[0]), float(p[1])
    K = p[2:10].reshape(2, 4)
    k, eps = float(p[10]), float(p[11])
    a, b, c, e = (float(v) for v in p[12:16])

    def f(x: Any, branch: Any) -> Any:
        th, v, w = x[2], x[3], x[4]
        rx, ry = px - x[0], py - x[1]
        d2 = rx * rx + ry * ry
        d = ca.sqrt(d2)
        cth, sth = ca.cos(th), ca.sin(th)
        fwd, lat = rx * cth + ry * sth, ry * cth - rx * sth
        cb, sb = ca.cos(branch), ca.sin(branch)
        phi = branch + ca.atan2(lat * cb - fwd * sb, fwd * cb + lat * sb)
        h = ca.fabs(ca.cos(phi)) ** k if k != 0.0 else 1.0
        g = d2 / (d2 + eps * eps) if eps > 0 else 1.0
        z = [d * h, v, g * phi, w]
        u0 = -sum(K[0, i] * z[i] for i in range(4))
        u1 = -sum(K[1, i] * z[i] for i in range(4))
        vt = a * v + b * w
        return ca.vertcat(vt * cth, vt * sth, c * v + e * w, u0, u1)

    return f


def chase_bearings(landmarks: ArrayLike) -> Branches:
    """The bearings φ = wrap(β − θ) (rad) of the landmarks (k, 2), m, at states (P, n): (k, P),
    the branches of :func:`chase_field_expression`."""
    lm = np.asarray(landmarks, dtype=float).reshape(-1, 2)

    def bearings(states: NDArray[np.float64]) -> NDArray[np.float64]:
        x = np.asarray(states, dtype=float)
        a = np.arctan2(lm[:, 1:2] - x[None, :, 1], lm[:, 0:1] - x[None, :, 0]) - x[None, :, 2]
        return np.asarray(np.arctan2(np.sin(a), np.cos(a)))

    return bearings


def chase_guard(landmarks: ArrayLike) -> Guard:
    """The guard of the chase fields of the landmarks (k, 2), m: ``φ_i² − π²`` of each
    field's bearing continued around its branch ``b_i`` (as in :func:`chase_field_expression`),
    ≤ 0 exactly where the continuation is the true bearing wrap(β − θ)."""
    lm = np.asarray(landmarks, dtype=float).reshape(-1, 2)

    def guard(x: Any, b: Any) -> Any:
        cth, sth = ca.cos(x[2]), ca.sin(x[2])
        out = []
        for i in range(lm.shape[0]):
            rx, ry = float(lm[i, 0]) - x[0], float(lm[i, 1]) - x[1]
            fwd, lat = rx * cth + ry * sth, ry * cth - rx * sth
            cb, sb = ca.cos(b[i]), ca.sin(b[i])
            phi = b[i] + ca.atan2(lat * cb - fwd * sb, fwd * cb + lat * sb)
            out.append(phi * phi - np.pi * np.pi)
        return ca.vertcat(*out)

    return guard


def symbolic_fields(modes: Sequence[Mode]) -> tuple[SymbolicField, ...]:
    """The CasADi fields of chase modes (:func:`chase_field_expression` of each mode's
    compiled parameter row).

    Raises
    ------
    ValueError
        When a mode is not a compiled chase mode.
    """
    out = []
    for i, mode in enumerate(modes):
        compiled = mode.compiled
        if compiled is None or compiled.kernel is not chase_kernel:
            raise ValueError(f"mode {i} ({mode.name!r}) is not a chase mode: no symbolic field")
        out.append(chase_field_expression(compiled.params))
    return tuple(out)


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
