"""What replay's single runs need around their filters: wheel travels from odometry poses,
the beam measurement of a recorded crossing, and the pseudo-measurement of a segment's extent.

The filters themselves are not here: each is written once as a
:class:`~pipeline.estimation.filter_definition.FilterDefinition` (its prediction, its Joseph
update), and a recorded run is advanced by those formulas
(:class:`~pipeline.estimation.filter_definition.SingleRun`), the noise model of the dataset
in the definition's model: each wheel's travel has a zero-mean error of variance
``q_d |d| + q_t Δt`` (m²; ``q_d`` per metre of its own travel, ``q_t`` per second whatever the
motion), the turn a heading random walk ``q_θ (|d_l| + |d_r|)/2`` (eq. (C.7b)), and the ratios
of the self-calibrating filter a random walk of variance ``q_k |Δs|`` each.

**Beam update** (eqs. 5-7 generalized to a sensor off the robot's centre). A boundary segment
lies on the line ``n · p = c`` (unit normal ``n``, m). A crossing detected by the sensor at
``(f, l)`` in the robot frame (f forward, l to the left, m) says that the sensor point

    p_s = (x + f cos θ − l sin θ,  y + f sin θ + l cos θ)

lies on that line: the measurement ``h(s) = n · p_s − c`` with value ``z = 0`` and variance
``r`` (m²). For a sensor at the centre, ``f = l = 0``, this is eq. (5)-(6) with ``H = [a b]``
(z = −c, see docs/differences.md) and the update below is eq. (7); elsewhere ``H`` gains the
heading column ``∂h/∂θ`` (:func:`line_measurement`). The filter's Joseph update uses it. Eqs.
(C.9)-(C.10) and (C.12) of docs/method/crossings.md, with ``c`` of the opposite sign.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kernel_formulas import edge_geometry, joseph_update, sensor_position

Array = NDArray[np.float64]


class Travel(NamedTuple):
    """A step's distance ``ds`` (m) and turn ``dth`` (rad) in the body frame, one per seed (S,)."""

    ds: Array
    dth: Array


class WheelTravels(NamedTuple):
    """Per step (n − 1,): the wheel travels ``d_l``, ``d_r`` (m) and heading increments ``dth``
    (rad) (:func:`wheel_travels`)."""

    d_l: Array
    d_r: Array
    dth: Array


def wheel_travels(odometry: ArrayLike, axle: float) -> WheelTravels:
    """Per step, ``(d_l, d_r, Δθ)`` from consecutive odometry poses.

    Parameters
    ----------
    odometry
        (n, 3) poses (x, y, θ) in the odometry frame (m, m, rad).
    axle
        Nominal axle length ``L`` (m).

    Returns
    -------
    d_l, d_r
        (n − 1,) wheel travels (m): ``Δs ∓ Δθ L / 2``, where ``Δs`` is the displacement
        projected on the midpoint heading (the inverse of the midpoint prediction).
    dth
        (n − 1,) heading increments (rad, wrapped to (−π, π]).
    """
    od = np.asarray(odometry, dtype=float)
    dth = np.remainder(np.diff(od[:, 2]) + np.pi, 2 * np.pi) - np.pi
    th_m = od[:-1, 2] + 0.5 * dth
    d = np.diff(od[:, :2], axis=0)
    ds = d[:, 0] * np.cos(th_m) + d[:, 1] * np.sin(th_m)
    return WheelTravels(ds - 0.5 * axle * dth, ds + 0.5 * axle * dth, dth)


class SensorPoint(NamedTuple):
    """A sensor's world ``position`` (2,) (m) and its ``jacobian`` (2, n) on the state."""

    position: Array
    jacobian: Array


def sensor_point(s: Array, offset: ArrayLike) -> SensorPoint:
    """World position (2,) of the sensor at ``offset = (f, l)`` (m, robot frame) and its
    Jacobian (2, n) with respect to the state."""
    f, lat = (float(v) for v in np.asarray(offset, dtype=float))
    c, sn = np.cos(s[2]), np.sin(s[2])
    p = np.array(sensor_position(s[0], s[1], c, sn, f, lat))
    J = np.zeros((2, s.shape[0]))
    J[0, 0] = 1.0
    J[1, 1] = 1.0
    J[0, 2] = -f * sn - lat * c
    J[1, 2] = f * c - lat * sn
    return SensorPoint(p, J)


def sensor_velocity(s: Array, offset: ArrayLike, ds: float, dth: float) -> Array:
    """Displacement (2,) of the sensor point over a step of travel ``ds`` and turn ``dth``
    (first order: the direction in which the sensor crossed)."""
    f, lat = (float(v) for v in np.asarray(offset, dtype=float))
    c, sn = np.cos(s[2]), np.sin(s[2])
    return np.array([ds * c - dth * (f * sn + lat * c), ds * sn + dth * (f * c - lat * sn)])


def line_measurement(
    s: Array, normal: ArrayLike, c: float, offset: ArrayLike
) -> tuple[float, Array]:
    """The beam measurement of the sensor at ``offset`` on the line ``normal · p = c`` (eqs.
    5-7 at the sensor; see the module docstring): ``h(s) = n · p_s − c`` (m, measured value
    ``z = 0``) and its Jacobian ``∂h/∂(x, y, θ)`` (3,), by the formula the simulation's edge
    measurement uses (:func:`~pipeline.estimation.kernel_formulas.edge_geometry`, the line
    ``a x + b y + cc = 0`` with ``cc = −c``).

    Parameters
    ----------
    s
        The state (3,) or (6,), the pose first (m, m, rad).
    normal
        (2,) unit normal of the line.
    c
        Offset of the line (m): ``normal · p = c`` on it.
    offset
        ``(f, l)``: the sensor in the robot frame (m).
    """
    a, b = (float(v) for v in np.asarray(normal, dtype=float))
    f, lat = (float(v) for v in np.asarray(offset, dtype=float))
    h, H2, _, _ = edge_geometry(
        float(s[0]), float(s[1]), float(s[2]), a, b, -float(c), f, lat, 0.0, 0.0
    )
    return float(h), np.array([a, b, float(H2)])


def truncated_normal_moments(a: float, b: float) -> tuple[float, float]:
    """Mean and variance of a standard normal truncated to ``[a, b]`` (``a < b``; infinite
    ends allowed), computed in the lower tail so that far intervals keep their precision."""
    if a > 0.0:
        m, v = truncated_normal_moments(-b, -a)
        return -m, v
    from scipy.special import ndtr  # on use: the estimators load without scipy

    z = float(ndtr(b) - ndtr(a))
    if z < 1e-300:  # deep in the lower tail: all the mass sits at b
        return b, 1.0 / (b * b) if b != 0.0 else 1.0

    def pdf(x: float) -> float:
        return 0.0 if np.isinf(x) else float(np.exp(-0.5 * x * x) / np.sqrt(2.0 * np.pi))

    def xpdf(x: float) -> float:
        return 0.0 if np.isinf(x) else x * pdf(x)

    mean = (pdf(a) - pdf(b)) / z
    var = 1.0 + (xpdf(a) - xpdf(b)) / z - mean * mean
    return mean, max(var, 1e-12)


class ExtentMeasurement(NamedTuple):
    """The pseudo-measurement of a segment's extent (:func:`extent_measurement`): the value
    ``z`` (m; its prediction is 0), the Jacobian ``H`` (n,) and the variance ``R`` (m²)."""

    z: float
    H: Array
    R: float


def extent_measurement(
    s: Array,
    P: Array,
    tangent: ArrayLike,
    lo: float,
    hi: float,
    offset: ArrayLike,
    r: float,
) -> ExtentMeasurement | None:
    """The pseudo-measurement by which a crossing point lies on its beam's extent: a
    truncated-Gaussian update along the beam (eq. (C.13) of docs/method/crossings.md).

    The sensor point's coordinate along the beam, ``u = t · p_s`` (``t`` the unit tangent),
    has the predicted distribution ``N(û, σ²)`` with ``σ² = H P Hᵀ``, ``H = t · ∂p_s/∂s``.
    The crossing point lies in ``[lo, hi]``, and the sensor point is it plus a measurement
    error of variance ``r``, so the posterior of ``u`` is the Gaussian conditioned on
    ``u + ε ∈ [lo, hi]``, ``ε ~ N(0, r)``: its mean and variance ``(m, v)`` follow from the
    truncated normal's moments. The update is the Kalman update (the filter's Joseph update,
    eq. (C.12)) with the one pseudo-measurement that takes ``N(û, σ²)`` to ``N(m, v)``:
    variance ``R = 1 / (1/v − 1/σ²)`` and innovation ``R (m − û) / v`` (Simon and Simon's
    truncation method, moment-matched). There is none (None) when the extent is far from
    ``û`` on both sides.

    Parameters
    ----------
    s, P
        State (3,) or (6,) and covariance.
    tangent
        (2,) unit tangent of the beam (world frame).
    lo, hi
        The extent of the beam along ``tangent`` (m).
    offset
        ``(f, l)``: the sensor in the robot frame (m).
    r
        Variance of the sensor point about the crossing point (m²).
    """
    t = np.asarray(tangent, dtype=float)
    p, J = sensor_point(s, offset)
    H = t @ J
    u = float(t @ p)
    PH = P @ H
    var = float(H @ PH)
    if var <= 0.0:
        return None
    total = var + r
    sd = float(np.sqrt(total))
    m_std, v_std = truncated_normal_moments((lo - u) / sd, (hi - u) / sd)
    gain = var / total
    m = u + gain * sd * m_std
    v = var - gain * var + gain * gain * total * v_std
    if not v < var * (1.0 - 1e-6):
        return None
    R = 1.0 / (1.0 / v - 1.0 / var)
    return ExtentMeasurement(R * (m - u) / v, H, R)


def extent_update(
    s: Array,
    P: Array,
    tangent: ArrayLike,
    lo: float,
    hi: float,
    offset: ArrayLike,
    r: float,
) -> tuple[Array, Array]:
    """The update by :func:`extent_measurement` (same parameters) on copies of ``s`` and
    ``P``, by the Joseph update of every filter
    (:func:`~pipeline.estimation.kernel_formulas.joseph_update`); the inputs when there is no
    pseudo-measurement. (Replay applies the measurement through its filter's definition, which
    also settles the covariance's symmetry.)"""
    em = extent_measurement(s, P, tangent, lo, hi, offset, r)
    if em is None:
        return s, P
    n = s.shape[0]
    x, Pn = np.array(s, dtype=float), np.array(P, dtype=float)
    joseph_update(x, Pn, np.empty((3, n, n)), em.z, 0.0, em.H, em.R)
    return x, Pn
