"""What a dataset file says, as frozen objects (parsed and validated by
:mod:`pipeline.replay.dataset`): where the recorded run is and how to read it, the floor map,
the robot's geometry, the detection thresholds, the registration search, the evaluation, and
the estimators with their noise models and recovery settings. Units: metres, seconds,
radians; raw sensor values in the robot's own units.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..estimation.particle_filter import ParticleModel
from ..jsonable import jsonable

LOG_FORMATS: tuple[str, ...] = ("thymio-text", "ros2-mcap")
ESTIMATOR_KINDS: tuple[str, ...] = ("odometry", "ekf", "calibrating-ekf")
ASSOCIATION_RULES: tuple[str, ...] = ("nearest", "crossing-rate")
SPLITS: tuple[str, ...] = ("development", "held-out")
CALIBRATION_METHODS: tuple[str, ...] = ("leave-one-out", "runs", "fixed")


@dataclass(frozen=True)
class LogSpec:
    """Where the recorded run is and how it is stored.

    Attributes
    ----------
    format
        ``thymio-text`` (the Thymio dataset's five text files, one sample a line) or
        ``ros2-mcap`` (a ROS 2 bag in MCAP, CDR messages).
    path
        The run's directory (``thymio-text``) or ``.mcap`` file (``ros2-mcap``), absolute.
    rate
        Samples per second of a ``thymio-text`` run (its files carry no time stamps).
    odometry_topic, truth_topic
        ``ros2-mcap``: the ``nav_msgs/msg/Odometry`` topic and the truth pose topic
        (``geometry_msgs/msg/PoseStamped``, ``PoseWithCovarianceStamped`` or ``Pose2D``).
    sensor_topics
        ``ros2-mcap``: one topic per ground sensor (left, right), each a numeric message.
    sensor_field
        ``ros2-mcap``: the numeric field of the sensor messages (``data`` of
        ``std_msgs/msg/Float32``, ``range`` of ``sensor_msgs/msg/Range``, ...).
    """

    format: str
    path: str
    rate: float = 10.0
    odometry_topic: str = "/odom"
    truth_topic: str = "/ground_truth"
    sensor_topics: tuple[str, ...] = ("/ground/left", "/ground/right")
    sensor_field: str = "data"


@dataclass(frozen=True)
class MapSpec:
    """The floor map: a black-and-white image of square cells.

    ``path``: the PNG (absolute after parsing); ``resolution`` (m per pixel); ``cell`` (m):
    the cell size, a whole number of pixels; ``white_above``: image values above it (0-1
    scale) are white. Pixel ``[i, j]`` covers x ∈ [i, i + 1) and y ∈ [j, j + 1) pixels in the
    map frame (the dataset's own convention: row index from x).
    """

    path: str
    resolution: float = 0.01
    cell: float = 0.03
    white_above: float = 0.5


@dataclass(frozen=True)
class RobotGeometry:
    """``axle_length`` (m): nominal wheel distance used to split odometry increments into
    wheel travels; ``sensor_forward`` (m) and ``sensor_lateral`` (m, one per sensor, left
    positive): ground-sensor positions in the robot frame."""

    axle_length: float = 0.095
    sensor_forward: float = 0.072
    sensor_lateral: tuple[float, ...] = (0.011, -0.011)


@dataclass(frozen=True)
class DetectionSpec:
    """Thresholds of the ground sensors (raw units): a reading above ``high`` is white, below
    ``low`` black, in between it keeps the last colour (hysteresis). The crossing time is
    interpolated where the trace passes the midpoint ``(low + high) / 2``."""

    low: float = 250.0
    high: float = 450.0

    @property
    def mid(self) -> float:
        """The midpoint of the two thresholds (raw units)."""
        return 0.5 * (self.low + self.high)


@dataclass(frozen=True)
class RegistrationSpec:
    """The map-to-truth offset search: offsets on a square grid of ``step`` (m) up to
    ``max_offset`` (m) in x and y, lags of the sensor samples against the truth from
    ``lag_min`` to ``lag_max`` samples; ``initial_samples``: the initial pose is the median
    of the first truth samples (the robot stands still at the start)."""

    max_offset: float = 0.05
    step: float = 0.0025
    lag_min: int = -3
    lag_max: int = 3
    initial_samples: int = 5


@dataclass(frozen=True)
class CalibrationSpec:
    """The map-to-truth offset and sensor lag the run is *scored* with: one calibration of the
    set-up (floor, motion capture, sensors), never fitted on the samples scored.

    Attributes
    ----------
    method
        ``leave-one-out``: fitted on the set-up's other runs (``runs`` without this one);
        ``runs``: fitted on the declared calibration runs ``runs`` (this run must not be among
        them); ``fixed``: the declared ``offset`` and ``lag``.
    runs
        The set-up's runs (``leave-one-out``) or the calibration runs (``runs``): dataset files,
        absolute after parsing (given by name, ``NAME`` for ``NAME.toml`` beside this file, or
        by a path relative to it).
    lag_min, lag_max
        Sensor lags (samples) searched by the pooled fit; the offsets searched are those of
        :class:`RegistrationSpec` (``max_offset``, ``step``).
    offset, lag
        ``fixed``: the map frame is the world frame moved by ``offset`` (m), the sensor samples
        lag the truth by ``lag`` samples.
    """

    method: str = "leave-one-out"
    runs: tuple[str, ...] = ()
    lag_min: int = -3
    lag_max: int = 3
    offset: tuple[float, float] = (0.0, 0.0)
    lag: int = 0


@dataclass(frozen=True)
class EvaluationSpec:
    """``skip_distance`` (m): errors are judged after this much travel; ``goal`` (m): the
    position error the run should stay within after it; ``kidnap_speed`` (m/s): truth faster
    than this marks the robot carried (a kidnapping); ``nis_window`` (detections) and
    ``nis_alarm`` (fraction): divergence is declared when that fraction of the last
    ``nis_window`` detections failed the gate or had a normalized innovation squared above
    the 99 % point of χ²(1); ``false_recovery`` (m): a recovered pose farther than this from
    the truth when the EKF takes it is a false recovery."""

    skip_distance: float = 0.2
    goal: float = 0.03
    kidnap_speed: float = 0.4
    nis_window: int = 10
    nis_alarm: float = 0.7
    false_recovery: float = 0.05


#: The recovery search's particle filter: more particles, wider crossing and outlier models
#: and a milder colour check than :class:`~pipeline.estimation.particle_filter.ParticleModel`'s
#: defaults (real detections).
RECOVERY_PARTICLES = ParticleModel(
    particles=100000,
    min_particles=20000,
    per_bin=100,
    hit_sigma=0.006,
    outlier=0.3,
    colour_miss=0.5,
)


@dataclass(frozen=True)
class RecoveryConfig:
    """Recovery of a lost pose by a global particle search (:mod:`pipeline.replay.recovery`,
    :mod:`pipeline.estimation.particle_filter`), started on a divergence alarm.

    Attributes
    ----------
    seed
        Entropy of the ``numpy.random.SeedSequence`` of the estimator's random generator.
    model
        The particle filter's sizes and noise (the dataset file gives its fields in the
        recovery table itself).
    min_detections
        Detections the search must have used before it may hand back.
    converged_position_sigma, converged_heading_sigma
        Hand-back when the cloud's largest position standard deviation (m) and its heading
        standard deviation (rad) are both below these.
    max_travel
        A search not handed back after this much odometry travel (m) starts over.
    """

    seed: int
    model: ParticleModel = RECOVERY_PARTICLES
    min_detections: int = 10
    converged_position_sigma: float = 0.015
    converged_heading_sigma: float = 0.1
    max_travel: float = 3.0

    def to_dict(self) -> dict[str, Any]:
        """The flat table of the dataset file: the seed, the model's fields, the rest."""
        d = dataclasses.asdict(self)
        model = d.pop("model")
        return {"seed": d.pop("seed"), **model, **d}


@dataclass(frozen=True)
class EstimatorConfig:
    """One estimator and its noise model.

    Attributes
    ----------
    name
        Label of the estimator in tables and logs.
    kind
        ``odometry`` (dead reckoning), ``ekf`` (x, y, θ with beam updates, eqs. 5-7 at the
        sensor) or ``calibrating-ekf`` (adds the left/right wheel and axle scales).
    wheel_variance_per_metre
        Variance (m² per metre of the wheel's travel) of each wheel's travel error.
    wheel_variance_per_second
        Variance (m² per second) of each wheel's travel error added whatever the motion
        (odometry drift of a standing robot).
    initial_position_sigma, initial_heading_sigma
        Standard deviations of the initial estimate (m, rad).
    sensor_sigma
        Standard deviation (m) of the crossing point across the boundary line.
    gate
        χ² gate (2 dof) on the distance from the predicted sensor point to a segment.
    ambiguity
        A detection is dropped when a second segment is within this much χ² of the best.
    direction_tolerance
        Angle (rad) beyond perpendicular by which the estimated sensor motion may point
        against the crossing direction the colour change implies.
    scale_sigma, axle_sigma
        ``calibrating-ekf``: initial standard deviations of the wheel and axle scales.
    scale_variance_per_metre
        ``calibrating-ekf``: random-walk variance of each scale per metre travelled.
    association
        ``nearest`` (the candidate nearest in χ²) or ``crossing-rate`` (the most likely
        candidate, the χ² likelihood times the rate at which the sensor's motion crosses the
        segment; :func:`pipeline.replay.association.associate`).
    extent_update
        After each beam update, also use that the crossing point lies on the segment's extent
        (its run of collinear neighbours): a truncated-Gaussian update along the line
        (:func:`pipeline.estimation.odometry_filters.extent_update`).
    recovery
        ``ekf`` and ``calibrating-ekf``: recover from divergence alarms by a global particle
        search (None: no recovery).
    """

    name: str
    kind: str
    wheel_variance_per_metre: float = 1e-4
    wheel_variance_per_second: float = 1e-6
    initial_position_sigma: float = 0.003
    initial_heading_sigma: float = 0.03
    sensor_sigma: float = 0.004
    gate: float = 9.21
    ambiguity: float = 0.0
    direction_tolerance: float = 0.3
    scale_sigma: float = 0.03
    axle_sigma: float = 0.05
    scale_variance_per_metre: float = 1e-6
    association: str = "nearest"
    extent_update: bool = False
    recovery: RecoveryConfig | None = None


@dataclass(frozen=True)
class Dataset:
    """A fully validated dataset file.

    ``split``: ``development`` (design and tuning allowed on it) or ``held-out`` (scored only);
    ``registration``: the per-run fit, a diagnostic; ``calibration``: the registration the run is
    scored with."""

    name: str
    description: str
    source: str
    split: str
    log: LogSpec
    map: MapSpec
    robot: RobotGeometry
    sensor: DetectionSpec
    registration: RegistrationSpec
    calibration: CalibrationSpec
    evaluation: EvaluationSpec
    estimators: tuple[EstimatorConfig, ...] = field(default_factory=tuple)

    def calibration_runs(self) -> tuple[str, ...]:
        """The dataset files the calibration is fitted on (``leave-one-out``: the set-up's runs
        but this one; ``runs``: the declared ones; ``fixed``: none)."""
        cal = self.calibration
        if cal.method == "fixed":
            return ()
        if cal.method == "leave-one-out":
            me = str(Path(self.source).resolve())
            return tuple(r for r in cal.runs if r != me)
        return cal.runs

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary of every resolved field (paths as given, absolute)."""
        out: dict[str, Any] = jsonable(dataclasses.asdict(self))
        for d, spec in zip(out["estimators"], self.estimators, strict=True):
            if spec.recovery is not None:
                d["recovery"] = jsonable(spec.recovery.to_dict())
        return out
