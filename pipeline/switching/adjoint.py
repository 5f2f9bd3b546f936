"""Switching-time cost, gradient and Hessian in work linear in the number of modes, compiled.

The cost is eq. (16) with the norm squared, ``J(τ) = ∫ (x − x_d)ᵀ W (x − x_d) dt``, on the
switched system of eq. (9) (mode ``σ_s`` on segment s). The forward route of
:mod:`pipeline.switching.cost` integrates one second sensitivity per pair of switches, O(m²)
states and O(m³) work per evaluation; here the same derivatives come from one backward pass of
a first and a second costate (the adjoint identity applied to the forward formulas; Johnson &
Murphey's second-order switching-time derivatives; eqs. (T.10)-(T.16) of docs/method/switching.md):

* forward, per segment (:mod:`pipeline.switching.forward_pass`): the state x by classical RK4
  with ``steps`` equal steps (every switch an exact end point; the same scheme and the same J
  as the forward route), and for the Hessian the segment's state-transition matrix ``Φ_s``
  (``Φ̇ = A Φ``, RK4 alongside x);
* backward from ``t_f`` with ``ρ(t_f) = 0``, ``Λ(t_f) = 0`` and no jumps at switches:
  ``−ρ̇ = Aᵀρ + 2 W e`` and ``−Λ̇ = AᵀΛ + ΛA + 2 W + Σ_i ρ_i ∇²f_i`` (e = x − x_d), by RK4 in
  reversed time, the state between the stored nodes by cubic Hermite interpolation (fourth
  order, like RK4);
* with ``Δf_k = f_bef(x(τ_k)) − f_aft(x(τ_k))`` at switch k:
  ``∂J/∂τ_k = ρ(τ_k)ᵀ Δf_k``;
  ``∂²J/∂τ_j∂τ_k = S_j(τ_k)ᵀ [Λ(τ_k) Δf_k + (A_bef − A_aft)ᵀ ρ(τ_k)]`` for j < k, with
  ``S_j(τ_k) = Φ(τ_k, τ_j) Δf_j`` chained through the ``Φ_s`` (O(m² n²) products, no
  integration);
  ``∂²J/∂τ_k² = Δf_kᵀ Λ(τ_k) Δf_k + ρ(τ_k)ᵀ (A_bef f_bef − 2 A_aft f_bef + A_aft f_aft)
  − 2 e(τ_k)ᵀ W Δf_k``.

These are the derivatives of the continuous cost; they differ from those of the discretized
cost (and from the forward route's) by the integration error, O(h⁴) in the step h. Integration
work is O(m · steps · n³) per evaluation whatever the order; the Hessian adds O(m² n²).

The desired trajectory x_d is given by samples ``(t_i, x_i)``, linearly interpolated and held
constant outside, as :class:`pipeline.trajectories.SampledTrajectory` does.
"""

from __future__ import annotations

import sys
import types
import uuid
from typing import Any, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from ..numba_cache import use_numba_cache
from . import forward_pass as _forward_module
from .compiled_linalg import desired_at, dot, matvec
from .forward_pass import (
    ForwardPass,
    KernelProblem,
    forward_pass,
    mode_coefficients,
    mode_field,
    segment,
)

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

Array = NDArray[np.float64]


@numba.njit(cache=True)
def _costate_rhs(
    A: Array,
    H: Array,
    e: Array,
    W: Array,
    rho: Array,
    lam: Array,
    order: int,
    drho: Array,
    dlam: Array,
) -> None:
    """Reversed-time derivatives ``Aᵀρ + 2We`` and ``AᵀΛ + ΛA + 2W + Σ ρ_i ∇²f_i`` at a state
    whose Jacobian A, second derivative H and tracking error e are given."""
    n = e.size
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += A[j, i] * rho[j] + 2.0 * W[i, j] * e[j]
        drho[i] = acc
    if order >= 2:
        for i in range(n):
            for j in range(n):
                acc = 2.0 * W[i, j]
                for k in range(n):
                    acc += A[k, i] * lam[k, j] + lam[i, k] * A[k, j] + rho[k] * H[k, i, j]
                dlam[i, j] = acc


class SwitchCostates(NamedTuple):
    """The costates at the switches, after the backward pass.

    Attributes
    ----------
    rho
        ρ(τ_k) (m − 1, n).
    lam
        Λ(τ_k) (m − 1, n, n) (zero unless asked for).
    """

    rho: Array
    lam: Array


@numba.njit(cache=True, inline="always")
def _backward_segment(prob: KernelProblem, s: int, fwd: ForwardPass, order: int, work: Any) -> None:
    """RK4 of ρ (and Λ for ``order`` 2) in reversed time over segment s, ``[a, b]`` (b > a) of
    mode p, ρ and Λ (the first two buffers of ``work``) in place, the state between its nodes
    by cubic Hermite interpolation."""
    rho, lam, kr, kl, r, lm, xm, fbuf, A1, H1, e1, Am, Hm, em, A0, H0, e0 = work
    p, a, b, nodes, fields = segment(prob, fwd, s)
    W, rt, rx = prob.W, prob.rt, prob.rx
    n = rho.size
    steps = nodes.shape[0] - 1
    half = (0.0, 0.5, 0.5, 1.0)
    h = (b - a) / steps
    mode_coefficients(p, nodes[steps], b, order, rt, rx, fbuf, A1, H1, e1)
    for it in range(steps, 0, -1):
        t1 = a + h * it
        x1 = nodes[it]
        x0n = nodes[it - 1]
        f1 = fields[it]
        f0 = fields[it - 1]
        for i in range(n):
            xm[i] = 0.5 * (x0n[i] + x1[i]) + (h / 8.0) * (f0[i] - f1[i])
        mode_coefficients(p, xm, t1 - h / 2, order, rt, rx, fbuf, Am, Hm, em)
        mode_coefficients(p, x0n, a + h * (it - 1), order, rt, rx, fbuf, A0, H0, e0)
        for st in range(4):
            c = half[st] * h
            if st == 0:
                r[:] = rho
                lm[:, :] = lam
            else:
                for i in range(n):
                    r[i] = rho[i] + c * kr[st - 1, i]
                if order >= 2:
                    for i in range(n):
                        for j in range(n):
                            lm[i, j] = lam[i, j] + c * kl[st - 1, i, j]
            if st == 0:
                _costate_rhs(A1, H1, e1, W, r, lm, order, kr[st], kl[st])
            elif st < 3:
                _costate_rhs(Am, Hm, em, W, r, lm, order, kr[st], kl[st])
            else:
                _costate_rhs(A0, H0, e0, W, r, lm, order, kr[st], kl[st])
        for i in range(n):
            rho[i] = rho[i] + (h / 6) * (kr[0, i] + 2 * kr[1, i] + 2 * kr[2, i] + kr[3, i])
        if order >= 2:
            for i in range(n):
                for j in range(n):
                    lam[i, j] = lam[i, j] + (h / 6) * (
                        kl[0, i, j] + 2 * kl[1, i, j] + 2 * kl[2, i, j] + kl[3, i, j]
                    )
        # the earlier node is the next step's later node
        A1[:, :] = A0
        H1[:, :, :] = H0
        e1[:] = e0


@numba.njit(cache=True)
def _backward(prob: KernelProblem, fwd: ForwardPass, order: int) -> SwitchCostates:
    """ρ and (for order 2) Λ at every switch, by RK4 backward from ``t_f``."""
    m, n = prob.seq.size, fwd.nodes.shape[2]
    rho = np.zeros(n)
    lam = np.zeros((n, n))
    rho_sw = np.zeros((m - 1, n))
    lam_sw = np.zeros((m - 1, n, n))
    # the costates (integrated in place), stage slopes and arguments, the midpoint, a field
    # buffer, and the coefficients at a step's later node (1), its middle (m) and its earlier
    # node (0)
    work = (
        rho, lam, np.zeros((4, n)), np.zeros((4, n, n)), np.zeros(n), np.zeros((n, n)),
        np.zeros(n), np.zeros(n), np.zeros((n, n)), np.zeros((n, n, n)), np.zeros(n),
        np.zeros((n, n)), np.zeros((n, n, n)), np.zeros(n),
        np.zeros((n, n)), np.zeros((n, n, n)), np.zeros(n),
    )  # fmt: skip
    for s in range(m - 1, -1, -1):
        if prob.bounds[s + 1] > prob.bounds[s]:
            _backward_segment(prob, s, fwd, order, work)
        if s >= 1:
            rho_sw[s - 1] = rho
            lam_sw[s - 1] = lam
    return SwitchCostates(rho_sw, lam_sw)


@numba.njit(cache=True)
def _switch_derivatives(
    prob: KernelProblem, fwd: ForwardPass, sw: SwitchCostates, order: int, grad: Array, hess: Array
) -> None:
    """∂J/∂τ_k and (for order 2) ∂²J/∂τ_j∂τ_k from the costates at the switches, into ``grad``
    and ``hess``; see the module docstring."""
    P, seq, nodes, phis = prob.P, prob.seq, fwd.nodes, fwd.phis
    n, steps = nodes.shape[2], nodes.shape[1] - 1
    fb = np.zeros(n)
    fa = np.zeros(n)
    Ab = np.zeros((n, n))
    Aa = np.zeros((n, n))
    Hb = np.zeros((n, n, n))
    xd = np.zeros(n)
    S = np.zeros((grad.size, n))
    for k in range(grad.size):
        x = nodes[k, steps]
        mode_field(P[seq[k]], x, order, fb, Ab, Hb)
        mode_field(P[seq[k + 1]], x, order, fa, Aa, Hb)
        df = fb - fa
        rk = sw.rho[k]
        grad[k] = dot(rk, df)
        if order < 2:
            continue
        lk = sw.lam[k]
        v = matvec(lk, df) + matvec((Ab - Aa).T, rk)
        for j in range(k):
            hjk = dot(S[j], v)
            hess[j, k] = hjk
            hess[k, j] = hjk
        desired_at(prob.rt, prob.rx, prob.bounds[k + 1], xd)
        e = x - xd
        second = matvec(Ab, fb) - 2.0 * matvec(Aa, fb) + matvec(Aa, fa)
        hess[k, k] = dot(df, matvec(lk, df)) + dot(rk, second) - 2.0 * dot(e, matvec(prob.W, df))
        S[k] = df
        ph = phis[k + 1]
        for j in range(k + 1):
            S[j] = matvec(ph, S[j])


@numba.njit(cache=True)
def switching_cost_kernel(
    P: Array,
    seq: NDArray[np.int64],
    x0: Array,
    bounds: Array,
    W: Array,
    rt: Array,
    rx: Array,
    steps: int,
    order: int,
) -> Any:
    """``(J, ∂J/∂τ, ∂²J/∂τ², x(t_f), segment costs)``; see the module docstring."""
    K = seq.size - 1
    prob = KernelProblem(P, seq, x0, bounds, W, rt, rx, steps)
    fwd = forward_pass(prob, order >= 2)
    J = fwd.seg_cost.sum()
    grad = np.zeros(K if order >= 1 else 0)
    hess = np.zeros((K, K) if order >= 2 else (0, 0))
    if order >= 1 and K > 0:
        sw = _backward(prob, fwd, order)
        _switch_derivatives(prob, fwd, sw, order, grad, hess)
    return J, grad, hess, fwd.xf, fwd.seg_cost


#: The functions that call the mode kernel, directly or not: compiled anew for another family.
_CORE = (
    (_forward_module, ("mode_field", "mode_coefficients", "_forward_segment", "forward_pass")),
    (
        sys.modules[__name__],
        ("_backward_segment", "_backward", "_switch_derivatives", "switching_cost_kernel"),
    ),
)


def build_cost_kernel(kernel: Any, key: str | None = None) -> Any:
    """:func:`switching_cost_kernel` for modes of another family: a compiled mode kernel with
    the signature of :mod:`pipeline.switching.kernels`. The core functions are compiled anew
    with ``kernel`` in place of :func:`~pipeline.switching.kernels.builtin_field`.

    With a ``key`` (a digest of everything the kernel's compiled code depends on, see
    :mod:`pipeline.switching.user_modes`) the result is cached on disk as the built-in kernels
    are; without one it is compiled once per process.

    Every rebuilt function is named ``NAME_TAG``, TAG the key (or, without one, a token unique
    to this call). numba names a compiled function's symbol by its module, qualified name and a
    counter of its process, so the rebuilt functions of two families compiled by two processes
    in the same order would carry the same symbol, and a process loading both from the cache
    would run the first one loaded for both; the tag keeps every family's symbols its own.
    """
    tag = key if key is not None else uuid.uuid4().hex
    names: dict[str, Any] = {**vars(_forward_module), **globals()}
    names["builtin_field"] = kernel
    for module, core in _CORE:
        for name in core:
            original = getattr(module, name)
            py = original.py_func
            rebuilt = types.FunctionType(py.__code__, names, name)
            rebuilt.__qualname__ = f"{name}_{tag}"
            options = {k: v for k, v in original.targetoptions.items() if k != "nopython"}
            if key is not None and name == "switching_cost_kernel":
                options["cache"] = True
            names[name] = numba.njit(**options)(rebuilt)
    return names["switching_cost_kernel"]
