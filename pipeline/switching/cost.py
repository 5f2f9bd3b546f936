"""Switching-time cost with exact first and second derivatives (paper eqs. 15-16; [10]).

For the switched system ``ẋ = f_{σ(i)}(x)`` on ``[τ_i, τ_{i+1})`` (eq. 9) with interior switching
times ``τ_1 ≤ … ≤ τ_K`` and the squared tracking cost

    J(τ) = ∫_{t0}^{tf} (x − x_d(t))ᵀ W (x − x_d(t)) dt                                  (eq. 16²)

the derivatives follow from forward sensitivities (eqs. (T.3)-(T.9) of docs/method/switching.md).
Switch k goes from mode "bef" to mode "aft";
``Δf_k = f_bef(x(τ_k)) − f_aft(x(τ_k))``, ``A = ∂f/∂x`` and ``∇²f`` of the active mode,
``e = x − x_d``:

* ``S_k = ∂x/∂τ_k`` is zero before ``τ_k``, starts at ``Δf_k`` and obeys ``Ṡ_k = A S_k``;
  ``∂J/∂τ_k = ∫_{τ_k}^{tf} 2 eᵀ W S_k dt``.
* ``S_jk = ∂²x/∂τ_j∂τ_k`` (j ≤ k) is zero before ``τ_k`` and obeys
  ``Ṡ_jk = A S_jk + ∇²f[S_j, S_k]``; it starts at ``(A_bef − A_aft) S_j(τ_k)`` for j < k and at
  ``A_bef f_bef − 2 A_aft f_bef + A_aft f_aft`` for j = k.
* ``∂²J/∂τ_j∂τ_k = ∫_{τ_k}^{tf} 2 (S_jᵀ W S_k + eᵀ W S_jk) dt``, minus ``2 e(τ_k)ᵀ W Δf_k`` when
  j = k (the moving lower limit).

x, every S, every S_jk and the three integrals are integrated together with classical RK4, one
segment per mode, each segment split into the same number of equal steps so that every switch is
an exact end point and the discretized cost is a smooth function of τ.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import kernels
from .adjoint import switching_cost_kernel
from .defaults import DEFAULT_STEPS
from .kernels import BUILTIN_FAMILIES, CompiledMode
from .modes import Mode
from .problem import DesiredFunction, QuadraticTracking, SwitchingProblem
from .user_modes import python_family, user_cost_kernel


@dataclass(frozen=True)
class CostEvaluation:
    """J, its gradient (K,) and Hessian (K, K) in the interior switching times, and the state
    at the end of the horizon."""

    cost: float
    gradient: NDArray[np.float64]
    hessian: NDArray[np.float64]
    final_state: NDArray[np.float64]
    segment_costs: NDArray[np.float64]


#: Index pairs (j, k') of the second sensitivities S_jk.
Pairs = tuple[NDArray[np.int64], NDArray[np.int64]]


def _pairs(k: int) -> Pairs:
    """Index pairs (j, k') with j ≤ k' < k, ordered by k' then j."""
    js, ks = [], []
    for kk in range(k):
        for j in range(kk + 1):
            js.append(j)
            ks.append(kk)
    return np.array(js, dtype=np.int64), np.array(ks, dtype=np.int64)


State = tuple[NDArray[np.float64], ...]


def _segment_rhs(
    mode: Mode, ns: int, pairs: Pairs, W: NDArray[np.float64], ref: DesiredFunction
) -> Callable[[float, State], State]:
    """Right-hand side of (x, S, S_jk, J, ∂J, ∂²J) on one segment, ``ns`` switches behind and
    the second sensitivities of the index ``pairs`` active."""
    pj, pk = pairs
    npairs = pj.size

    def rhs(t: float, y: State) -> State:
        xs, Ss, Sjks = y[0], y[1], y[2]
        e = xs - ref(t)
        We = W @ e
        dJ = np.array([e @ We])
        if ns == 0:
            return (mode.f(xs), Ss, Sjks, dJ, np.zeros(0), np.zeros(0))
        if npairs == 0:
            f, A = mode.f(xs), mode.jac(xs)
            return (f, Ss @ A.T, Sjks, dJ, 2.0 * (Ss @ We), np.zeros(0))
        f, A, Hf = mode.all(xs)
        Sa, Sb = Ss[pj], Ss[pk]
        dSjk = Sjks @ A.T + np.einsum("ijk,pj,pk->pi", Hf, Sa, Sb)
        dH = 2.0 * (np.einsum("pi,ij,pj->p", Sa, W, Sb) + Sjks @ We)
        return (f, Ss @ A.T, dSjk, dJ, 2.0 * (Ss @ We), dH)

    return rhs


def evaluate_switching_cost(
    problem: SwitchingProblem,
    tau: ArrayLike,
    *,
    order: int = 2,
    steps: int = DEFAULT_STEPS,
    method: str = "auto",
) -> CostEvaluation:
    """J and, for ``order ≥ 1`` / ``order = 2``, its exact gradient and Hessian in τ.

    Parameters
    ----------
    problem
        The modes, the sequence of m of them, the start, the horizon and the cost.
    tau
        The m − 1 interior switching times (s), non-decreasing in ``[t0, tf]``.
    order
        0: cost only; 1: and gradient; 2: and Hessian.
    steps
        RK4 steps per segment (the integration tolerance: error O((segment / steps)⁴)).
    method
        ``"forward"``: the forward sensitivities above, for any modes (the check of the other);
        ``"adjoint"``: the compiled costate route of :mod:`pipeline.switching.adjoint`, linear
        in the number of modes, for a sampled x_d and modes of one compiled family, or Python
        callables numba compiles (:mod:`pipeline.switching.user_modes`);
        ``"auto"``: ``adjoint`` where it applies, else ``forward`` (Python callables numba
        does not compile say so in a :class:`~pipeline.switching.user_modes.UserModeWarning`).
        Both integrate x and J by the same RK4, so J agrees to rounding; the derivatives agree
        to the integration error.
    """
    bounds = _segment_bounds(len(problem.sequence), problem.t0, problem.tf, tau)
    return cost_function(problem, steps=steps, method=method)(bounds, order)


#: J and its derivatives at the segment bounds ``(t0, τ_1, …, τ_K, tf)`` (checked by the caller),
#: to the order asked (:func:`cost_function`).
CostFunction = Callable[[NDArray[np.float64], int], CostEvaluation]


def cost_function(
    problem: SwitchingProblem, *, steps: int = DEFAULT_STEPS, method: str = "auto"
) -> CostFunction:
    """``evaluate(bounds, order)``: :func:`evaluate_switching_cost` of ``problem`` at the segment
    bounds ``(t0, τ_1, …, τ_K, tf)`` (m + 1,), non-decreasing (not checked), with the route and
    every input that does not change with τ prepared once (for an optimizer's many
    evaluations). ``steps`` and ``method`` as there."""
    if method not in ("auto", "forward", "adjoint"):
        raise ValueError(f"method must be auto, forward or adjoint, got {method!r}")
    if method != "forward":
        fast = _compiled_inputs(problem.modes, problem.cost, problem.x0.size)
        if fast is not None:
            return _compiled_function(fast, problem, steps)
        if method == "adjoint":
            raise ValueError(
                "the adjoint path needs a sampled x_d and modes of one compiled family or "
                "callables numba compiles"
            )
    return functools.partial(_evaluate_forward, problem, steps=steps)


def _segment_bounds(m: int, t0: float, tf: float, tau: ArrayLike) -> NDArray[np.float64]:
    """``(t0, τ_1, …, τ_K, tf)`` for m segments, checked: K = m − 1 and non-decreasing."""
    tt = np.asarray(tau, dtype=float).reshape(-1)
    if tt.size != m - 1:
        raise ValueError(f"need {m - 1} switching times for {m} modes, got {tt.size}")
    bounds = np.concatenate([[t0], tt, [tf]])
    if np.any(np.diff(bounds) < 0):
        raise ValueError("switching times must be non-decreasing inside [t0, tf]")
    return bounds


def _rk4_segment(
    rhs: Callable[[float, State], State], y: State, a: float, h: float, steps: int
) -> State:
    """``steps`` classical RK4 steps of size h from ``(a, y)`` of all the integrated states."""
    t = a
    for _ in range(steps):
        k1 = rhs(t, y)
        k2 = rhs(t + h / 2, tuple(u + (h / 2) * v for u, v in zip(y, k1, strict=True)))
        k3 = rhs(t + h / 2, tuple(u + (h / 2) * v for u, v in zip(y, k2, strict=True)))
        k4 = rhs(t + h, tuple(u + h * v for u, v in zip(y, k3, strict=True)))
        y = tuple(
            u + (h / 6) * (p + 2 * q + 2 * r + s)
            for u, p, q, r, s in zip(y, k1, k2, k3, k4, strict=True)
        )
        t = a + h * (_ + 1)
    return y


def _evaluate_forward(
    problem: SwitchingProblem, bounds: NDArray[np.float64], order: int, *, steps: int
) -> CostEvaluation:
    """The forward-sensitivity route of :func:`evaluate_switching_cost` (see the module)."""
    modes, sequence, cost = problem.modes, problem.sequence, problem.cost
    m = len(sequence)
    K = m - 1
    W = cost.matrix()
    ref = cost.desired
    x = problem.x0.copy()
    n = x.size
    Kd = K if order >= 1 else 0
    Kh = K if order >= 2 else 0
    pj_all, pk_all = _pairs(Kh)
    S = np.zeros((Kd, n))
    Sjk = np.zeros((len(pj_all), n))
    J = 0.0
    G = np.zeros(Kd)
    H = np.zeros(len(pj_all))
    per_segment = np.zeros(m)

    for seg in range(m):
        J_start = J
        mode = modes[sequence[seg]]
        a, b = bounds[seg], bounds[seg + 1]
        ns = min(seg, Kd)  # active sensitivities: switches 0..seg-1 have happened
        npairs = ns * (ns + 1) // 2 if order >= 2 else 0
        pairs = (pj_all[:npairs], pk_all[:npairs])
        if b > a:
            rhs = _segment_rhs(mode, ns, pairs, W, ref)
            y0: State = (x, S[:ns], Sjk[:npairs], np.array([J]), G[:ns], H[:npairs])
            y = _rk4_segment(rhs, y0, a, (b - a) / steps, steps)
            x = y[0]
            S[:ns], Sjk[:npairs] = y[1], y[2]
            J = float(y[3][0])
            G[:ns], H[:npairs] = y[4], y[5]
        per_segment[seg] = J - J_start
        if seg == m - 1 or seg >= Kd:
            continue
        # switch number `seg` (0-based) at τ = b, from this mode to the next
        k = seg
        nxt = modes[sequence[seg + 1]]
        f_bef, f_aft = mode.f(x), nxt.f(x)
        dfk = f_bef - f_aft
        S[k] = dfk
        if order >= 2:
            A_bef, A_aft = mode.jac(x), nxt.jac(x)
            start = k * (k + 1) // 2
            dA = A_bef - A_aft
            for j in range(k):
                Sjk[start + j] = dA @ S[j]
            Sjk[start + k] = A_bef @ f_bef - 2.0 * (A_aft @ f_bef) + A_aft @ f_aft
            e = x - ref(b)
            H[start + k] = -2.0 * float(e @ (W @ dfk))
    hess = np.zeros((Kh, Kh))
    if Kh:
        hess[pj_all, pk_all] = H
        hess[pk_all, pj_all] = H
    return CostEvaluation(J, G.copy() if order >= 1 else np.zeros(0), hess, x, per_segment)


def _compiled_inputs(
    modes: Sequence[Mode], cost: QuadraticTracking, n: int
) -> tuple[Any, NDArray[np.float64]] | None:
    """(cost kernel, parameter table) for a sampled x_d: of the modes' compiled family when
    every mode has one of the same kernel, else of their callables compiled by numba
    (:func:`pipeline.switching.user_modes.python_family`); None where neither applies."""
    if cost.samples is None or not modes:
        return None
    compiled = tuple(mode.compiled for mode in modes)
    if all(c is not None for c in compiled):
        fast = _family_table(compiled)
        if fast is not None:
            return fast
    return python_family(tuple(modes), n)


@functools.lru_cache(maxsize=64)
def _family_table(
    compiled: tuple[CompiledMode, ...],
) -> tuple[Any, NDArray[np.float64]] | None:
    """:func:`_compiled_inputs` for the modes' compiled forms, kept for the next evaluations of
    the same modes (an optimization evaluates them many times; compiled forms compare and hash
    by identity, and the cache holds them, so a key is never reused for other modes)."""
    first = compiled[0]
    if any(c.kernel is not first.kernel or c.params.size != first.params.size for c in compiled):
        return None
    table = np.stack([c.params for c in compiled])
    family = BUILTIN_FAMILIES.get(getattr(first.kernel, "__name__", ""))
    if family is not None and first.kernel is getattr(kernels, first.kernel.__name__):
        table = np.concatenate([table, np.full((len(compiled), 1), family)], axis=1)
        table = np.ascontiguousarray(table)
        return switching_cost_kernel, table
    table = np.ascontiguousarray(table, dtype=float)
    return _user_cost_kernel(first.kernel), table


@functools.cache
def _user_cost_kernel(kernel: Any) -> Any:
    """The cost kernel of a family written by a user for the compiler (cached on disk)."""
    return user_cost_kernel(kernel, [kernel])


def _compiled_function(
    fast: tuple[Any, NDArray[np.float64]], problem: SwitchingProblem, steps: int
) -> CostFunction:
    """The compiled costate route of :func:`cost_function`."""
    assert problem.cost.samples is not None
    kernel, table = fast
    rt, rx = problem.cost.samples
    seq = np.asarray(problem.sequence, dtype=np.int64)
    W = np.ascontiguousarray(problem.cost.matrix())
    x0, nsteps = problem.x0, int(steps)

    def evaluate(bounds: NDArray[np.float64], order: int) -> CostEvaluation:
        J, g, H, xf, seg = kernel(table, seq, x0, bounds, W, rt, rx, nsteps, int(order))
        return CostEvaluation(float(J), g, H, xf, seg)

    return evaluate
