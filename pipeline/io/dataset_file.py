"""Dataset files: TOML in ``scenarios/datasets/``, parsed into frozen objects and validated
completely, like scenario files.

A dataset file says where a recorded run is and how to read it (``[log]``), the floor map
(``[map]``), the robot's geometry (``[robot]``), how ground-sensor traces become detections
(``[sensor]``), how the map is registered to the motion-capture frame (``[registration]``),
how the result is judged (``[evaluation]``) and which estimators run with which noise model
(``[[estimators]]``); the objects are in :mod:`pipeline.replay.dataset_spec` and, the
estimators', :mod:`pipeline.replay.estimator_spec`. Paths are relative to the dataset file.
Units: metres, seconds, radians; raw sensor values in the robot's own units. Every problem
raises :class:`~pipeline.errors.InputError` naming the file and the field. Each key's default,
unit and meaning sit in those two modules.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import InputError
from ..estimation.particle_filter import ParticleModel
from ..replay.dataset_spec import (
    CALIBRATION_METHODS,
    LOG_FORMATS,
    SPLITS,
    CalibrationSpec,
    Dataset,
    DetectionSpec,
    EvaluationSpec,
    LogSpec,
    MapSpec,
    RegistrationSpec,
    RobotGeometry,
)
from ..replay.estimator_kinds import MARKOV_GRID, always_unknown, estimator_kinds, has_alarms
from ..replay.estimator_spec import (
    ASSOCIATION_RULES,
    RENAMED_KINDS,
    EstimatorConfig,
    MarkovConfig,
    RecoveryConfig,
)
from .names import list_toml, read_name, valid_name
from .reader import TableReader, find_toml, read_toml

DATASET_DIR = "datasets"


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
    name = read_name(top, default_name)
    description = top.string("description", "")
    split = top.string("split", choices=SPLITS)
    log = _log(top.table("log", required=True), base)
    gmap = _map(top.table("map", required=True), base)
    robot = _robot(top.table("robot"))
    sensor = _sensor(top.table("sensor"))
    registration = _registration(top.table("registration"))
    calibration = _calibration(top.table("calibration", required=True), base, source)
    evaluation = _evaluation(top.table("evaluation"))
    estimators = _estimators(top)
    top.done()
    return Dataset(
        name,
        description,
        source,
        split,
        log,
        gmap,
        robot,
        sensor,
        registration,
        calibration,
        evaluation,
        estimators,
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
    return t.finish(spec)


def _map(t: TableReader, base: Path) -> MapSpec:
    d = MapSpec("")
    path = _existing(t, "path", base, directory=False)
    resolution = t.number("resolution", d.resolution, positive=True)
    cell = t.number("cell", d.cell, positive=True)
    ratio = cell / resolution
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise t.error("cell", f"must be a whole number of pixels ({resolution:g} m), got {cell:g}")
    spec = MapSpec(path, resolution, cell, t.number("white_above", d.white_above, low=0, high=1))
    return t.finish(spec)


def _robot(t: TableReader) -> RobotGeometry:
    d = RobotGeometry()
    axle_length = t.number("axle_length", d.axle_length, positive=True)
    sensors = t.sensor_placement(forward=d.sensor_forward, lateral=d.sensor_lateral)
    t.done()
    return RobotGeometry(axle_length, sensors.forward, sensors.lateral)


def _sensor(t: TableReader) -> DetectionSpec:
    d = DetectionSpec()
    low = t.number("low", d.low)
    high = t.number("high", d.high)
    if not high > low:
        raise t.error("high", f"must be above low ({low:g}), got {high:g}")
    t.done()
    return DetectionSpec(low, high)


def _lags(t: TableReader, low: int, high: int) -> tuple[int, int]:
    """The ``lag_min`` and ``lag_max`` keys (samples; defaults ``low``, ``high``) of a
    registration search: ordered, each within 50 samples."""
    lag_min = t.integer("lag_min", low)
    lag_max = t.integer("lag_max", high)
    if lag_max < lag_min:
        raise t.error("lag_max", f"must be at least lag_min ({lag_min}), got {lag_max}")
    if max(abs(lag_min), abs(lag_max)) > 50:
        raise t.error("lag_max" if abs(lag_max) > 50 else "lag_min", "at most 50 samples")
    return lag_min, lag_max


def _registration(t: TableReader) -> RegistrationSpec:
    d = RegistrationSpec()
    max_offset = t.number("max_offset", d.max_offset, nonnegative=True, high=0.5)
    step = t.number("step", d.step, positive=True)
    if max_offset / step > 400:
        raise t.error("step", "more than 400 offsets per axis: use a larger step")
    lag_min, lag_max = _lags(t, d.lag_min, d.lag_max)
    spec = RegistrationSpec(
        max_offset,
        step,
        lag_min,
        lag_max,
        t.integer("initial_samples", d.initial_samples, low=1),
    )
    return t.finish(spec)


def _calibration(t: TableReader, base: Path, source: str) -> CalibrationSpec:
    d = CalibrationSpec()
    method = t.string("method", choices=CALIBRATION_METHODS)
    if method == "fixed":
        x, y = t.point("offset")
        return t.finish(CalibrationSpec(method, offset=(x, y), lag=t.integer("lag")))
    names = t.strings("runs", min_length=1)
    me = Path(source).resolve()
    runs: list[str] = []
    for i, raw in enumerate(names):
        p = Path(raw if raw.endswith(".toml") else f"{raw}.toml")
        full = (p if p.is_absolute() else base / p).resolve()
        if not full.is_file():
            raise InputError(t.source, f"{t.field('runs')}[{i}]", f"no such dataset file: {full}")
        if str(full) in runs:
            raise InputError(t.source, f"{t.field('runs')}[{i}]", f"{raw!r} is listed twice")
        if method == "runs" and full == me:
            raise InputError(
                t.source,
                f"{t.field('runs')}[{i}]",
                "the run scored cannot be one of its calibration runs (use leave-one-out)",
            )
        runs.append(str(full))
    if method == "leave-one-out" and not [r for r in runs if Path(r) != me]:
        raise t.error("runs", "leave-one-out needs at least one run other than this one")
    lag_min, lag_max = _lags(t, d.lag_min, d.lag_max)
    return t.finish(CalibrationSpec(method, tuple(runs), lag_min, lag_max))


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
    return t.finish(spec)


def _estimators(top: TableReader) -> tuple[EstimatorConfig, ...]:
    tables = top.tables("estimators")
    if not tables:
        raise top.error("estimators", "at least one estimator is needed")
    out: list[EstimatorConfig] = []
    seen: set[str] = set()
    for i, t in enumerate(tables):
        name = t.string("name")
        if not valid_name(name):
            raise InputError(top.source, f"estimators[{i}].name", "use letters, digits, -_.")
        if name in seen:
            raise InputError(top.source, f"estimators[{i}].name", f"duplicate name {name!r}")
        seen.add(name)
        d = EstimatorConfig(name, "beam-updates")
        old = t.raw("kind", None)
        if isinstance(old, str) and old in RENAMED_KINDS:
            raise t.error("kind", f"{old!r} is now called {RENAMED_KINDS[old]!r}")
        kind = t.string("kind", choices=estimator_kinds())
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
            unknown_start=t.boolean("unknown_start", d.unknown_start),
            markov=_markov(t.table("markov")) if t.has("markov") else None,
        )
        if spec.recovery is not None and not has_alarms(kind):
            raise InputError(
                top.source,
                f"estimators[{i}].recovery",
                f"{kind} has no alarms to recover",
            )
        if spec.unknown_start and spec.recovery is None:
            raise InputError(
                top.source,
                f"estimators[{i}].unknown_start",
                "an unknown start needs the [estimators.recovery] search"
                + (f" ({kind} always starts unknown)" if always_unknown(kind) else ""),
            )
        if spec.markov is not None and kind != MARKOV_GRID:
            raise InputError(
                top.source, f"estimators[{i}].markov", f"only a {MARKOV_GRID} has one, not {kind}"
            )
        t.done()
        out.append(spec)
    return tuple(out)


def _markov(t: TableReader) -> MarkovConfig:
    d = MarkovConfig()
    spec = MarkovConfig(
        headings=t.integer("headings", d.headings, low=4),
        resolution=t.number("resolution", d.resolution, positive=True, high=0.1),
        sigma_obs=t.number("sigma_obs", d.sigma_obs, positive=True),
        alpha_xy=t.number("alpha_xy", d.alpha_xy, nonnegative=True, high=1.0),
        alpha_theta=t.number("alpha_theta", d.alpha_theta, nonnegative=True, high=1.0),
        prob_uniform=t.number("prob_uniform", d.prob_uniform, nonnegative=True, high=0.99),
        max_prob_error=t.number("max_prob_error", d.max_prob_error, positive=True, high=0.5),
        confidence_xy=t.number("confidence_xy", d.confidence_xy, positive=True),
        confidence_heading=t.number(
            "confidence_heading", d.confidence_heading, positive=True, high=3.14159
        ),
        step_samples=t.integer("step_samples", d.step_samples, low=1),
        confident=t.number("confident", d.confident, positive=True, high=1.0),
    )
    return t.finish(spec)


def _recovery(t: TableReader) -> RecoveryConfig:
    d = RecoveryConfig(seed=0)
    spec = RecoveryConfig(
        seed=t.integer("seed", low=0),
        model=_particle_model(t, d.model),
        min_detections=t.integer("min_detections", d.min_detections, low=1),
        converged_position_sigma=t.number(
            "converged_position_sigma", d.converged_position_sigma, positive=True
        ),
        converged_heading_sigma=t.number(
            "converged_heading_sigma", d.converged_heading_sigma, positive=True
        ),
        max_travel=t.number("max_travel", d.max_travel, positive=True),
        track=t.boolean("track", d.track),
        lost_travel=t.number("lost_travel", d.lost_travel, nonnegative=True),
        lost_colour_likelihood=t.number(
            "lost_colour_likelihood", d.lost_colour_likelihood, positive=True, high=1.0
        ),
        lost_crossing_likelihood=t.number(
            "lost_crossing_likelihood", d.lost_crossing_likelihood, positive=True, high=1.0
        ),
        lost_crossings=t.integer("lost_crossings", d.lost_crossings, low=1),
        off_floor_below=t.number("off_floor_below", d.off_floor_below, nonnegative=True),
    )
    if spec.lost_travel > 0.0 and not spec.track:
        raise t.error("lost_travel", "the cloud's own alarm needs track = true")
    return t.finish(spec)


def _particle_model(t: TableReader, d: ParticleModel) -> ParticleModel:
    """The particle filter's fields of a recovery table (defaults ``d``)."""
    particles = t.integer("particles", d.particles, low=100)
    if particles > 2_000_000:
        raise t.error("particles", f"at most 2000000, got {particles}")
    min_particles = t.integer("min_particles", d.min_particles, low=10)
    if min_particles > particles:
        raise t.error(
            "min_particles", f"must be at most particles ({particles}), got {min_particles}"
        )
    initial = t.integer("initial_particles", d.initial_particles, low=0)
    if initial > 2_000_000:
        raise t.error("initial_particles", f"at most 2000000, got {initial}")
    return ParticleModel(
        particles=particles,
        initial_particles=initial,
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
    )


def find_dataset(name_or_file: str, scenario_dir: Path) -> Path:
    """A dataset file given by path, or by name in ``SCENARIOS/datasets/``."""
    return find_toml(name_or_file, scenario_dir / DATASET_DIR, "dataset")


def list_datasets(datasets_dir: Path) -> list[Path]:
    """The dataset files of a directory, sorted by name."""
    return list_toml(datasets_dir)
