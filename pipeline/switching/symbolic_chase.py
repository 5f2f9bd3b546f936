"""The chase fields of eq. (17) as CasADi expressions for the relaxed problem, with their
bearing branches and guards (:mod:`pipeline.switching.relaxed`).

The bearing φ = wrap(β − θ) of a landmark jumps by 2π where it is straight behind the robot. An
expression continues it smoothly around a branch value b, ``b + wrap(β − θ − b)``;
:func:`chase_bearings` gives the true branches at given states and :func:`chase_guard` the
constraint (≤ 0) under which the continuation is the true bearing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kernels import chase_kernel
from .modes import Mode
from .relaxed_problem import Branches, Guard, SymbolicField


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
