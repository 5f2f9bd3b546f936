"""Judging a recovering estimator's searches against the motion-capture truth: each search
(its hand-back pose, error, NEES, false or not) and, per kidnapping, how long the estimator took
to come back and how well it tracked after.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .analysis import wrap

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RecoveryOutcome:
    """One search of a recovering estimator, judged against the truth.

    Attributes
    ----------
    alarm_time, handback_time
        When the search started (its alarm) and when the EKF took its pose (s; NaN: never).
    search_time
        ``handback_time − alarm_time`` (s).
    travelled
        Distance the truth travelled during the search (m).
    detections, particles
        Detections the search used, and its particles at the end.
    position_error, heading_error
        Of the pose handed back, against the truth at that time (m; rad, absolute).
    nees
        Normalized estimation error squared of the pose handed back under the covariance
        handed back (3 dof: 7.81 is its 95 % point for a consistent estimate).
    false
        The pose handed back was farther than the dataset's ``false_recovery`` from the
        truth.
    kidnap
        Index of the kidnapping the alarm follows (under way, or ended within 30 s), or −1.
    """

    alarm_time: float
    handback_time: float
    search_time: float
    travelled: float
    detections: int
    particles: int
    position_error: float
    heading_error: float
    nees: float
    false: bool
    kidnap: int


def truth_at(t: Array, truth: Array, time: float) -> Array:
    """(3,) the truth pose interpolated at ``time`` (s; heading unwrapped, then wrapped)."""
    heading = np.unwrap(truth[:, 2])
    return np.array(
        [
            float(np.interp(time, t, truth[:, 0])),
            float(np.interp(time, t, truth[:, 1])),
            float(wrap(np.array(np.interp(time, t, heading)))),
        ]
    )


def follows_kidnap(time: float, kidnap_times: list[tuple[float, float]], within: float) -> int:
    """Index of the last kidnapping under way at ``time`` or ended at most ``within`` (s)
    before it, or −1."""
    hits = [k for k, (a, b) in enumerate(kidnap_times) if a <= time <= b + within]
    return hits[-1] if hits else -1


def judge_recoveries(
    t: Array,
    truth: Array,
    distance: Array,
    alarm_times: list[float],
    handback_times: list[float],
    poses: list[Array],
    covariances: list[Array],
    detections: list[int],
    particles: list[int],
    kidnap_times: list[tuple[float, float]],
    false_distance: float,
) -> list[RecoveryOutcome]:
    """Judge every search of one estimator (see :class:`RecoveryOutcome`)."""
    out = []
    for a, h, pose, cov, nd, npart in zip(
        alarm_times, handback_times, poses, covariances, detections, particles, strict=True
    ):
        k = follows_kidnap(a, kidnap_times, 30.0)
        if not np.isfinite(h):
            nan = float("nan")
            travelled = float(np.interp(t[-1], t, distance) - np.interp(a, t, distance))
            out.append(RecoveryOutcome(a, nan, nan, travelled, nd, npart, nan, nan, nan, False, k))
            continue
        true = truth_at(t, truth, h)
        err = pose - true
        err[2] = float(wrap(np.array(err[2])))
        try:
            nees = float(err @ np.linalg.solve(cov, err))
        except np.linalg.LinAlgError:
            nees = float("inf")
        pos = float(np.hypot(err[0], err[1]))
        out.append(
            RecoveryOutcome(
                a,
                h,
                h - a,
                float(np.interp(h, t, distance) - np.interp(a, t, distance)),
                nd,
                npart,
                pos,
                abs(float(err[2])),
                nees,
                pos > false_distance,
                k,
            )
        )
    return out


@dataclass(frozen=True)
class KidnapRecovery:
    """How one recovering estimator came back after one kidnapping.

    Attributes
    ----------
    kidnap
        Index of the kidnapping.
    put_down
        When it ended (s): the robot was put down.
    alarm_delay
        First alarm after the kidnapping started, from its start (s; NaN: none before the next
        kidnapping).
    time_to_recover, distance_to_recover
        From the put-down to the first hand-back that was not false, in s and in metres the
        truth travelled (NaN: none before the next kidnapping or the end).
    false_before
        False hand-backs between the put-down and that one.
    error_at_recovery
        Position error of that hand-back (m).
    after_rms, after_max
        Position error (m) from that hand-back to the next kidnapping (or the run's end).
    after_within_goal
        Fraction of those samples within the goal.
    """

    kidnap: int
    put_down: float
    alarm_delay: float
    time_to_recover: float
    distance_to_recover: float
    false_before: int
    error_at_recovery: float
    after_rms: float
    after_max: float
    after_within_goal: float


def kidnap_recoveries(
    t: Array,
    distance: Array,
    position_error: Array,
    alarms: tuple[float, ...],
    outcomes: list[RecoveryOutcome],
    kidnap_times: list[tuple[float, float]],
    goal: float,
) -> list[KidnapRecovery]:
    """Per kidnapping, the first alarm, the first good hand-back and the error after it."""
    out = []
    nan = float("nan")
    for k, (a, b) in enumerate(kidnap_times):
        nxt = kidnap_times[k + 1][0] if k + 1 < len(kidnap_times) else float(t[-1]) + 1.0
        first_alarm = [x for x in alarms if a <= x < nxt]
        hand = [o for o in outcomes if np.isfinite(o.handback_time) and b <= o.handback_time < nxt]
        good = [o for o in hand if not o.false]
        if not good:
            out.append(
                KidnapRecovery(
                    k,
                    b,
                    first_alarm[0] - a if first_alarm else nan,
                    nan,
                    nan,
                    len(hand),
                    nan,
                    nan,
                    nan,
                    nan,
                )
            )
            continue
        g = good[0]
        sel = (t >= g.handback_time) & (t < nxt)
        e = position_error[sel]
        out.append(
            KidnapRecovery(
                k,
                b,
                first_alarm[0] - a if first_alarm else nan,
                g.handback_time - b,
                float(np.interp(g.handback_time, t, distance) - np.interp(b, t, distance)),
                sum(1 for o in hand if o.false and o.handback_time < g.handback_time),
                g.position_error,
                float(np.sqrt(np.mean(e**2))) if len(e) else nan,
                float(e.max()) if len(e) else nan,
                float(np.mean(e <= goal)) if len(e) else nan,
            )
        )
    return out
