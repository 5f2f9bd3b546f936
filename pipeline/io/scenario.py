"""Scenario files: TOML in ``scenarios/``, parsed into the frozen objects of
:mod:`pipeline.specs` and validated completely.

Units everywhere: metres, seconds, radians. Every problem raises :class:`InputError` naming the
file and the field (``error: FILE: FIELD: what is wrong`` on the command line). The README
documents every field.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..estimation.registry import ESTIMATORS
from ..geometry import BEAM_KINDS, Beam
from ..robots.registry import ROBOTS
from ..specs import (
    OPTIMIZE_METHODS,
    TRAJECTORY_KINDS,
    ControlSpec,
    EstimatorSpec,
    Landmark,
    NoiseSpec,
    OptimizeSpec,
    RobotSpec,
    Scenario,
    ScheduleSpec,
    SensorSpec,
    SimulationSpec,
    TrajectorySpec,
    wheel_variance,
)
from .reader import TableReader, find_toml, read_toml


# ---------------------------------------------------------------------- parsing
def load_scenario(path: str | Path) -> Scenario:
    """Read and validate one scenario file.

    Raises
    ------
    InputError
        For an unreadable file, bad TOML or any invalid field.
    """
    return parse_scenario(read_toml(path), str(path), default_name=Path(path).stem)


def parse_scenario(data: Any, source: str, default_name: str = "scenario") -> Scenario:
    """Validate a TOML document (already parsed into dicts) and build the :class:`Scenario`."""
    top = TableReader(data, source)
    name = top.string("name", default_name)
    if not name or not all(ch.isalnum() or ch in "-_." for ch in name):
        raise top.error("name", "use letters, digits, '-', '_' or '.' only")
    description = top.string("description", "")
    figure = top.string("figure", "")

    landmarks = _landmarks(top)
    lm_names = {lm.name for lm in landmarks}
    beams = _beams(top)
    robot = _robot(top.table("robot"))
    control = _control(top.table("control"))
    simulation = _simulation(top.table("simulation", required=True))
    trajectory = _trajectory(top.table("trajectory", required=True), lm_names, simulation)
    initial = _initial(top)
    noise = _noise(top.table("noise"), robot.model)
    schedule = None
    if top.has("schedule"):
        schedule = _schedule(top.table("schedule"), lm_names, simulation)
    has_schedule = schedule is not None or trajectory.kind == "primitives"
    optimize = _optimize(top.table("optimize"), has_schedule, simulation)
    if optimize.method == "heuristic" and len(landmarks) < 2:
        raise top.error("landmarks", "the heuristic needs at least two landmarks")
    sensor = _sensor(top.table("sensor"))
    estimator = _estimator(top.table("estimator"))
    top.done()
    return Scenario(
        name,
        description,
        figure,
        landmarks,
        beams,
        robot,
        control,
        trajectory,
        initial,
        noise,
        simulation,
        schedule,
        optimize,
        sensor,
        estimator,
    )


def _unique(reader: TableReader, key: str, index: int, name: str, seen: set[str]) -> None:
    if name in seen:
        raise InputError(reader.source, f"{key}[{index}].name", f"duplicate name {name!r}")
    if not name:
        raise InputError(reader.source, f"{key}[{index}].name", "must not be empty")
    seen.add(name)


def _landmarks(top: TableReader) -> tuple[Landmark, ...]:
    out: list[Landmark] = []
    seen: set[str] = set()
    for i, t in enumerate(top.tables("landmarks", [])):
        name = t.string("name")
        _unique(top, "landmarks", i, name, seen)
        out.append(Landmark(name, t.number("x"), t.number("y")))
        t.done()
    return tuple(out)


def _beams(top: TableReader) -> tuple[Beam, ...]:
    out: list[Beam] = []
    seen: set[str] = set()
    for i, t in enumerate(top.tables("beams", [])):
        name = t.string("name")
        _unique(top, "beams", i, name, seen)
        kind = t.string("kind", "line", choices=BEAM_KINDS)
        out.append(_one_beam(t, name, kind))
        t.done()
    return tuple(out)


def _one_beam(t: TableReader, name: str, kind: str) -> Beam:
    has_coeffs = any(k in t.data for k in ("a", "b", "c"))
    if kind == "line":
        if has_coeffs and "points" in t.data:
            raise t.error("points", "give either a, b, c or points, not both")
        if has_coeffs:
            a, b, c = t.number("a"), t.number("b"), t.number("c")
            if math.hypot(a, b) == 0.0:
                raise t.error("a", "a and b must not both be zero")
            return Beam.from_coefficients(name, a, b, c)
        p, q = _two_points(t)
        return Beam.from_points(name, p, q, "line")
    if has_coeffs:
        key = next(k for k in ("a", "b", "c") if k in t.data)
        raise t.error(key, f"a {kind} is given by points, not by coefficients")
    if kind == "segment":
        p, q = _two_points(t)
        return Beam.from_points(name, p, q, "segment")
    # ray: origin + direction, or points (origin, a second point)
    if "origin" in t.data or "direction" in t.data:
        o = t.point("origin")
        d = t.point("direction")
        if math.hypot(*d) == 0.0:
            raise t.error("direction", "must not be the zero vector")
        return Beam.ray(name, o, d)
    p, q = _two_points(t)
    return Beam.from_points(name, p, q, "ray")


def _two_points(t: TableReader) -> tuple[tuple[float, float], tuple[float, float]]:
    pts = t.points("points", min_length=2)
    if len(pts) != 2:
        raise t.error("points", f"expected exactly 2 points, got {len(pts)}")
    p, q = pts
    if math.hypot(q[0] - p[0], q[1] - p[1]) == 0.0:
        raise t.error("points", "the two points coincide (zero length)")
    return p, q


def _robot(t: TableReader) -> RobotSpec:
    d = RobotSpec()
    spec = RobotSpec(
        model=t.string("model", d.model, choices=tuple(ROBOTS)),
        wheel_radius=t.number("wheel_radius", d.wheel_radius, positive=True),
        axle_length=t.number("axle_length", d.axle_length, positive=True),
        steps_per_revolution=t.integer("steps_per_revolution", d.steps_per_revolution, low=1),
        max_steps_per_second=t.number(
            "max_steps_per_second", d.max_steps_per_second, positive=True
        ),
        sensor_forward=t.number("sensor_forward", d.sensor_forward),
        sensor_lateral=t.numbers("sensor_lateral", list(d.sensor_lateral), min_length=1),
    )
    t.done()
    return spec


def _control(t: TableReader) -> ControlSpec:
    d = ControlSpec()
    q = t.numbers("q", list(d.q), length=4, positive=True)
    r = t.numbers("r", list(d.r), length=2, positive=True)
    spec = ControlSpec(
        q=(q[0], q[1], q[2], q[3]),
        r=(r[0], r[1]),
        cos_power=t.number("cos_power", d.cos_power, low=0.0, high=16.0),
        fade=t.number("fade", d.fade, positive=True),
    )
    t.done()
    return spec


def _simulation(t: TableReader) -> SimulationSpec:
    dt = t.number("dt", positive=True)
    duration = t.number("duration", positive=True)
    if dt >= duration:
        raise t.error("dt", f"must be smaller than duration ({duration:g} s)")
    if duration / dt > 5e6:
        raise t.error("dt", "more than 5,000,000 steps: use a larger dt")
    spec = SimulationSpec(dt, duration, t.integer("seeds", 1, low=1), t.integer("seed", 0, low=0))
    t.done()
    return spec


def _sequence(t: TableReader, names: set[str]) -> tuple[str, ...]:
    seq = t.strings("sequence", min_length=1)
    for i, s in enumerate(seq):
        if s not in names:
            raise InputError(t.source, f"{t.field('sequence')}[{i}]", f"undefined landmark {s!r}")
    return seq


def _trajectory(t: TableReader, names: set[str], sim: SimulationSpec) -> TrajectorySpec:
    kind = t.string("kind", choices=TRAJECTORY_KINDS)
    if kind == "primitives":
        seq = _sequence(t, names)
        times = _times_required(t, "times", len(seq) - 1, sim)
        spec = TrajectorySpec(kind, sequence=seq, times=times)
    elif kind == "line":
        spec = TrajectorySpec(
            kind,
            start=t.point("start"),
            heading=t.number("heading"),
            speed=t.number("speed", positive=True),
        )
    elif kind == "circle":
        direction = t.integer("direction", 1)
        if direction not in (-1, 1):
            raise t.error("direction", "must be 1 (counter-clockwise) or -1 (clockwise)")
        spec = TrajectorySpec(
            kind,
            center=t.point("center"),
            radius=t.number("radius", positive=True),
            speed=t.number("speed", positive=True),
            start_angle=t.number("start_angle", 0.0),
            direction=direction,
        )
    elif kind == "lemniscate":
        spec = TrajectorySpec(
            kind,
            center=t.point("center"),
            half_width=t.number("half_width", positive=True),
            period=t.number("period", positive=True),
        )
    else:
        pts = t.points("points", min_length=2)
        for i, (p, q) in enumerate(itertools.pairwise(pts)):
            if p == q:
                raise InputError(
                    t.source,
                    f"{t.field('points')}[{i + 1}]",
                    "repeats the previous point (zero-length segment)",
                )
        spec = TrajectorySpec(
            kind,
            points=pts,
            speed=t.number("speed", positive=True),
            closed=t.boolean("closed", False),
        )
    t.done()
    return spec


def _times_required(t: TableReader, key: str, n: int, sim: SimulationSpec) -> tuple[float, ...]:
    if n == 0:
        times = t.numbers(key, [], length=0)
        return times
    times = t.numbers(key, length=n)
    for i, (a, b) in enumerate(itertools.pairwise(times)):
        if not b > a:
            raise InputError(
                t.source, f"{t.field(key)}[{i + 1}]", f"times out of order ({b:g} after {a:g})"
            )
    for i, x in enumerate(times):
        if not 0.0 < x < sim.duration:
            raise InputError(
                t.source,
                f"{t.field(key)}[{i}]",
                f"must lie strictly inside (0, duration = {sim.duration:g} s)",
            )
    return times


def _initial(top: TableReader) -> tuple[float, float, float, float, float] | None:
    if not top.has("initial"):
        return None
    t = top.table("initial")
    x = (
        t.number("x"),
        t.number("y"),
        t.number("theta", 0.0),
        t.number("v", 0.0),
        t.number("omega", 0.0),
    )
    t.done()
    return x


def _noise(t: TableReader, model: str) -> NoiseSpec:
    """The noise table; its defaults are the robot model's (``ROBOTS[model].default_noise``): an
    e-puck's are the cited values of :data:`~pipeline.specs.EPUCK_NOISE`, the unicycle's are zero
    (the noiseless robot of eq. 1).

    The random wheel error is given either as ``wheel_variance_per_metre`` (m² per metre) or as
    ``wheel_speed_sigma``, the cited per-step form that :func:`wheel_variance` converts; it is
    held as the latter.
    """
    d = ROBOTS[model].default_noise
    per_metre, per_step = "wheel_variance_per_metre", "wheel_speed_sigma"
    if t.has(per_metre) and t.has(per_step):
        raise t.error(per_step, f"give either {per_metre} or {per_step}, not both")
    if t.has(per_metre):
        sigma = math.sqrt(t.number(per_metre, nonnegative=True, high=0.01) / wheel_variance(1.0))
    else:
        sigma = t.number(per_step, d.wheel_speed_sigma, nonnegative=True, high=1.0)
    scales = {
        key: t.number(key, getattr(d, key), positive=True)
        for key in ("left_wheel_scale", "right_wheel_scale", "axle_scale")
    }
    spreads = {
        key: t.number(key, getattr(d, key), nonnegative=True)
        for key in ("wheel_scale_spread", "axle_scale_spread")
    }
    for scale, spread in (
        ("left_wheel_scale", "wheel_scale_spread"),
        ("right_wheel_scale", "wheel_scale_spread"),
        ("axle_scale", "axle_scale_spread"),
    ):
        if 3.0 * spreads[spread] >= scales[scale]:
            raise t.error(spread, f"must be below a third of {scale} (ratios stay positive)")
    spec = NoiseSpec(
        wheel_speed_sigma=sigma,
        population=t.boolean("population", d.population),
        initial_position_sigma=t.number(
            "initial_position_sigma", d.initial_position_sigma, nonnegative=True
        ),
        initial_heading_sigma=t.number(
            "initial_heading_sigma", d.initial_heading_sigma, nonnegative=True
        ),
        **scales,
        **spreads,
    )
    t.done()
    return spec


def _schedule(t: TableReader, names: set[str], sim: SimulationSpec) -> ScheduleSpec:
    """Explicit ``times``, or ``dwell``: the sequence repeated with equal dwell to the end."""
    seq = _sequence(t, names)
    if t.has("dwell"):
        if t.has("times"):
            raise t.error("times", "give either times or dwell, not both")
        dwell = t.number("dwell", positive=True)
        n = math.ceil(sim.duration / dwell - 1e-9)
        if n > 100_000:
            raise t.error("dwell", "more than 100,000 switches: use a longer dwell")
        t.done()
        full = tuple(seq[i % len(seq)] for i in range(n))
        times = tuple(dwell * (i + 1) for i in range(n - 1))
        return ScheduleSpec(full, times)
    times = _times_required(t, "times", len(seq) - 1, sim)
    t.done()
    return ScheduleSpec(seq, times)


def _optimize(t: TableReader, has_schedule: bool, sim: SimulationSpec) -> OptimizeSpec:
    d = OptimizeSpec()
    w = t.numbers("weight", list(d.weight), length=5, nonnegative=True)
    if sum(w) == 0:
        raise t.error("weight", "at least one weight must be positive")
    method = t.string("method", "times" if has_schedule else "heuristic", choices=OPTIMIZE_METHODS)
    if method in ("given", "times") and not has_schedule:
        raise t.error("method", f"{method!r} needs a [schedule] table")
    window = t.number("window", sim.duration, positive=True)
    if window > sim.duration:
        raise t.error("window", f"longer than the duration ({sim.duration:g} s)")
    spec = OptimizeSpec(
        weight=(w[0], w[1], w[2], w[3], w[4]),
        method=method,
        steps=t.integer("steps", d.steps, low=2),
        window=window,
        gtol=t.number("gtol", d.gtol, positive=True),
        max_iter=t.integer("max_iter", d.max_iter, low=1),
        switches_per_segment=t.integer("switches_per_segment", d.switches_per_segment, low=0),
        min_dwell=t.number("min_dwell", d.min_dwell, nonnegative=True),
        insert_threshold=t.number("insert_threshold", d.insert_threshold, nonnegative=True),
        epsilon=t.number("epsilon", d.epsilon, nonnegative=True),
        max_rounds=t.integer("max_rounds", d.max_rounds, low=1),
        max_modes=t.integer("max_modes", d.max_modes, low=1),
        min_segment=t.number("min_segment", d.min_segment, nonnegative=True),
        inner_max_iter=t.integer("inner_max_iter", d.inner_max_iter, low=1),
    )
    t.done()
    return spec


def _sensor(t: TableReader) -> SensorSpec:
    d = SensorSpec()
    spec = SensorSpec(
        marking_width=t.number("marking_width", d.marking_width, positive=True),
        debounce=t.number("debounce", d.debounce, nonnegative=True),
        miss_probability=t.number(
            "miss_probability", d.miss_probability, nonnegative=True, high=1.0
        ),
        false_rate=t.number("false_rate", d.false_rate, nonnegative=True),
        labelled=t.boolean("labelled", d.labelled),
        sigma=t.number("sigma", d.sigma, positive=True),
    )
    t.done()
    return spec


def _estimator(t: TableReader) -> EstimatorSpec:
    d = EstimatorSpec()
    conditions = t.strings("conditions", list(d.conditions), min_length=1)
    for i, name in enumerate(conditions):
        if name not in ESTIMATORS:
            raise InputError(
                t.source,
                f"{t.field('conditions')}[{i}]",
                f"unknown estimator {name!r} (known: {', '.join(ESTIMATORS)})",
            )
    if len(set(conditions)) != len(conditions):
        raise t.error("conditions", "each estimator may appear once")
    spec = EstimatorSpec(
        wheel_sigma=t.number("wheel_sigma", d.wheel_sigma, nonnegative=True, high=1.0),
        gate=t.number("gate", d.gate, positive=True),
        lost_threshold=t.number("lost_threshold", d.lost_threshold, positive=True),
        conditions=conditions,
        calibrating_wheel_sigma=t.number(
            "calibrating_wheel_sigma", d.calibrating_wheel_sigma, nonnegative=True, high=1.0
        ),
        wheel_scale_sigma=t.number(
            "wheel_scale_sigma", d.wheel_scale_sigma, positive=True, high=0.5
        ),
        axle_scale_sigma=t.number("axle_scale_sigma", d.axle_scale_sigma, positive=True, high=0.5),
    )
    t.done()
    return spec


def find_scenario(name_or_file: str, scenario_dir: Path) -> Path:
    """Resolve a scenario name (``scenarios/NAME.toml``) or a path to a file."""
    return find_toml(name_or_file, scenario_dir, "scenario")


def list_scenarios(scenario_dir: Path) -> list[Path]:
    """The scenario files of a directory, sorted by name."""
    return sorted(scenario_dir.glob("*.toml"))
