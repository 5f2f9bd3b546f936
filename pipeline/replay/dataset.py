"""Dataset files: TOML in ``scenarios/datasets/``, parsed into frozen objects and validated
completely, like scenario files.

A dataset file says where a recorded run is and how to read it (``[log]``), the floor map
(``[map]``), the robot's geometry (``[robot]``), how ground-sensor traces become detections
(``[sensor]``), how the map is registered to the motion-capture frame (``[registration]``),
how the result is judged (``[evaluation]``) and which estimators run with which noise model
(``[[estimators]]``). Paths are relative to the dataset file. Units: metres, seconds,
radians; raw sensor values in the robot's own units. Every problem raises
:class:`~pipeline.errors.InputError` naming the file and the field. The README documents
every field.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..io.reader import TableReader, find_toml, read_toml
from ..jsonable import jsonable

LOG_FORMATS: tuple[str, ...] = ("thymio-text", "ros2-mcap")
ESTIMATOR_KINDS: tuple[str, ...] = ("odometry", "ekf", "calibrating-ekf")
ASSOCIATION_RULES: tuple[str, ...] = ("nearest", "crossing-rate")
DATASET_DIR = "datasets"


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


@dataclass(frozen=True)
class RecoveryConfig:
    """Recovery of a lost pose by a global particle search (:mod:`pipeline.replay.recovery`,
    :mod:`pipeline.estimation.particle_filter`), started on a divergence alarm.

    Attributes
    ----------
    seed
        Entropy of the ``numpy.random.SeedSequence`` of the estimator's random generator.
    particles
        Particles drawn when a search starts (and the most ever kept).
    min_particles
        Fewest particles kept after resampling.
    per_bin
        Particles per occupied pose bin (2 cm, 2 cm, 10°) after resampling.
    wheel_variance_per_metre, wheel_variance_per_second
        Per-particle wheel travel noise (m² per m travelled, m² per s).
    scale_sigma
        Standard deviation around 1 of each particle's wheel scale ratios.
    hit_sigma
        Spread (m) of a crossing point across its beam.
    outlier
        Probability that a detection is not a crossing of a mapped boundary.
    colour_miss
        Weight of a particle whose sensor is on the other colour than it last entered.
    colour_spacing
        Odometry travel (m) between colour checks.
    direction_tolerance
        Angle (rad) past perpendicular allowed between a sensor's motion and the crossing
        direction its colour change implies.
    min_detections
        Detections the search must have used before it may hand back.
    converged_position_sigma, converged_heading_sigma
        Hand-back when the cloud's largest position standard deviation (m) and its heading
        standard deviation (rad) are both below these.
    max_travel
        A search not handed back after this much odometry travel (m) starts over.
    """

    seed: int
    particles: int = 100000
    min_particles: int = 20000
    per_bin: int = 100
    wheel_variance_per_metre: float = 1e-4
    wheel_variance_per_second: float = 1e-6
    scale_sigma: float = 0.03
    hit_sigma: float = 0.006
    outlier: float = 0.3
    colour_miss: float = 0.5
    colour_spacing: float = 0.01
    direction_tolerance: float = 0.1
    min_detections: int = 10
    converged_position_sigma: float = 0.015
    converged_heading_sigma: float = 0.1
    max_travel: float = 3.0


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
    """A fully validated dataset file."""

    name: str
    description: str
    source: str
    log: LogSpec
    map: MapSpec
    robot: RobotGeometry
    sensor: DetectionSpec
    registration: RegistrationSpec
    evaluation: EvaluationSpec
    estimators: tuple[EstimatorConfig, ...] = field(default_factory=tuple)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary of every resolved field (paths as given, absolute)."""
        out: dict[str, Any] = jsonable(dataclasses.asdict(self))
        return out


def load_dataset(path: str | Path) -> Dataset:
    """Read and validate one dataset file.

    Raises
    ------
    InputError
        For an unreadable file, bad TOML, any invalid field, or a log or map path that does
        not exist.
    """
    p = Path(path)
    return parse_dataset(read_toml(p), str(p), p.parent, default_name=p.stem)


def parse_dataset(data: Any, source: str, base: Path, default_name: str = "dataset") -> Dataset:
    """Validate a parsed TOML document; relative paths are taken from ``base``."""
    top = TableReader(data, source)
    name = top.string("name", default_name)
    if not name or not all(ch.isalnum() or ch in "-_." for ch in name):
        raise top.error("name", "use letters, digits, '-', '_' or '.' only")
    description = top.string("description", "")
    log = _log(top.table("log", required=True), base)
    gmap = _map(top.table("map", required=True), base)
    robot = _robot(top.table("robot"))
    sensor = _sensor(top.table("sensor"))
    registration = _registration(top.table("registration"))
    evaluation = _evaluation(top.table("evaluation"))
    estimators = _estimators(top)
    top.done()
    return Dataset(
        name, description, source, log, gmap, robot, sensor, registration, evaluation, estimators
    )


def _existing(t: TableReader, key: str, base: Path, *, directory: bool) -> str:
    raw = t.string(key)
    if not raw:
        raise t.error(key, "must not be empty")
    p = Path(raw)
    full = p if p.is_absolute() else base / p
    ok = full.is_dir() if directory else full.is_file()
    if not ok:
        what = "directory" if directory else "file"
        raise t.error(key, f"no such {what}: {full}")
    return str(full.resolve())


def _log(t: TableReader, base: Path) -> LogSpec:
    d = LogSpec("thymio-text", "")
    fmt = t.string("format", choices=LOG_FORMATS)
    path = _existing(t, "path", base, directory=fmt == "thymio-text")
    if fmt == "thymio-text":
        spec = LogSpec(fmt, path, rate=t.number("rate", d.rate, positive=True))
    else:
        topics = t.strings("sensor_topics", list(d.sensor_topics), min_length=1)
        for i, topic in enumerate(topics):
            if not topic:
                raise InputError(t.source, f"{t.field('sensor_topics')}[{i}]", "empty topic")
        spec = LogSpec(
            fmt,
            path,
            odometry_topic=t.string("odometry_topic", d.odometry_topic),
            truth_topic=t.string("truth_topic", d.truth_topic),
            sensor_topics=topics,
            sensor_field=t.string("sensor_field", d.sensor_field),
        )
    t.done()
    return spec


def _map(t: TableReader, base: Path) -> MapSpec:
    d = MapSpec("")
    path = _existing(t, "path", base, directory=False)
    resolution = t.number("resolution", d.resolution, positive=True)
    cell = t.number("cell", d.cell, positive=True)
    ratio = cell / resolution
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise t.error("cell", f"must be a whole number of pixels ({resolution:g} m), got {cell:g}")
    spec = MapSpec(path, resolution, cell, t.number("white_above", d.white_above, low=0, high=1))
    t.done()
    return spec


def _robot(t: TableReader) -> RobotGeometry:
    d = RobotGeometry()
    spec = RobotGeometry(
        axle_length=t.number("axle_length", d.axle_length, positive=True),
        sensor_forward=t.number("sensor_forward", d.sensor_forward),
        sensor_lateral=t.numbers("sensor_lateral", list(d.sensor_lateral), min_length=1),
    )
    t.done()
    return spec


def _sensor(t: TableReader) -> DetectionSpec:
    d = DetectionSpec()
    low = t.number("low", d.low)
    high = t.number("high", d.high)
    if not high > low:
        raise t.error("high", f"must be above low ({low:g}), got {high:g}")
    t.done()
    return DetectionSpec(low, high)


def _registration(t: TableReader) -> RegistrationSpec:
    d = RegistrationSpec()
    max_offset = t.number("max_offset", d.max_offset, nonnegative=True, high=0.5)
    step = t.number("step", d.step, positive=True)
    if max_offset / step > 400:
        raise t.error("step", "more than 400 offsets per axis: use a larger step")
    lag_min = t.integer("lag_min", d.lag_min)
    lag_max = t.integer("lag_max", d.lag_max)
    if lag_max < lag_min:
        raise t.error("lag_max", f"must be at least lag_min ({lag_min}), got {lag_max}")
    if max(abs(lag_min), abs(lag_max)) > 50:
        raise t.error("lag_max" if abs(lag_max) > 50 else "lag_min", "at most 50 samples")
    spec = RegistrationSpec(
        max_offset,
        step,
        lag_min,
        lag_max,
        t.integer("initial_samples", d.initial_samples, low=1),
    )
    t.done()
    return spec


def _evaluation(t: TableReader) -> EvaluationSpec:
    d = EvaluationSpec()
    spec = EvaluationSpec(
        skip_distance=t.number("skip_distance", d.skip_distance, nonnegative=True),
        goal=t.number("goal", d.goal, positive=True),
        kidnap_speed=t.number("kidnap_speed", d.kidnap_speed, positive=True),
        nis_window=t.integer("nis_window", d.nis_window, low=1),
        nis_alarm=t.number("nis_alarm", d.nis_alarm, positive=True, high=1.0),
        false_recovery=t.number("false_recovery", d.false_recovery, positive=True),
    )
    t.done()
    return spec


def _estimators(top: TableReader) -> tuple[EstimatorConfig, ...]:
    tables = top.tables("estimators")
    if not tables:
        raise top.error("estimators", "at least one estimator is needed")
    out: list[EstimatorConfig] = []
    seen: set[str] = set()
    for i, t in enumerate(tables):
        name = t.string("name")
        if not name or not all(ch.isalnum() or ch in "-_." for ch in name):
            raise InputError(top.source, f"estimators[{i}].name", "use letters, digits, -_.")
        if name in seen:
            raise InputError(top.source, f"estimators[{i}].name", f"duplicate name {name!r}")
        seen.add(name)
        d = EstimatorConfig(name, "ekf")
        kind = t.string("kind", choices=ESTIMATOR_KINDS)
        spec = EstimatorConfig(
            name=name,
            kind=kind,
            wheel_variance_per_metre=t.number(
                "wheel_variance_per_metre", d.wheel_variance_per_metre, nonnegative=True, high=1
            ),
            wheel_variance_per_second=t.number(
                "wheel_variance_per_second", d.wheel_variance_per_second, nonnegative=True, high=1
            ),
            initial_position_sigma=t.number(
                "initial_position_sigma", d.initial_position_sigma, positive=True
            ),
            initial_heading_sigma=t.number(
                "initial_heading_sigma", d.initial_heading_sigma, positive=True
            ),
            sensor_sigma=t.number("sensor_sigma", d.sensor_sigma, positive=True),
            gate=t.number("gate", d.gate, positive=True),
            ambiguity=t.number("ambiguity", d.ambiguity, nonnegative=True),
            direction_tolerance=t.number(
                "direction_tolerance", d.direction_tolerance, nonnegative=True, high=1.5707963
            ),
            scale_sigma=t.number("scale_sigma", d.scale_sigma, positive=True, high=0.5),
            axle_sigma=t.number("axle_sigma", d.axle_sigma, positive=True, high=0.5),
            scale_variance_per_metre=t.number(
                "scale_variance_per_metre", d.scale_variance_per_metre, nonnegative=True, high=1
            ),
            association=t.string("association", d.association, choices=ASSOCIATION_RULES),
            extent_update=t.boolean("extent_update", d.extent_update),
            recovery=_recovery(t.table("recovery")) if t.has("recovery") else None,
        )
        if spec.recovery is not None and kind == "odometry":
            raise InputError(
                top.source, f"estimators[{i}].recovery", "odometry-only has no alarms to recover"
            )
        t.done()
        out.append(spec)
    return tuple(out)


def _recovery(t: TableReader) -> RecoveryConfig:
    d = RecoveryConfig(seed=0)
    seed = t.integer("seed", low=0)
    particles = t.integer("particles", d.particles, low=100)
    if particles > 2_000_000:
        raise t.error("particles", f"at most 2000000, got {particles}")
    min_particles = t.integer("min_particles", d.min_particles, low=10)
    if min_particles > particles:
        raise t.error(
            "min_particles", f"must be at most particles ({particles}), got {min_particles}"
        )
    spec = RecoveryConfig(
        seed=seed,
        particles=particles,
        min_particles=min_particles,
        per_bin=t.integer("per_bin", d.per_bin, low=1),
        wheel_variance_per_metre=t.number(
            "wheel_variance_per_metre", d.wheel_variance_per_metre, nonnegative=True, high=1
        ),
        wheel_variance_per_second=t.number(
            "wheel_variance_per_second", d.wheel_variance_per_second, nonnegative=True, high=1
        ),
        scale_sigma=t.number("scale_sigma", d.scale_sigma, nonnegative=True, high=0.5),
        hit_sigma=t.number("hit_sigma", d.hit_sigma, positive=True, high=0.1),
        outlier=t.number("outlier", d.outlier, positive=True, high=1.0),
        colour_miss=t.number("colour_miss", d.colour_miss, positive=True, high=1.0),
        colour_spacing=t.number("colour_spacing", d.colour_spacing, positive=True),
        direction_tolerance=t.number(
            "direction_tolerance", d.direction_tolerance, nonnegative=True, high=1.5707963
        ),
        min_detections=t.integer("min_detections", d.min_detections, low=1),
        converged_position_sigma=t.number(
            "converged_position_sigma", d.converged_position_sigma, positive=True
        ),
        converged_heading_sigma=t.number(
            "converged_heading_sigma", d.converged_heading_sigma, positive=True
        ),
        max_travel=t.number("max_travel", d.max_travel, positive=True),
    )
    t.done()
    return spec


def find_dataset(name_or_file: str, scenario_dir: Path) -> Path:
    """A dataset file given by path, or by name in ``SCENARIOS/datasets/``."""
    return find_toml(name_or_file, scenario_dir / DATASET_DIR, "dataset")


def list_datasets(datasets_dir: Path) -> list[Path]:
    """The dataset files of a directory, sorted by name."""
    return sorted(datasets_dir.glob("*.toml"))
