"""The forward pass of the costate route of :mod:`pipeline.switching.adjoint`, compiled.

Per segment of the switched system (eq. 9), classical RK4 with ``steps`` equal steps (every
switch an exact end point) of the state x, the cost ``J = ∫ (x − x_d)ᵀ W (x − x_d) dt``
(eq. 16 squared) and, for the Hessian, the segment's state-transition matrix ``Φ_s``
(``Φ̇ = A Φ``); and the mode field through the family kernel
(:func:`pipeline.switching.kernels.builtin_field`, replaced by
:func:`pipeline.switching.adjoint.build_cost_kernel` for another family).
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from .kernels import builtin_field
from .loops import desired_at, matmul_into, quadratic_form

Array = NDArray[np.float64]


@numba.njit(cache=True, inline="always")
def zero_outputs(f: Array, A: Array, H: Array, order: int) -> None:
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
def mode_field(p: Array, x: Array, order: int, f: Array, A: Array, H: Array) -> None:
    """f (and A, H by ``order``) of the mode with parameter row p at x, zeroed first."""
    zero_outputs(f, A, H, order)
    builtin_field(p, x, order, f, A, H)


@numba.njit(cache=True)
def mode_coefficients(
    p: Array,
    x: Array,
    t: float,
    order: int,
    rt: Array,
    rx: Array,
    f: Array,
    A: Array,
    H: Array,
    e: Array,
) -> None:
    """f, A (and H for order 2) of the mode at x, and the tracking error e at time t."""
    mode_field(p, x, order, f, A, H)
    desired_at(rt, rx, t, e)
    for i in range(x.size):
        e[i] = x[i] - e[i]


@numba.njit(cache=True, inline="always")
def _forward_segment(
    p: Array,
    a: float,
    b: float,
    x: Array,
    phi: Array,
    nodes: Array,
    fields: Array,
    W: Array,
    rt: Array,
    rx: Array,
    want_phi: bool,
    work: Any,
) -> float:
    """RK4 of (x, J[, Φ]) over one segment ``[a, b]`` (b > a) of mode p, x and Φ in place: the
    segment's nodes after the first and the field at them into ``nodes`` and ``fields``
    (steps + 1, n); returns the segment's cost."""
    f, A, H, xd, ks, kj, kp, ys, ps = work
    n = x.size
    steps = nodes.shape[0] - 1
    order = 1 if want_phi else 0
    half = (0.0, 0.5, 0.5, 1.0)
    J = 0.0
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
            mode_field(p, ys, order, f, A, H)
            for i in range(n):
                ks[st, i] = f[i]
            desired_at(rt, rx, t + c, xd)
            for i in range(n):
                xd[i] = ys[i] - xd[i]
            kj[st] = quadratic_form(W, xd)
            if want_phi:
                matmul_into(A, ps, kp[st])
        for i in range(n):
            fields[it, i] = ks[0, i]
            x[i] = x[i] + (h / 6) * (ks[0, i] + 2 * ks[1, i] + 2 * ks[2, i] + ks[3, i])
        J = J + (h / 6) * (kj[0] + 2 * kj[1] + 2 * kj[2] + kj[3])
        if want_phi:
            for i in range(n):
                for j in range(n):
                    phi[i, j] = phi[i, j] + (h / 6) * (
                        kp[0, i, j] + 2 * kp[1, i, j] + 2 * kp[2, i, j] + kp[3, i, j]
                    )
        t = a + h * (it + 1)
        nodes[it + 1] = x
    mode_field(p, x, 0, f, A, H)
    fields[steps] = f
    return J


@numba.njit(cache=True)
def forward_pass(
    P: Array,
    seq: NDArray[np.int64],
    x0: Array,
    bounds: Array,
    W: Array,
    rt: Array,
    rx: Array,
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
    # field, Jacobian, Hessian, tracking error, stage slopes of x, J and Φ, stage arguments
    work = (
        np.zeros(n), np.zeros((n, n)), np.zeros((n, n, n)), np.zeros(n),
        np.zeros((4, n)), np.zeros(4), np.zeros((4, n, n)), np.zeros(n), np.zeros((n, n)),
    )  # fmt: skip
    phi = np.zeros((n, n))
    for s in range(m):
        p = P[seq[s]]
        a, b = bounds[s], bounds[s + 1]
        phi[:, :] = 0.0
        for i in range(n):
            phi[i, i] = 1.0
        nodes[s, 0] = x
        J = 0.0
        if b > a:
            J = _forward_segment(p, a, b, x, phi, nodes[s], fields[s], W, rt, rx, want_phi, work)
        else:
            for it in range(steps):
                nodes[s, it + 1] = x
        seg_cost[s] = J
        phis[s] = phi
    return nodes, fields, seg_cost, phis, x
