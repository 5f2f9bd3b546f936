"""What a dataset file says, as frozen objects (parsed and validated by
:mod:`pipeline.io.dataset_file`): where the recorded run is and how to read it, the floor map,
the robot's geometry, the detection thresholds, the registration search and the evaluation; the
estimators' entries are :mod:`pipeline.replay.estimator_spec`. Units: metres, seconds, radians;
raw sensor values in the robot's own units.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..fields import FieldDoc, documented, required
from ..jsonable import jsonable
from .estimator_spec import EstimatorConfig

LOG_FORMATS: tuple[str, ...] = ("thymio-text", "ros2-mcap")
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

    format: str = required(
        "", "`thymio-text` (the Thymio dataset's five text files) or `ros2-mcap` (a ROS 2 bag)"
    )
    path: str = required("", "the run's directory (`thymio-text`) or `.mcap` file")
    rate: float = documented(
        10.0, "1/s", "`thymio-text`: samples per second (its files carry no time stamps)"
    )
    odometry_topic: str = documented("/odom", "", "`ros2-mcap`: the `nav_msgs/msg/Odometry` topic")
    truth_topic: str = documented(
        "/ground_truth",
        "",
        "`ros2-mcap`: the truth pose (`PoseStamped`, `PoseWithCovarianceStamped` or `Pose2D`)",
    )
    sensor_topics: tuple[str, ...] = documented(
        ("/ground/left", "/ground/right"),
        "",
        "`ros2-mcap`: one topic per ground sensor (left, right), each a numeric message",
    )
    sensor_field: str = documented(
        "data",
        "",
        "`ros2-mcap`: the numeric field of the sensor messages (`data` of `std_msgs/msg/Float32`,"
        " `range` of `sensor_msgs/msg/Range`)",
    )


@dataclass(frozen=True)
class MapSpec:
    """The floor map: a black-and-white image of square cells.

    ``path``: the PNG (absolute after parsing); ``resolution`` (m per pixel); ``cell`` (m):
    the cell size, a whole number of pixels; ``white_above``: image values above it (0-1
    scale) are white. Pixel ``[i, j]`` covers x ∈ [i, i + 1) and y ∈ [j, j + 1) pixels in the
    map frame (the dataset's own convention: row index from x).
    """

    path: str = required("", "the map image (PNG); pixel `[i, j]` is at x = i, y = j")
    resolution: float = documented(0.01, "m", "size of one pixel")
    cell: float = documented(0.03, "m", "cell size, a whole number of pixels; one colour per cell")
    white_above: float = documented(0.5, "", "image values (0-1) above it are white")


@dataclass(frozen=True)
class RobotGeometry:
    """``axle_length`` (m): nominal wheel distance used to split odometry increments into
    wheel travels; ``sensor_forward`` (m) and ``sensor_lateral`` (m, one per sensor, left
    positive): ground-sensor positions in the robot frame."""

    axle_length: float = documented(
        0.095,
        "m",
        "nominal wheel distance (ROS Thymio driver); splits odometry increments into wheel travels",
    )
    sensor_forward: float = documented(
        0.072, "m", "ground sensors' distance ahead of the axle (the dataset authors' model)"
    )
    sensor_lateral: tuple[float, ...] = documented(
        (0.011, -0.011), "m", "ground sensors' lateral offsets, one per sensor, left positive"
    )


@dataclass(frozen=True)
class DetectionSpec:
    """Thresholds of the ground sensors (raw units): a reading above ``high`` is white, below
    ``low`` black, in between it keeps the last colour (hysteresis). The crossing time is
    interpolated where the trace passes the midpoint ``(low + high) / 2``."""

    low: float = documented(250.0, "raw", "a reading below it is black (hysteresis)")
    high: float = documented(450.0, "raw", "a reading above it is white; must exceed `low`")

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

    max_offset: float = documented(0.05, "m", "the offset grid's half-width in x and y")
    step: float = documented(0.0025, "m", "the offset grid's spacing")
    lag_min: int = documented(-3, "samples", "least lag of the sensor samples against the truth")
    lag_max: int = documented(3, "samples", "largest lag searched")
    initial_samples: int = documented(
        5, "", "the initial pose is the median of this many first truth samples"
    )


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

    method: str = documented(
        "leave-one-out",
        "",
        "`leave-one-out` (fitted on the set-up's other runs), `runs` (on the declared "
        "calibration runs) or `fixed` (the declared `offset` and `lag`); required",
        shown="required",
    )
    runs: tuple[str, ...] = documented(
        (),
        "",
        "dataset files (names beside this file, or paths): the set-up's runs (`leave-one-out`) "
        "or the calibration runs (`runs`, not this one)",
        shown="required (not with `fixed`)",
    )
    lag_min: int = documented(-3, "samples", "least sensor lag the pooled fit searches")
    lag_max: int = documented(3, "samples", "largest sensor lag the pooled fit searches")
    offset: tuple[float, float] = documented(
        (0.0, 0.0), "m", "`fixed`: the map frame is the world frame moved by this", shown="required"
    )
    lag: int = documented(
        0, "samples", "`fixed`: the sensor samples lag the truth by this", shown="required"
    )


@dataclass(frozen=True)
class EvaluationSpec:
    """``skip_distance`` (m): errors are judged after this much travel; ``goal`` (m): the
    position error the run should stay within after it; ``kidnap_speed`` (m/s): truth faster
    than this marks the robot carried (a kidnapping); ``nis_window`` (detections) and
    ``nis_alarm`` (fraction): divergence is declared when that fraction of the last
    ``nis_window`` detections failed the gate or had a normalized innovation squared above
    the 99 % point of χ²(1); ``false_recovery`` (m): a recovered pose farther than this from
    the truth when the EKF takes it is a false recovery."""

    skip_distance: float = documented(0.2, "m", "errors are judged after this much travel")
    goal: float = documented(0.03, "m", "the position error the run should stay within")
    kidnap_speed: float = documented(0.4, "m/s", "truth faster than this: the robot was carried")
    nis_window: int = documented(10, "detections", "divergence alarm: window of detections")
    nis_alarm: float = documented(
        0.7, "", "divergence alarm: this fraction of the window's detections were bad"
    )
    false_recovery: float = documented(
        0.05, "m", "a recovered pose farther than this from the truth is a false recovery"
    )


#: The top-level keys of a dataset file (the tables are the dataclasses below).
DATASET_TOP_FIELDS: tuple[FieldDoc, ...] = (
    FieldDoc("name", "string", "", "the file name", "dataset name (letters, digits, `-_.`)"),
    FieldDoc("description", "string", "", '`""`', "free text"),
    FieldDoc(
        "split",
        "string",
        "",
        "required",
        "`development` (design and tuning allowed on it) or `held-out` (scored apart)",
    ),
)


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
