"""A whole replay: registration, detections, every estimator, and how each did against the
truth (judged by :mod:`pipeline.replay.scoring`). Pure: a log, a map and a dataset in; frozen
results out (the stage writes them)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from ..errors import InputError
from ..estimation.odometry_filters import wheel_travels
from ..estimation.particle_filter import CellMap
from .analysis import FittedRatios, fit_ratios, kidnappings, true_segments
from .dataset_spec import Dataset
from .detections import Detections, detect_all, hysteresis_colour
from .estimator import run_estimator
from .estimator_kinds import always_unknown, runner, uses_detections
from .estimator_records import EstimatorRun, ReplayInputs
from .estimator_spec import EstimatorConfig
from .groundmap import GroundMap
from .log import RobotLog
from .registration import (
    Registration,
    RegistrationProblem,
    agreement,
    align_odometry,
    initial_pose,
    register_map,
)
from .scoring import EstimatorResult, _Judge, _judged, kidnap_times

Array = NDArray[np.float64]

#: Distance (m) within which the truth's sensor point must be of a segment to explain a
#: detection (a third of a cell: registration and motion-capture error are a few mm).
TRUTH_TOLERANCE = 0.01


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
    offset_covariance
        (2, 2) covariance (m²) of this run's own map offset about ``offset``, from the spread
        of the calibration runs' own offsets
        (:func:`~pipeline.replay.registration.offset_spread`; zero for ``fixed``): added to the
        position variances every map-relative estimator reports (D.11).
    """

    method: str
    offset: Array
    lag: int
    runs: tuple[str, ...] = ()
    agreement: float = float("nan")
    offset_covariance: Array = field(default_factory=lambda: np.zeros((2, 2)))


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
    offset_covariance: Array | None = None,
) -> _Scored:
    """Every estimator of ``ds`` run and judged with the map moved by ``offset`` (m) and the
    detections (and the sensor readings) moved back by ``lag`` samples; without
    ``global_estimators``, only those that start from the initial pose. The diagonal of
    ``offset_covariance`` (m², the offset's own uncertainty) is added to the position
    variances of the estimators that use the map (D.11)."""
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
        if offset_covariance is not None and uses_detections(cfg.kind):
            run = with_offset_uncertainty(run, offset_covariance)
        results.append(judge(cfg, run))
    return _Scored(inputs, det_time, tseg, tdist, tuple(results))


def with_offset_uncertainty(run: EstimatorRun, offset_covariance: Array) -> EstimatorRun:
    """``run`` with the map offset's covariance ``offset_covariance`` (2, 2) (m²) added to
    what it reports of its position (D.11): the diagonal to its position variances, the
    whole to the position block of each hand-back covariance of its searches."""
    var = run.variances.copy()
    var[:, :2] += np.diag(offset_covariance)
    block = np.zeros((3, 3))
    block[:2, :2] = offset_covariance
    events = tuple(
        dataclasses.replace(e, covariance=np.asarray(e.covariance) + block) for e in run.recoveries
    )
    return dataclasses.replace(run, variances=var, recoveries=events)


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
    scored = _score(
        ds,
        log,
        gmap,
        det,
        start,
        calibration.offset,
        calibration.lag,
        offset_covariance=calibration.offset_covariance,
    )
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
