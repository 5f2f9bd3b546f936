"""A whole replay: registration, detections, every estimator, and how each did against the
truth. Pure: a log, a map and a dataset in; frozen results out (the stage writes them)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from ..errors import InputError
from ..estimation.odometry_filters import wheel_travels
from ..estimation.particle_filter import CellMap
from .analysis import (
    CHI2_1_95,
    ErrorSummary,
    FittedRatios,
    distance_travelled,
    error_summary,
    fit_ratios,
    kidnappings,
    true_segments,
    wrap,
)
from .dataset_spec import Dataset
from .detections import Detections, detect_all, hysteresis_colour
from .estimator import run_estimator
from .estimator_kinds import always_unknown, runner, uses_detections
from .estimator_records import STATUS_CODES, EstimatorRun, ReplayInputs
from .estimator_spec import EstimatorConfig
from .groundmap import GroundMap
from .log import RobotLog
from .recovery_judging import (
    KidnapRecovery,
    RecoveryOutcome,
    judge_recoveries,
    kidnap_recoveries,
)
from .registration import (
    Registration,
    RegistrationProblem,
    agreement,
    align_odometry,
    initial_pose,
    register_map,
)

Array = NDArray[np.float64]

#: Distance (m) within which the truth's sensor point must be of a segment to explain a
#: detection (a third of a cell: registration and motion-capture error are a few mm).
TRUTH_TOLERANCE = 0.01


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


@dataclass(frozen=True)
class Calibration:
    """The map-to-truth registration a run is scored with (one calibration of the set-up).

    Attributes
    ----------
    method
        ``leave-one-out``, ``runs`` or ``fixed`` (:class:`~.dataset_spec.CalibrationSpec`).
    offset
        (2,) the map frame is the world frame moved by this (m).
    lag
        Sensor samples lag the truth by this many samples.
    runs
        Names of the runs it was fitted on (none for ``fixed``).
    agreement
        Mean agreement over those runs at ``offset`` and ``lag`` (NaN for ``fixed``).
    """

    method: str
    offset: Array
    lag: int
    runs: tuple[str, ...] = ()
    agreement: float = float("nan")


@dataclass(frozen=True)
class ReplayResult:
    """Everything a replay found (see :func:`replay`).

    ``calibration`` is the registration the run is scored with and ``agreement`` this run's
    agreement under it; ``per_run`` is the registration fitted on this run's own samples, and
    ``per_run_estimators`` the estimators scored under it: a diagnostic of how much the
    results depend on fitting the registration on the samples scored."""

    dataset: Dataset
    log: RobotLog
    gmap: GroundMap
    calibration: Calibration
    agreement: float
    per_run: Registration
    per_run_estimators: tuple[EstimatorResult, ...]
    start: Array
    odometry_world: Array
    distance: Array
    detections: Detections
    det_time: Array
    true_segment: NDArray[np.int64]
    true_distance: Array
    segments_world: tuple[Array, Array]
    kidnaps: tuple[tuple[int, int], ...]
    judged: NDArray[np.bool_]
    estimators: tuple[EstimatorResult, ...]
    ratios: FittedRatios

    @property
    def beam_estimators(self) -> tuple[EstimatorResult, ...]:
        """The estimators with beam updates (all but the odometry-only ones)."""
        return tuple(e for e in self.estimators if uses_detections(e.run.kind))

    @property
    def whole(self) -> NDArray[np.bool_]:
        """(n,) the samples judged from the first one: up to the first kidnapping (all when
        there is none)."""
        n = len(self.log.t)
        return np.arange(n) < (self.kidnaps[0][0] if self.kidnaps else n)

    @property
    def kidnap_times(self) -> list[tuple[float, float]]:
        """(start, end) time (s) of each kidnapping."""
        return kidnap_times(self.log.t, self.kidnaps)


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


def _checked_truth(ds: Dataset, log: RobotLog) -> Array:
    """The log's truth poses, once the log fits the dataset."""
    if log.truth is None:
        raise InputError(ds.source, "log", "the log has no truth poses: nothing to judge against")
    lateral = ds.robot.sensor_lateral
    if log.sensors.shape[1] != len(lateral):
        raise InputError(
            ds.source,
            "robot.sensor_lateral",
            f"{len(lateral)} sensors but the log has {log.sensors.shape[1]}",
        )
    return log.truth


def registration_problem(ds: Dataset, log: RobotLog, gmap: GroundMap) -> RegistrationProblem:
    """What the map of ``ds`` is registered against: the log's truth and its thresholded
    sensor traces (:class:`InputError` for a log without truth or with the wrong sensors)."""
    truth = _checked_truth(ds, log)
    white = np.column_stack(
        [log.sensors[:, j] > ds.sensor.mid for j in range(log.sensors.shape[1])]
    )
    robot = ds.robot
    return RegistrationProblem(gmap, truth, white, robot.sensor_forward, robot.sensor_lateral)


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


class _Scored(NamedTuple):
    """The estimators of a run under one registration, with what judged them."""

    inputs: ReplayInputs
    det_time: Array
    true_segment: NDArray[np.int64]
    true_distance: Array
    estimators: tuple[EstimatorResult, ...]


def is_global(cfg: EstimatorConfig) -> bool:
    """Whether ``cfg`` localizes from an unknown start (the Markov grid, or an EKF with
    ``unknown_start``)."""
    return always_unknown(cfg.kind) or cfg.unknown_start


def _score(
    ds: Dataset,
    log: RobotLog,
    gmap: GroundMap,
    det: Detections,
    start: Array,
    offset: Array,
    lag: int,
    *,
    global_estimators: bool = True,
) -> _Scored:
    """Every estimator of ``ds`` run and judged with the map moved by ``offset`` (m) and the
    detections (and the sensor readings) moved back by ``lag`` samples; without
    ``global_estimators``, only those that start from the initial pose."""
    truth = _checked_truth(ds, log)
    t = log.t
    dt = float(np.median(np.diff(t)))
    det_time = det.time - lag * dt  # sensor time → odometry / truth time
    travels = wheel_travels(log.odometry, ds.robot.axle_length)
    p0, p1 = gmap.shifted(offset)
    n = len(t)
    readings = log.sensors[np.clip(np.arange(n) + lag, 0, n - 1)]  # at the pose of sample k
    offsets = np.array([[ds.robot.sensor_forward, lat] for lat in ds.robot.sensor_lateral])
    inputs = ReplayInputs(
        t,
        travels,
        dataclasses.replace(det, time=det_time),
        offsets,
        p0,
        p1,
        gmap.normal,
        ds.robot.axle_length,
        start,
        CellMap(gmap.white, gmap.cell, offset),
        ds.evaluation.nis_window,
        ds.evaluation.nis_alarm,
        readings,
    )
    tol = max(c.direction_tolerance for c in ds.estimators)
    tseg, tdist = true_segments(truth, inputs, tolerance=TRUTH_TOLERANCE, direction_tolerance=tol)
    judge = _Judge(ds, t, truth, *_judged(ds, t, truth), tseg, gmap, p0)
    results = []
    for cfg in ds.estimators:
        if not global_estimators and is_global(cfg):
            continue
        with threadpool_limits(limits=1, user_api="blas"):  # small matrices: threads only cost
            run = (runner(cfg.kind) or run_estimator)(cfg, inputs)
        results.append(judge(cfg, run))
    return _Scored(inputs, det_time, tseg, tdist, tuple(results))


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


def replay(
    ds: Dataset,
    log: RobotLog,
    gmap: GroundMap,
    calibration: Calibration,
    *,
    per_run_diagnostic: bool = True,
) -> ReplayResult:
    """Extract detections, run every estimator of ``ds`` with the map registered by
    ``calibration``, and judge them; also fit the registration on this run alone and, with
    ``per_run_diagnostic``, score the estimators under it too (otherwise
    ``per_run_estimators`` is empty; the global-localization estimators, :func:`is_global`,
    are rescored only when the two registrations agree).

    Raises
    ------
    InputError
        When the log has no truth, or its sensor columns do not match the dataset's sensors.
    """
    problem = registration_problem(ds, log, gmap)
    truth = problem.truth
    t = log.t
    sens = ds.sensor
    per_run = register_map(problem, ds.registration)
    start = initial_pose(truth, samples=ds.registration.initial_samples)
    det = detect_all(t, log.sensors, low=sens.low, high=sens.high)
    scored = _score(ds, log, gmap, det, start, calibration.offset, calibration.lag)
    diagnostic: tuple[EstimatorResult, ...] = ()
    if per_run_diagnostic:
        same = calibration.lag == per_run.lag and np.array_equal(calibration.offset, per_run.offset)
        diagnostic = (
            scored.estimators
            if same
            else _score(
                ds, log, gmap, det, start, per_run.offset, per_run.lag, global_estimators=False
            ).estimators
        )
    travels = scored.inputs.travels
    kid = kidnappings(t, truth, speed=ds.evaluation.kidnap_speed)
    ratios = fit_ratios(truth, travels.d_l, travels.d_r, axle=ds.robot.axle_length, exclude=kid)
    distance, judged, _, _ = _judged(ds, t, truth)
    return ReplayResult(
        ds,
        log,
        gmap,
        calibration,
        agreement(problem, offset=calibration.offset, lag=calibration.lag),
        per_run,
        diagnostic,
        start,
        align_odometry(log.odometry, start),
        distance,
        det,
        scored.det_time,
        scored.true_segment,
        scored.true_distance,
        (scored.inputs.p0, scored.inputs.p1),
        tuple(kid),
        judged,
        scored.estimators,
        ratios,
    )


__all__ = [
    "Calibration",
    "EstimatorResult",
    "ReplayResult",
    "hysteresis_colour",
    "registration_problem",
    "replay",
]
