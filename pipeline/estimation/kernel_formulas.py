"""Formulas written once for the numpy estimators and engine (arrays) and the compiled kernels
(scalars).

Each function uses only ``+ − × /``, ``abs``, ``np.cos``, ``np.sin``, ``np.sqrt``, ``np.arctan2``,
tuples, and arrays indexed by constants and loop counters (a state's entries: numpy's arrays carry
the seeds as a trailing axis), which numpy evaluates elementwise on arrays and numba on scalars
with the same IEEE operations in the same order, so both give the same bits. The numpy code calls
the plain functions; the compiled code calls their ``*_jit`` forms (:func:`compiled`:
``numba.njit(cache=True, inline="always", error_model="numpy")`` of the same function), which
numba inlines into its loops. Each formula is also registered with numba
(:func:`numba.extending.register_jitable`), so that one formula can call another in both.

numba is imported, and the formulas registered with it, only when compiled code is first made
(:func:`compiled`, or the first ``*_jit`` name read): the numpy code, and the scenario parser
through the estimator registry, never import it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from ..numba_cache import use_numba_cache

#: A float (in compiled code) or an array of them (in numpy code).
T = Any

Fn = TypeVar("Fn", bound=Callable[..., Any])

#: numba, once compiled code needs the formulas (:func:`_registered_numba`).
_numba: Any = None
#: Formulas not registered with numba yet.
_pending: list[Callable[..., Any]] = []


def formula(fn: Fn) -> Fn:
    """Register ``fn`` with numba (callable from compiled code, numpy's error model) and return
    it unchanged; until compiled code is first made, the registration waits."""
    _pending.append(fn)
    if _numba is not None:
        _registered_numba()
    return fn


def _registered_numba() -> Any:
    """numba, with its cache configured (:func:`pipeline.numba_cache.use_numba_cache`) and every
    formula defined so far registered."""
    global _numba
    use_numba_cache()
    if _numba is None:
        import numba.extending

        _numba = numba
    while _pending:
        _numba.extending.register_jitable(error_model="numpy")(_pending.pop(0))
    return _numba


def compiled(fn: Callable[..., Any]) -> Any:
    """The compiled form of a formula: inlined into its compiled caller, numpy's error model."""
    return _registered_numba().njit(cache=True, inline="always", error_model="numpy")(fn)


@formula
def sensor_position(x: T, y: T, c: T, s: T, f: T, lat: T) -> tuple[T, T]:
    """World position ``(x, y) + R(θ)(f, l)`` (m) of a sensor at ``(f, lat)`` (forward, left;
    m, robot frame) of a robot at ``(x, y)`` with heading cosine ``c`` and sine ``s``."""
    return x + f * c - lat * s, y + f * s + lat * c


@formula
def edge_geometry(
    x: T, y: T, th: T, a: T, b: T, cc: T, f: T, lat: T, ds: T, dth: T
) -> tuple[T, T, T, T]:
    """``(h, ∂h/∂θ, n·δ, t·δ)`` of the edge measurement (eqs. 5-7 at the sensor;
    :func:`pipeline.sim.epuck.sensing.edge_measurement` explains it; eqs. (C.10)-(C.11a) of
    docs/method/crossings.md).

    ``h = a s_x + b s_y + c`` at the sensor position ``s`` of the pose ``(x, y, th)`` (m, m,
    rad) for the line ``a x + b y + cc = 0`` (unit normal ``n = (a, b)``), its derivative in
    the heading (``∂h/∂x = a``, ``∂h/∂y = b``), and the components across (``n·δ``) and along
    (``t·δ``, ``t = (−b, a)``) the line of the sensor's motion ``δ`` over the step of odometry
    ``(ds, dth)`` (m, rad) that ended at ``th``.
    """
    c, s = np.cos(th), np.sin(th)
    sx, sy = sensor_position(x, y, c, s, f, lat)
    h = a * sx + b * sy + cc
    H2 = a * (-f * s - lat * c) + b * (f * c - lat * s)
    thb = th - dth
    cb, sb = np.cos(thb), np.sin(thb)
    cm, sm = np.cos(th - 0.5 * dth), np.sin(th - 0.5 * dth)
    dx = ds * cm + f * (c - cb) - lat * (s - sb)
    dy = ds * sm + f * (s - sb) + lat * (c - cb)
    across = a * dx + b * dy
    along = a * dy - b * dx
    return h, H2, across, along


@formula
def grazing_test(across: T, along: T, theta_var: T, k: float) -> T:
    """Whether a crossing is grazing: ``|n·δ| ≤ k σ_θ |t·δ|`` (σ_θ² = ``theta_var``, rad²;
    eq. (C.11c) of docs/method/crossings.md)."""
    return abs(across) <= k * np.sqrt(theta_var) * abs(along)


@formula
def nees_adjugate(ex: T, ey: T, et: T, a: T, b: T, c: T, d: T, e: T, f: T) -> T:
    """``eᵀ P⁻¹ e`` of the pose error ``(ex, ey, et)`` (m, m, rad) under the symmetric
    ``P = [[a b c] [b d e] [c e f]]``, written out with its adjugate (no inverse; eq. (E.2) of
    docs/method/consistency.md)."""
    A = d * f - e * e
    B = c * e - b * f
    C = b * e - c * d
    D = a * f - c * c
    E = b * c - a * e
    F = a * d - b * b
    det = a * A + b * B + c * C
    q = A * ex * ex + D * ey * ey + F * et * et + 2.0 * (B * ex * ey + C * ex * et + E * ey * et)
    return q / det


@formula
def wheel_noise_entries(
    dl: T, dr: T, axle: float, q: float, qh: float = 0.0, w: T = 0.0
) -> tuple[T, T, T]:
    """``(Var Δs, Cov(Δs, Δθ), Var Δθ)`` (m², m·rad, rad²) for wheel travels ``dl``, ``dr`` (m)
    with independent wheel errors of variance ``q |d| + w`` (``q`` in m² per metre, ``axle`` in
    m; eq. (C.7) of docs/method/crossings.md) and a heading random walk of ``qh`` rad² per metre
    of the mean wheel travel ``(|d_l| + |d_r|)/2`` (eq. (C.7b)). In the simulation both terms
    grow with the distance travelled, never with the step's duration, so the covariance a
    filter gains per metre does not depend on the simulation step; ``w`` (m²) is the
    time-driven part ``q_t Δt`` of a recorded run's wheel model (eq. (C.7c)), 0 in the
    simulation. ``qh = 0`` and ``w = 0`` leave the entries bit-identical to the distance term
    alone (``x + 0 = x``)."""
    ql, qr = q * abs(dl) + w, q * abs(dr) + w
    stt = (ql + qr) / (axle * axle) + qh * (0.5 * (abs(dl) + abs(dr)))
    return 0.25 * (ql + qr), 0.5 * (qr - ql) / axle, stt


@formula
def midpoint_covariance(
    p00: T, p01: T, p02: T, p11: T, p12: T, p22: T, c: T, s: T, ds: T, sss: T, sst: T, stt: T
) -> tuple[T, T, T, T, T, T]:
    """The six distinct entries (00, 01, 02, 11, 12, 22) of ``F P Fᵀ + G Σ Gᵀ`` of the midpoint
    odometry model (:func:`pipeline.estimation.pose_filters.predict_covariance6`; eq. (C.8) of
    docs/method/crossings.md)."""
    al, be = -ds * s, ds * c
    hal, hbe = 0.5 * al, 0.5 * be
    # G Σ Gᵀ through the products of G's rows with Σ
    u = c * sss + hal * sst
    w = c * sst + hal * stt
    v = s * sss + hbe * sst
    y = s * sst + hbe * stt
    A, B = al * p22, be * p22
    return (
        p00 + al * (2.0 * p02 + A) + c * u + hal * w,
        p01 + al * p12 + be * (p02 + A) + c * v + hal * y,
        p02 + A + w,
        p11 + be * (2.0 * p12 + B) + s * v + hbe * y,
        p12 + B + y,
        p22 + stt,
    )


@formula
def joseph_update(x: Any, P: Any, work: Any, z: T, h: T, H: Any, R: T) -> tuple[T, T]:
    """Scalar-measurement EKF update in place, Joseph form (eq. 7 generalized; eq. (C.12) of
    docs/method/crossings.md), every sum in a fixed order (so a seed's update does not depend
    on the other seeds of a batch).

    ``K = P Hᵀ / S``, ``S = H P Hᵀ + R``, ``x⁺ = x + K ν`` with ``ν = z − h`` (m),
    ``P⁺ = (I − K H) P (I − K H)ᵀ + R K Kᵀ`` (left unsymmetrized: the definition's
    :attr:`~FilterDefinition.settle` follows). ``H`` (n,) is ``∂h/∂x`` padded with zeros beyond
    the pose; ``R`` in m². Returns ``(ν, S)``.
    """
    n = x.shape[0]
    PH, K, IKH, A = work[0, 0], work[0, 1], work[1], work[2]
    for i in range(n):
        acc = P[i, 0] * H[0]
        for j in range(1, n):
            acc = acc + P[i, j] * H[j]
        PH[i] = acc
    S = H[0] * PH[0]
    for j in range(1, n):
        S = S + H[j] * PH[j]
    S = S + R
    nu = z - h
    for i in range(n):
        K[i] = PH[i] / S
        x[i] = x[i] + K[i] * nu
    for i in range(n):
        for j in range(n):
            IKH[i, j] = (1.0 if i == j else 0.0) - K[i] * H[j]
    for i in range(n):
        for j in range(n):
            acc = IKH[i, 0] * P[0, j]
            for m in range(1, n):
                acc = acc + IKH[i, m] * P[m, j]
            A[i, j] = acc
    for i in range(n):
        for j in range(n):
            acc = A[i, 0] * IKH[j, 0]
            for m in range(1, n):
                acc = acc + A[i, m] * IKH[j, m]
            P[i, j] = acc + R * (K[i] * K[j])
    return nu, S


#: The formulas whose compiled form is the module attribute ``NAME_jit`` (:func:`__getattr__`).
JIT_FORMS = (
    "sensor_position",
    "edge_geometry",
    "grazing_test",
    "nees_adjugate",
    "wheel_noise_entries",
    "midpoint_covariance",
    "joseph_update",
)


def __getattr__(name: str) -> Any:
    """``NAME_jit``, the compiled form of the formula ``NAME`` of :data:`JIT_FORMS`
    (:func:`compiled`), made when first read (``from .kernel_formulas import NAME_jit``)."""
    base = name.removesuffix("_jit")
    if name.endswith("_jit") and base in JIT_FORMS:
        form = compiled(globals()[base])
        globals()[name] = form
        return form
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
