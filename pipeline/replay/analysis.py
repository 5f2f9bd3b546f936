"""Judging a replay against the motion-capture truth: errors over time and distance, which
segment each detection really crossed, kidnappings, divergence alarms, and the wheel and axle
ratios the truth implies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from .association import CHI2_1_95 as CHI2_1_95
from .association import CHI2_1_99 as CHI2_1_99
from .association import direction_ok, nearest_on_segments
from .estimator_records import ReplayInputs
from .registration import sensor_points

Array = NDArray[np.float64]


def wrap(a: Array) -> Array:
    """Angles wrapped to [−π, π)."""
    return np.asarray(np.remainder(np.asarray(a) + np.pi, 2 * np.pi) - np.pi)


def distance_travelled(truth: Array, window: int = 5) -> Array:
    """(n,) distance travelled along the truth (m): path length of the truth positions after a
    centred moving average over ``window`` samples (so motion-capture jitter of a standing
    robot does not count)."""
    xy = truth[:, :2]
    if len(xy) > window > 1:
        pad = window // 2
        padded = np.pad(xy, ((pad, window - 1 - pad), (0, 0)), mode="edge")
        kernel = np.ones(window) / window
        xy = np.column_stack([np.convolve(padded[:, j], kernel, mode="valid") for j in range(2)])
    step = np.hypot(*np.diff(xy, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(step)])


def kidnappings(t: Array, truth: Array, *, speed: float) -> list[tuple[int, int]]:
    """Sample ranges ``(first, last)`` where the truth moves faster than ``speed`` (m/s): the
    robot was carried. Ranges less than 2 s apart are merged."""
    v = np.hypot(*np.diff(truth[:, :2], axis=0).T) / np.diff(t)
    fast = np.nonzero(v > speed)[0]
    out: list[tuple[int, int]] = []
    for k in fast:
        if out and t[k] - t[out[-1][1]] < 2.0:
            out[-1] = (out[-1][0], int(k) + 1)
        else:
            out.append((int(k), int(k) + 1))
    return out


class TrueSegments(NamedTuple):
    """What the truth says of each detection (:func:`true_segments`): ``segment`` (m,) the
    segment crossed or −1, ``distance`` (m,) from the true sensor point to the nearest segment
    it can have crossed (m)."""

    segment: NDArray[np.int64]
    distance: Array


def true_segments(
    truth: Array, inp: ReplayInputs, *, tolerance: float, direction_tolerance: float
) -> TrueSegments:
    """For each detection of ``inp``, the segment the truth says it crossed, or −1.

    The true sensor point at the detection time (``truth`` (n, 3) at the sample times
    interpolated linearly, heading unwrapped) and its motion over ±0.1 s select, among the
    segments whose direction agrees with the colour entered, the nearest one; it counts when it
    is within ``tolerance`` (m).

    Returns
    -------
    segment
        (m,) index or −1 (no segment near: a detection the truth does not explain).
    distance
        (m,) distance (m) from the true sensor point to the nearest such segment.
    """
    t, det, offsets, normal = inp.t, inp.detections, inp.offsets, inp.normal
    heading = np.unwrap(truth[:, 2])
    seg = np.full(len(det), -1, dtype=np.int64)
    dist = np.full(len(det), np.inf)

    def pose_at(x: float) -> Array:
        return np.array(
            [[np.interp(x, t, truth[:, 0]), np.interp(x, t, truth[:, 1]), np.interp(x, t, heading)]]
        )

    for i, (tc, j, w) in enumerate(zip(det.time, det.sensor, det.white, strict=True)):
        f, lat = offsets[int(j)]
        p = sensor_points(pose_at(tc), f, lat)[0]
        vel = (
            sensor_points(pose_at(tc + 0.1), f, lat)[0]
            - sensor_points(pose_at(tc - 0.1), f, lat)[0]
        )
        ok = direction_ok(normal, vel, bool(w), direction_tolerance)
        if not np.any(ok):
            continue
        idx = np.nonzero(ok)[0]
        d = np.hypot(*(p - nearest_on_segments(p, inp.p0[idx], inp.p1[idx])).T)
        b = int(np.argmin(d))
        dist[i] = float(d[b])
        if d[b] <= tolerance:
            seg[i] = int(idx[b])
    return TrueSegments(seg, dist)


@dataclass(frozen=True)
class ErrorSummary:
    """Position (m) and heading (rad) error statistics over a set of samples."""

    position_rms: float
    position_max: float
    position_final: float
    heading_rms: float
    heading_max: float
    heading_final: float
    fraction_within_goal: float


def error_summary(pos: Array, head: Array, mask: NDArray[np.bool_], *, goal: float) -> ErrorSummary:
    """Statistics of the errors ``pos`` (m) and ``head`` (rad, signed) over ``mask``."""
    p, h = pos[mask], np.abs(head[mask])
    if len(p) == 0:
        nan = float("nan")
        return ErrorSummary(nan, nan, nan, nan, nan, nan, nan)
    return ErrorSummary(
        float(np.sqrt(np.mean(p**2))),
        float(p.max()),
        float(p[-1]),
        float(np.sqrt(np.mean(h**2))),
        float(h.max()),
        float(h[-1]),
        float(np.mean(p <= goal)),
    )


def divergence_alarms(
    det_time: Array, bad: NDArray[np.bool_], window: int, alarm: float
) -> list[float]:
    """Times at which an alarm starts: the fraction of bad detections among the last
    ``window`` (gate failures or NIS above the 99 % point) reaches ``alarm``; an alarm lasts
    until the fraction falls below it again."""
    out: list[float] = []
    on = False
    for i in range(len(det_time)):
        lo = max(0, i - window + 1)
        frac = float(np.mean(bad[lo : i + 1])) if i + 1 >= window else 0.0
        if frac >= alarm and not on:
            out.append(float(det_time[i]))
            on = True
        elif frac < alarm:
            on = False
    return out


@dataclass(frozen=True)
class FittedRatios:
    """Wheel and axle ratios that best turn the odometry into the true motion.

    ``k_l, k_r, k_b`` (ratios), their standard errors, and the RMS position error (m) of the
    windows re-integrated with them and with the nominal ratios (1, 1, 1).
    """

    k_l: float
    k_r: float
    k_b: float
    sigma: tuple[float, float, float]
    rms_fitted: float
    rms_nominal: float
    windows: int


def fit_ratios(
    truth: Array,
    d_l: Array,
    d_r: Array,
    *,
    axle: float,
    window: int = 20,
    prior_sigma: float = 0.1,
    exclude: list[tuple[int, int]] | None = None,
) -> FittedRatios:
    """Least-squares ratios from the truth (the method of the replay's ratio table).

    The run is cut into windows of ``window`` samples; each starts at the truth pose,
    integrates the odometry wheel travels through the motion model of the self-calibrating
    filter's prediction (:func:`pipeline.estimation.self_calibrating.calibrating_predict`) with
    ratios ``(k_l, k_r, k_b)``, and its end pose is compared with the truth (position in m,
    heading times 0.05 m/rad). A weak prior, a residual of 1 mm per ``prior_sigma`` of
    ``k − 1``, keeps ratios that the path does not observe (an axle ratio on a straight run) at
    1. Windows overlapping ``exclude`` (kidnappings) are left out.
    """
    n = len(d_l)
    starts = [
        a
        for a in range(0, n - window + 1, window)
        if not any(a <= e and s <= a + window for s, e in (exclude or []))
    ]

    def residuals(k: Array) -> Array:
        kl, kr, kb = k
        out = []
        for a in starts:
            ds = 0.5 * (kl * d_l[a : a + window] + kr * d_r[a : a + window])
            dth = (kr * d_r[a : a + window] - kl * d_l[a : a + window]) / (kb * axle)
            th = truth[a, 2] + np.concatenate([[0.0], np.cumsum(dth)])
            th_m = th[:-1] + 0.5 * dth
            x = truth[a, 0] + np.sum(ds * np.cos(th_m))
            y = truth[a, 1] + np.sum(ds * np.sin(th_m))
            e = np.array([x, y]) - truth[a + window, :2]
            out += [e[0], e[1], 0.05 * float(wrap(np.array(th[-1] - truth[a + window, 2])))]
        return np.asarray(out)

    def with_prior(k: Array) -> Array:
        return np.concatenate([residuals(k), (k - 1.0) / prior_sigma * 1e-3])

    sol = least_squares(with_prior, np.ones(3), method="lm")
    res = residuals(sol.x)
    dof = max(1, len(res) - 3)
    s2 = float(res @ res) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        sig = tuple(float(np.sqrt(max(v, 0.0))) for v in np.diag(cov))
    except np.linalg.LinAlgError:
        sig = (float("nan"),) * 3
    pos = res.reshape(-1, 3)[:, :2]
    nominal = residuals(np.ones(3)).reshape(-1, 3)[:, :2]
    return FittedRatios(
        float(sol.x[0]),
        float(sol.x[1]),
        float(sol.x[2]),
        (sig[0], sig[1], sig[2]),
        float(np.sqrt(np.mean(np.sum(pos**2, axis=1)))),
        float(np.sqrt(np.mean(np.sum(nominal**2, axis=1)))),
        len(starts),
    )
