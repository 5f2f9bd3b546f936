"""Switching-time cost, gradient and Hessian in work linear in the number of modes, compiled.

The cost is eq. (16) with the norm squared, ``J(τ) = ∫ (x − x_d)ᵀ W (x − x_d) dt``, on the
switched system of eq. (9) (mode ``σ_s`` on segment s). The forward route of
:mod:`pipeline.switching.cost` integrates one second sensitivity per pair of switches, O(m²)
states and O(m³) work per evaluation; here the same derivatives come from one backward pass of
a first and a second costate (the adjoint identity applied to the forward formulas; Johnson &
Murphey's second-order switching-time derivatives):

* forward, per segment: the state x by classical RK4 with ``steps`` equal steps (every switch
  an exact end point; the same scheme and the same J as the forward route), and for the
  Hessian the segment's state-transition matrix ``Φ_s`` (``Φ̇ = A Φ``, RK4 alongside x);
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

The reference x_d is given by samples ``(t_i, x_i)``, linearly interpolated and held constant
outside, as :class:`pipeline.trajectories.SampledTrajectory` does.
"""

from __future__ import annotations

import types
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from .kernels import affine_kernel, chase_kernel


@numba.njit(cache=True, inline="always")
def _desired(
    rt: NDArray[np.float64], rx: NDArray[np.float64], t: float, out: NDArray[np.float64]
) -> None:
    N = rt.size
    if t <= rt[0] or t >= rt[N - 1]:  # held constant outside (loops: no slice views)
        row = 0 if t <= rt[0] else N - 1
        for j in range(out.size):
            out[j] = rx[row, j]
    else:
        i = np.searchsorted(rt, t, side="right") - 1
        w = (t - rt[i]) / (rt[i + 1] - rt[i])
        for j in range(out.size):
            out[j] = (1.0 - w) * rx[i, j] + w * rx[i + 1, j]


@numba.njit(cache=True)
def _dot(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    acc = 0.0
    for i in range(a.size):
        acc += a[i] * b[i]
    return acc


@numba.njit(cache=True)
def _mv(M: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``M v`` by loops (no BLAS: the same bits on every machine)."""
    out = np.zeros(M.shape[0])
    for i in range(M.shape[0]):
        acc = 0.0
        for j in range(M.shape[1]):
            acc += M[i, j] * v[j]
        out[i] = acc
    return out


@numba.njit(cache=True)
def _mtv(M: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Mᵀ v`` by loops."""
    out = np.zeros(M.shape[1])
    for j in range(M.shape[1]):
        acc = 0.0
        for i in range(M.shape[0]):
            acc += M[i, j] * v[i]
        out[j] = acc
    return out


@numba.njit(cache=True)
def _mm(A: NDArray[np.float64], B: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """``out = A B`` by loops."""
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            acc = 0.0
            for k in range(A.shape[1]):
                acc += A[i, k] * B[k, j]
            out[i, j] = acc


@numba.njit(cache=True, inline="always")
def _quad(W: NDArray[np.float64], e: NDArray[np.float64]) -> float:
    n = e.size
    acc = 0.0
    for i in range(n):
        wi = 0.0
        for j in range(n):
            wi += W[i, j] * e[j]
        acc += e[i] * wi
    return acc


@numba.njit(cache=True, inline="always")
def _zero(
    f: NDArray[np.float64], A: NDArray[np.float64], H: NDArray[np.float64], order: int
) -> None:
    """Zero the outputs a kernel writes (loops: slices would cost a view per call)."""
    n = f.size
    for i in range(n):
        f[i] = 0.0
        if order >= 1:
            for j in range(n):
                A[i, j] = 0.0
                if order >= 2:
                    for k in range(n):
                        H[i, j, k] = 0.0


@numba.njit(cache=True, inline="always")
def builtin_field(
    p: NDArray[np.float64],
    x: NDArray[np.float64],
    order: int,
    f: NDArray[np.float64],
    A: NDArray[np.float64],
    H: NDArray[np.float64],
) -> None:
    """The project's own families behind one kernel: the family id in the row's last entry
    (0 chase, 1 affine), the family's parameters before it (read in place, no slice)."""
    if p[p.size - 1] == 0.0:
        chase_kernel(p, x, order, f, A, H)
    else:
        affine_kernel(p, x, order, f, A, H)


#: Family ids of :func:`builtin_field`.
BUILTIN_FAMILIES = {"chase_kernel": 0.0, "affine_kernel": 1.0}


@numba.njit(cache=True, inline="always")
def _field(
    p: NDArray[np.float64],
    x: NDArray[np.float64],
    order: int,
    f: NDArray[np.float64],
    A: NDArray[np.float64],
    H: NDArray[np.float64],
) -> None:
    _zero(f, A, H, order)
    builtin_field(p, x, order, f, A, H)


@numba.njit(cache=True)
def _forward(
    P: NDArray[np.float64],
    seq: NDArray[np.int64],
    x0: NDArray[np.float64],
    bounds: NDArray[np.float64],
    W: NDArray[np.float64],
    rt: NDArray[np.float64],
    rx: NDArray[np.float64],
    steps: int,
    want_phi: bool,
) -> Any:
    """RK4 of (x, J[, Φ]) segment by segment: the nodes and the field at them (of the segment's
    own mode), the segment costs, each segment's Φ and x(t_f)."""
    m = seq.size
    n = x0.size
    nodes = np.zeros((m, steps + 1, n))
    fields = np.zeros((m, steps + 1, n))
    seg_cost = np.zeros(m)
    phis = np.zeros((m, n, n))
    x = x0.copy()
    f = np.zeros(n)
    A = np.zeros((n, n))
    H = np.zeros((n, n, n))
    xd = np.zeros(n)
    order = 1 if want_phi else 0
    ks = np.zeros((4, n))
    kj = np.zeros(4)
    kp = np.zeros((4, n, n))
    ys = np.zeros(n)
    phi = np.zeros((n, n))
    ps = np.zeros((n, n))
    half = (0.0, 0.5, 0.5, 1.0)
    for s in range(m):
        p = P[seq[s]]
        a, b = bounds[s], bounds[s + 1]
        phi[:, :] = 0.0
        for i in range(n):
            phi[i, i] = 1.0
        nodes[s, 0] = x
        J = 0.0
        if b > a:
            h = (b - a) / steps
            t = a
            for it in range(steps):
                for st in range(4):
                    c = half[st] * h
                    if st == 0:
                        for i in range(n):
                            ys[i] = x[i]
                    else:
                        for i in range(n):
                            ys[i] = x[i] + c * ks[st - 1, i]
                    if want_phi:
                        if st == 0:
                            ps[:, :] = phi
                        else:
                            for i in range(n):
                                for j in range(n):
                                    ps[i, j] = phi[i, j] + c * kp[st - 1, i, j]
                    _field(p, ys, order, f, A, H)
                    for i in range(n):
                        ks[st, i] = f[i]
                    _desired(rt, rx, t + c, xd)
                    for i in range(n):
                        xd[i] = ys[i] - xd[i]
                    kj[st] = _quad(W, xd)
                    if want_phi:
                        _mm(A, ps, kp[st])
                for i in range(n):
                    fields[s, it, i] = ks[0, i]
                    x[i] = x[i] + (h / 6) * (ks[0, i] + 2 * ks[1, i] + 2 * ks[2, i] + ks[3, i])
                J = J + (h / 6) * (kj[0] + 2 * kj[1] + 2 * kj[2] + kj[3])
                if want_phi:
                    for i in range(n):
                        for j in range(n):
                            phi[i, j] = phi[i, j] + (h / 6) * (
                                kp[0, i, j] + 2 * kp[1, i, j] + 2 * kp[2, i, j] + kp[3, i, j]
                            )
                t = a + h * (it + 1)
                nodes[s, it + 1] = x
            _field(p, x, 0, f, A, H)
            fields[s, steps] = f
        else:
            for it in range(steps):
                nodes[s, it + 1] = x
        seg_cost[s] = J
        phis[s] = phi
    return nodes, fields, seg_cost, phis, x


@numba.njit(cache=True)
def _costate_rhs(
    A: NDArray[np.float64],
    H: NDArray[np.float64],
    e: NDArray[np.float64],
    W: NDArray[np.float64],
    rho: NDArray[np.float64],
    lam: NDArray[np.float64],
    order: int,
    drho: NDArray[np.float64],
    dlam: NDArray[np.float64],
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


@numba.njit(cache=True)
def _coefficients(
    p: NDArray[np.float64],
    x: NDArray[np.float64],
    t: float,
    order: int,
    rt: NDArray[np.float64],
    rx: NDArray[np.float64],
    f: NDArray[np.float64],
    A: NDArray[np.float64],
    H: NDArray[np.float64],
    e: NDArray[np.float64],
) -> None:
    """A (and H for order 2) of the mode at x, and the tracking error e at time t."""
    _field(p, x, order, f, A, H)
    _desired(rt, rx, t, e)
    for i in range(x.size):
        e[i] = x[i] - e[i]


@numba.njit(cache=True)
def switching_cost_kernel(
    P: NDArray[np.float64],
    seq: NDArray[np.int64],
    x0: NDArray[np.float64],
    bounds: NDArray[np.float64],
    W: NDArray[np.float64],
    rt: NDArray[np.float64],
    rx: NDArray[np.float64],
    steps: int,
    order: int,
) -> Any:
    """``(J, ∂J/∂τ, ∂²J/∂τ², x(t_f), segment costs)``; see the module docstring."""
    m = seq.size
    n = x0.size
    K = m - 1
    nodes, fields, seg_cost, phis, xf = _forward(P, seq, x0, bounds, W, rt, rx, steps, order >= 2)
    J = seg_cost.sum()
    grad = np.zeros(K if order >= 1 else 0)
    hess = np.zeros((K, K) if order >= 2 else (0, 0))
    if order < 1 or K == 0:
        return J, grad, hess, xf, seg_cost
    # backward pass: ρ, Λ at every switch
    rho = np.zeros(n)
    lam = np.zeros((n, n))
    rho_sw = np.zeros((K, n))
    lam_sw = np.zeros((K, n, n))
    kr = np.zeros((4, n))
    kl = np.zeros((4, n, n))
    r = np.zeros(n)
    lm = np.zeros((n, n))
    xm = np.zeros(n)
    fbuf = np.zeros(n)
    # coefficients at the step's later node (1), its middle (m) and its earlier node (0)
    A1 = np.zeros((n, n))
    H1 = np.zeros((n, n, n))
    e1 = np.zeros(n)
    Am = np.zeros((n, n))
    Hm = np.zeros((n, n, n))
    em = np.zeros(n)
    A0 = np.zeros((n, n))
    H0 = np.zeros((n, n, n))
    e0 = np.zeros(n)
    half = (0.0, 0.5, 0.5, 1.0)
    for s in range(m - 1, -1, -1):
        p = P[seq[s]]
        a, b = bounds[s], bounds[s + 1]
        if b > a:
            h = (b - a) / steps
            _coefficients(p, nodes[s, steps], b, order, rt, rx, fbuf, A1, H1, e1)
            for it in range(steps, 0, -1):
                t1 = a + h * it
                x1 = nodes[s, it]
                x0n = nodes[s, it - 1]
                f1 = fields[s, it]
                f0 = fields[s, it - 1]
                for i in range(n):
                    xm[i] = 0.5 * (x0n[i] + x1[i]) + (h / 8.0) * (f0[i] - f1[i])
                _coefficients(p, xm, t1 - h / 2, order, rt, rx, fbuf, Am, Hm, em)
                _coefficients(p, x0n, a + h * (it - 1), order, rt, rx, fbuf, A0, H0, e0)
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
        if s >= 1:
            rho_sw[s - 1] = rho
            lam_sw[s - 1] = lam
    # switch quantities
    fb = np.zeros(n)
    fa = np.zeros(n)
    Ab = np.zeros((n, n))
    Aa = np.zeros((n, n))
    Hb = np.zeros((n, n, n))
    xd = np.zeros(n)
    S = np.zeros((K, n))
    for k in range(K):
        x = nodes[k, steps]
        _field(P[seq[k]], x, order, fb, Ab, Hb)
        _field(P[seq[k + 1]], x, order, fa, Aa, Hb)
        df = fb - fa
        rk = rho_sw[k]
        grad[k] = _dot(rk, df)
        if order < 2:
            continue
        lk = lam_sw[k]
        v = _mv(lk, df) + _mtv(Ab - Aa, rk)
        for j in range(k):
            hjk = _dot(S[j], v)
            hess[j, k] = hjk
            hess[k, j] = hjk
        _desired(rt, rx, bounds[k + 1], xd)
        e = x - xd
        second = _mv(Ab, fb) - 2.0 * _mv(Aa, fb) + _mv(Aa, fa)
        hess[k, k] = _dot(df, _mv(lk, df)) + _dot(rk, second) - 2.0 * _dot(e, _mv(W, df))
        S[k] = df
        ph = phis[k + 1]
        for j in range(k + 1):
            S[j] = _mv(ph, S[j])
    return J, grad, hess, xf, seg_cost


_CORE = ("_field", "_forward", "_coefficients", "switching_cost_kernel")


def build_cost_kernel(kernel: Any) -> Any:
    """:func:`switching_cost_kernel` for modes of another family: a compiled mode kernel with
    the signature of :mod:`pipeline.switching.kernels` (compiled once per process, not cached
    on disk). The core functions are compiled anew with ``kernel`` in place of
    :func:`builtin_field`."""
    names: dict[str, Any] = dict(globals())
    names["builtin_field"] = kernel
    for name in _CORE:
        py = globals()[name].py_func
        names[name] = numba.njit(types.FunctionType(py.__code__, names, name))
    return names["switching_cost_kernel"]
