"""An estimator's run on a recorded run judged against the motion-capture truth
(:class:`EstimatorResult`): its position and heading errors, what it made of the detections
against the segments the truth crossed, its NIS statistics and its recoveries; and which
samples are judged (after the skip distance, up to the first kidnapping). World frame, metres,
seconds, radians.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .analysis import CHI2_1_95, ErrorSummary, distance_travelled, error_summary, kidnappings, wrap
from .dataset_spec import Dataset
from .estimator_records import STATUS_CODES, EstimatorRun
from .estimator_spec import EstimatorConfig
from .groundmap import GroundMap
from .recovery_judging import (
    KidnapRecovery,
    RecoveryOutcome,
    judge_recoveries,
    kidnap_recoveries,
)

Array = NDArray[np.float64]


@dataclass(frozen=True)
class EstimatorResult:
    """One estimator on one run, judged against the truth.

    ``position_error`` (n,) m and ``heading_error`` (n,) rad (signed) per sample; ``after``
    and ``whole`` the error statistics after the skip distance and from the first sample
    (both up to the first kidnapping, the whole run when there is none); the counts of
    detections by status and of misassociations (accepted, truth-explained, different
    segment) and of accepted detections the truth does not explain; the NIS statistics of
    the accepted updates; divergence alarm times (s); for an estimator that recovers, each
    search judged against the truth and, per kidnapping, how it came back.
    """

    run: EstimatorRun
    position_error: Array
    heading_error: Array
    after: ErrorSummary
    whole: ErrorSummary
    accepted: int
    no_candidate: int
    ambiguous: int
    misassociated: int
    unexplained_accepted: int
    nis_mean: float
    nis_above_95: float
    alarms: tuple[float, ...]
    recoveries: tuple[RecoveryOutcome, ...] = ()
    kidnap_recoveries: tuple[KidnapRecovery, ...] = ()


def kidnap_times(t: Array, kidnaps: Sequence[tuple[int, int]]) -> list[tuple[float, float]]:
    """(start, end) time (s) of each kidnapping given by sample indices (the end clipped to
    the last sample)."""
    return [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in kidnaps]


def same_line(
    a: NDArray[np.int64], b: NDArray[np.int64], gmap: GroundMap, p0: Array
) -> NDArray[np.bool_]:
    """Whether segments ``a[i]`` and ``b[i]`` lie on one line with one normal (collinear
    neighbours give the same measurement, so choosing one for the other is no error)."""
    ia, ib = np.maximum(a, 0), np.maximum(b, 0)
    na, nb = gmap.normal[ia], gmap.normal[ib]
    ca = np.einsum("ij,ij->i", na, p0[ia])
    cb = np.einsum("ij,ij->i", nb, p0[ib])
    same = np.all(np.abs(na - nb) < 1e-9, axis=1) & (np.abs(ca - cb) < 1e-9)
    return np.asarray(same & (a >= 0) & (b >= 0))


@dataclass(frozen=True)
class _Judge:
    """What an estimator run is judged against: sample times (s), truth poses, distance
    travelled (m), the samples judged after the skip distance and from the first sample (both
    up to the first kidnapping), the kidnappings' times (s), the segment the truth crossed at
    each detection, the map and its segments' start points (world frame)."""

    ds: Dataset
    t: Array
    truth: Array
    distance: Array
    judged: NDArray[np.bool_]
    whole: NDArray[np.bool_]
    kid_times: list[tuple[float, float]]
    true_segment: NDArray[np.int64]
    gmap: GroundMap
    p0: Array

    def __call__(self, cfg: EstimatorConfig, r: EstimatorRun) -> EstimatorResult:
        """The run ``r`` of the estimator ``cfg`` against the truth."""
        t, truth, ev, tseg = self.t, self.truth, self.ds.evaluation, self.true_segment
        pos = np.hypot(*(r.states[:, :2] - truth[:, :2]).T)
        head = wrap(r.states[:, 2] - truth[:, 2])
        out = r.outcomes
        acc = out.status == STATUS_CODES["accepted"]
        nis = out.nis[acc]
        explained = tseg >= 0
        outcomes = judge_recoveries(
            t,
            truth,
            self.distance,
            [e.alarm_time for e in r.recoveries],
            [e.handback_time for e in r.recoveries],
            [e.pose for e in r.recoveries],
            [e.covariance for e in r.recoveries],
            [e.detections for e in r.recoveries],
            [e.particles for e in r.recoveries],
            self.kid_times,
            ev.false_recovery,
        )
        per_kidnap = (
            kidnap_recoveries(t, self.distance, pos, r.alarms, outcomes, self.kid_times, ev.goal)
            if cfg.recovery is not None
            else []
        )
        misassociated = acc & explained & ~same_line(out.segment, tseg, self.gmap, self.p0)
        return EstimatorResult(
            r,
            pos,
            head,
            error_summary(pos, head, self.judged, goal=ev.goal),
            error_summary(pos, head, self.whole, goal=ev.goal),
            int(np.count_nonzero(acc)),
            int(np.count_nonzero(out.status == STATUS_CODES["no-candidate"])),
            int(np.count_nonzero(out.status == STATUS_CODES["ambiguous"])),
            int(np.count_nonzero(misassociated)),
            int(np.count_nonzero(acc & ~explained)),
            float(np.mean(nis)) if len(nis) else float("nan"),
            float(np.mean(nis > CHI2_1_95)) if len(nis) else float("nan"),
            r.alarms,
            tuple(outcomes),
            tuple(per_kidnap),
        )


def _judged(
    ds: Dataset, t: Array, truth: Array
) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_], list[tuple[float, float]]]:
    """Distance travelled (m), the samples judged after the skip distance and those judged
    from the first sample (both up to the first kidnapping), and the kidnappings' times."""
    distance = distance_travelled(truth)
    ev = ds.evaluation
    kid = kidnappings(t, truth, speed=ev.kidnap_speed)
    first_kidnap = kid[0][0] if kid else len(t)
    whole = np.arange(len(t)) < first_kidnap
    return distance, (distance >= ev.skip_distance) & whole, whole, kidnap_times(t, kid)
