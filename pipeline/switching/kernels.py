"""Mode families compiled with numba: one kernel per family, one parameter row per mode.

A *mode kernel* is a numba-compiled function ``kernel(p, x, order, f, A, H)`` that writes, for
the mode with parameter row ``p`` at state ``x`` (n,), the vector field ``f`` (n,), for
``order ≥ 1`` its Jacobian ``A = ∂f/∂x`` (n, n) and for ``order ≥ 2`` its second derivative
``H[i, j, k] = ∂²f_i/∂x_j∂x_k`` (n, n, n) (the arrays are zeroed by the caller). Modes of one
family share the kernel; :class:`CompiledMode` pairs a kernel with a mode's parameter row.
The switching-cost kernel of :mod:`.adjoint` takes the kernel as an argument, so a family
written by a user (any ``@numba.njit`` function with this signature) gets the same fast path as
the project's own.

Two families ship here:

* :func:`chase_kernel`, the chase-landmark primitive of eqs. (10)-(14) and (17) closed around
  eq. (1) or its calibrated form (the same law as :class:`pipeline.control.chase.ChaseField`,
  written with loops). The scalar terms both need, :func:`cos_power_terms` and
  :func:`fade_terms`, are written once here: plain Python functions that
  :func:`pipeline.control.chase.chase_features` calls, and compiled copies (``*_jit``, the same
  function under ``numba.njit(inline="always")``) that the kernel inlines;
* :func:`affine_kernel`, ``ẋ = A x + b``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from ..numba_cache import use_numba_cache

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class CompiledMode:
    """A mode's compiled description: its family's kernel and its parameter row."""

    kernel: Any
    params: NDArray[np.float64]


def cos_power_terms(k: float, phi: float) -> tuple[float, float, float]:
    """``h = |cos φ|^k`` of eq. (17) and its first and second derivatives in the bearing φ
    (rad), for the exponent k (eq. (P.11) of docs/method/chase.md)."""
    if k != 0.0:
        c, s = math.cos(phi), math.sin(phi)
        ac = abs(c)
        h = ac**k
        if ac > 0:
            h1 = -k * ac ** (k - 2) * c * s
            h2 = k * (k - 1) * ac ** (k - 2) * s * s - k * ac**k
        else:
            h1 = 0.0
            h2 = 0.0
    else:
        h, h1, h2 = 1.0, 0.0, 0.0
    return h, h1, h2


def fade_terms(fade: float, d: float, d2: float) -> tuple[float, float, float]:
    """``g(d) = d²/(d² + ε²)`` and its first and second derivatives in d (m⁻¹, m⁻²), for the
    fade radius ``fade`` ε (m), the distance d (m) and ``d2`` = d² (eq. (P.11) of
    docs/method/chase.md)."""
    e2 = fade * fade
    den = d2 + e2
    if den > 0:
        g = d2 / den
        g1 = 2 * d * e2 / den**2
        g2 = 2 * e2 * (e2 - 3 * d2) / den**3
    else:
        g, g1, g2 = 1.0, 0.0, 0.0
    return g, g1, g2


cos_power_terms_jit = numba.njit(cache=True, inline="always")(cos_power_terms)
fade_terms_jit = numba.njit(cache=True, inline="always")(fade_terms)


@numba.njit(cache=True, inline="always")
def _polar_derivatives(rx: float, ry: float, d: float, d2: float) -> Any:
    """Gradients over (qx, qy, θ) of d and φ, and their Hessians (tuples: no allocation), for
    the landmark at ``(rx, ry)`` from the robot, distance d (m)."""
    gd = (0.0, 0.0, 0.0)
    gp = (0.0, 0.0, -1.0)
    zero3 = (0.0, 0.0, 0.0)
    Hd = (zero3, zero3, zero3)
    Hp = (zero3, zero3, zero3)
    if d > 0.0:
        ux, uy = rx / d, ry / d
        gd = (-ux, -uy, 0.0)
        hd01 = -ux * uy / d
        Hd = (((1 - ux * ux) / d, hd01, 0.0), (hd01, (1 - uy * uy) / d, 0.0), zero3)
        gp = (ry / d2, -rx / d2, -1.0)
        d4 = d2 * d2
        hp01 = (ry * ry - rx * rx) / d4
        Hp = ((2 * rx * ry / d4, hp01, 0.0), (hp01, -2 * rx * ry / d4, 0.0), zero3)
    return gd, gp, Hd, Hp


@numba.njit(cache=True, inline="always")
def _feature_gradients(
    d: float, phi: float, h: float, h1: float, g: float, g1: float, gd: Any, gp: Any
) -> Any:
    """∂z0 and ∂z2 over (qx, qy, θ) from those of d and φ (∂z1 = e_v, ∂z3 = e_ω)."""
    gz0 = (
        h * gd[0] + d * h1 * gp[0],
        h * gd[1] + d * h1 * gp[1],
        h * gd[2] + d * h1 * gp[2],
    )
    gz2 = (
        phi * g1 * gd[0] + g * gp[0],
        phi * g1 * gd[1] + g * gp[1],
        phi * g1 * gd[2] + g * gp[2],
    )
    return gz0, gz2


@numba.njit(cache=True, inline="always")
def _pose_jacobian(
    A: Array, v: float, vt: float, cth: float, sth: float, kin: Any, nominal: bool
) -> None:
    """Rows 0-2 of ∂f/∂x: the pose moved by the body speeds, kinematics ``kin = (a, b, c, e)``."""
    ka, kb, kc, ke = kin
    if nominal:
        A[0, 2] = -v * sth
        A[0, 3] = cth
        A[1, 2] = v * cth
        A[1, 3] = sth
        A[2, 4] = 1.0
    else:
        A[0, 2] = -vt * sth
        A[0, 3] = ka * cth
        A[0, 4] = kb * cth
        A[1, 2] = vt * cth
        A[1, 3] = ka * sth
        A[1, 4] = kb * sth
        A[2, 3] = kc
        A[2, 4] = ke


@numba.njit(cache=True, inline="always")
def _pose_hessian(
    H: Array, v: float, vt: float, cth: float, sth: float, kin: Any, nominal: bool
) -> None:
    """Rows 0-1 of ∂²f/∂x² (row 2 is linear)."""
    ka, kb = kin[0], kin[1]
    if nominal:
        H[0, 2, 2] = -v * cth
        H[0, 2, 3] = -sth
        H[0, 3, 2] = -sth
        H[1, 2, 2] = -v * sth
        H[1, 2, 3] = cth
        H[1, 3, 2] = cth
    else:
        H[0, 2, 2] = -vt * cth
        H[0, 2, 3] = -ka * sth
        H[0, 3, 2] = -ka * sth
        H[0, 2, 4] = -kb * sth
        H[0, 4, 2] = -kb * sth
        H[1, 2, 2] = -vt * sth
        H[1, 2, 3] = ka * cth
        H[1, 3, 2] = ka * cth
        H[1, 2, 4] = kb * cth
        H[1, 4, 2] = kb * cth


@numba.njit(cache=True)
def chase_kernel(p: Array, x: Array, order: int, f: Array, A: Array, H: Array) -> None:
    """Chase landmark ``(p[0], p[1])`` under ``u = −K z(x)`` (eqs. 14 and 17).

    ``p`` is the row of :func:`chase_parameters_row`: landmark (m), the LQR gain K (2, 4), the
    exponent k of eq. (17), the bearing-fade radius ε (m) and the body kinematics
    ``(a, b, c, e)`` that move the pose: ``ẋ = v_t cos θ``, ``ẏ = v_t sin θ``, ``θ̇ = ω_t`` with
    ``v_t = a v + b ω`` (m/s), ``ω_t = c v + e ω`` (rad/s) (see
    :class:`pipeline.control.chase.BodyKinematics`; ``(1, 0, 0, 1)`` is eq. (1), computed with
    the same floating-point operations as before the coefficients existed). The features are
    ``z = (d·|cos φ|^k, v, g(d)·φ, ω)`` with ``g(d) = d²/(d² + ε²)``; see
    :mod:`pipeline.control.chase`.
    """
    px, py = p[0], p[1]
    th, v, w = x[2], x[3], x[4]
    rx, ry = px - x[0], py - x[1]
    d2 = rx * rx + ry * ry
    d = math.sqrt(d2)
    a = math.atan2(ry, rx) - th
    phi = math.atan2(math.sin(a), math.cos(a))
    h, h1, h2 = cos_power_terms_jit(p[10], phi)
    g, g1, g2 = fade_terms_jit(p[11], d, d2)
    z0, z1, z2, z3 = d * h, v, g * phi, w
    cth, sth = math.cos(th), math.sin(th)
    kin = (p[12], p[13], p[14], p[15])
    nominal = kin[0] == 1.0 and kin[1] == 0.0 and kin[2] == 0.0 and kin[3] == 1.0
    if nominal:
        vt = v
        f[0] = v * cth
        f[1] = v * sth
        f[2] = w
    else:
        vt = kin[0] * v + kin[1] * w
        f[0] = vt * cth
        f[1] = vt * sth
        f[2] = kin[2] * v + kin[3] * w
    f[3] = -(p[2] * z0 + p[3] * z1 + p[4] * z2 + p[5] * z3)
    f[4] = -(p[6] * z0 + p[7] * z1 + p[8] * z2 + p[9] * z3)
    if order < 1:
        return
    gd, gp, Hd, Hp = _polar_derivatives(rx, ry, d, d2)
    gz0, gz2 = _feature_gradients(d, phi, h, h1, g, g1, gd, gp)
    _pose_jacobian(A, v, vt, cth, sth, kin, nominal)
    for r in range(2):
        k0, k1, k2, k3 = p[2 + 4 * r], p[3 + 4 * r], p[4 + 4 * r], p[5 + 4 * r]
        for i in range(3):
            A[3 + r, i] = -(k0 * gz0[i] + k2 * gz2[i])
        A[3 + r, 3] = -k1
        A[3 + r, 4] = -k3
    if order < 2:
        return
    _pose_hessian(H, v, vt, cth, sth, kin, nominal)
    for i in range(3):
        for j in range(3):
            cross = gd[i] * gp[j] + gp[i] * gd[j]
            hz0 = h * Hd[i][j] + h1 * cross + d * h2 * gp[i] * gp[j] + d * h1 * Hp[i][j]
            hz2 = phi * (g2 * gd[i] * gd[j] + g1 * Hd[i][j]) + g1 * cross + g * Hp[i][j]
            for r in range(2):
                H[3 + r, i, j] = -(p[2 + 4 * r] * hz0 + p[4 + 4 * r] * hz2)


def chase_parameters_row(
    landmark: tuple[float, float],
    gain: NDArray[np.float64],
    cos_power: float,
    fade: float,
    kinematics: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 1.0),
) -> NDArray[np.float64]:
    """The parameter row (16,) of :func:`chase_kernel` for one landmark,
    ``(px, py, K₀₀, K₀₁, K₀₂, K₀₃, K₁₀, K₁₁, K₁₂, K₁₃, k, ε, a, b, c, e)``: the attributes of
    :class:`pipeline.control.chase.ChaseField` (landmark in m, gain K (2, 4) row by row,
    exponent k, fade radius ε in m), the kinematics as its ``(a, b, c, e)`` (default eq. (1))."""
    k = np.asarray(gain, dtype=float).reshape(2, 4)
    return np.concatenate(
        [[landmark[0], landmark[1]], k.ravel(), [cos_power, fade], np.asarray(kinematics, float)]
    )


@numba.njit(cache=True, inline="always")
def affine_kernel(p: Array, x: Array, order: int, f: Array, A: Array, H: Array) -> None:
    """``ẋ = A x + b`` with ``p = (A row by row, b)`` (n² + n entries); ``∇²f = 0``."""
    n = x.size
    for i in range(n):
        acc = p[n * n + i]
        for j in range(n):
            acc += p[i * n + j] * x[j]
        f[i] = acc
    if order >= 1:
        for i in range(n):
            for j in range(n):
                A[i, j] = p[i * n + j]


@numba.njit(cache=True, inline="always")
def builtin_field(p: Array, x: Array, order: int, f: Array, A: Array, H: Array) -> None:
    """The project's own families behind one kernel: the family id in the row's last entry
    (0 chase, 1 affine, :data:`BUILTIN_FAMILIES`), the family's parameters before it (read in
    place, no slice)."""
    if p[p.size - 1] == 0.0:
        chase_kernel(p, x, order, f, A, H)
    else:
        affine_kernel(p, x, order, f, A, H)


#: Family ids of :func:`builtin_field`.
BUILTIN_FAMILIES = {"chase_kernel": 0.0, "affine_kernel": 1.0}


def affine_parameters_row(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The parameter row of :func:`affine_kernel`."""
    return np.concatenate([np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float)])


class KernelCallables(NamedTuple):
    """A compiled mode as plain Python callables of the state (n,): the field (n,), its Jacobian
    (n, n), its second derivative (n, n, n) and all three at once."""

    f: Callable[[Array], Array]
    jac: Callable[[Array], Array]
    hess: Callable[[Array], Array]
    all: Callable[[Array], tuple[Array, Array, Array]]


def kernel_callables(compiled: CompiledMode, n: int) -> KernelCallables:
    """The callables of a compiled mode (n states), for the forward path of
    :func:`pipeline.switching.cost.evaluate_switching_cost`."""
    kern, prm = compiled.kernel, compiled.params

    def everything(x: Array) -> tuple[Array, Array, Array]:
        f, A, H = np.zeros(n), np.zeros((n, n)), np.zeros((n, n, n))
        kern(prm, np.ascontiguousarray(x, dtype=float), 2, f, A, H)
        return f, A, H

    def field(x: Array) -> Array:
        f, A, H = np.zeros(n), np.zeros((n, n)), np.zeros((n, n, n))
        kern(prm, np.ascontiguousarray(x, dtype=float), 0, f, A, H)
        return f

    return KernelCallables(
        field, (lambda x: everything(x)[1]), (lambda x: everything(x)[2]), everything
    )
