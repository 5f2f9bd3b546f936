"""The settings of a scenario file: ``[robot]``, ``[control]``, ``[noise]``, ``[optimize]``,
``[sensor]``, ``[estimator]`` and ``[goals]``, each with the defaults of its
:mod:`pipeline.specs` class (the noise defaults are the robot model's,
:data:`pipeline.robots.registry.ROBOTS`).
"""

from __future__ import annotations

import math

from ..errors import InputError
from ..estimation.registry import ESTIMATORS
from ..fields import FieldDoc
from ..robots.drive import RobotSpec
from ..robots.noise import ROBOT_SOURCES, NoiseSpec, wheel_variance
from ..robots.registry import ROBOTS
from ..specs import (
    OPTIMIZE_METHODS,
    ControlSpec,
    EstimatorSpec,
    GoalsSpec,
    OptimizeSpec,
    SensorSpec,
    SimulationSpec,
)
from .reader import TableReader

#: The ``[noise]`` key that is the other form of ``wheel_speed_sigma``.
NOISE_VARIANCE = FieldDoc(
    "wheel_variance_per_metre",
    "number",
    "m²/m",
    "from `wheel_speed_sigma`",
    "instead of `wheel_speed_sigma`: the variance per metre each wheel travels, at most 0.01",
)


def read_robot(t: TableReader) -> RobotSpec:
    """``[robot]``: the ``model`` (a key of ``ROBOTS``), then the rest of the table as that
    model reads it (:meth:`~pipeline.robots.registry.RobotModel.read_table`: for the
    differential-drive models the geometry, m, and limits, defaulting to the model's own)."""
    model = t.string("model", RobotSpec().model, choices=tuple(ROBOTS))
    return ROBOTS[model].read_table(t)


def read_control(t: TableReader) -> ControlSpec:
    """``[control]``: the LQR weight diagonals ``q``, ``r`` (eq. 12) and ``cos_power`` (eq. 17)."""
    d = ControlSpec()
    q = t.numbers("q", list(d.q), length=4, positive=True)
    r = t.numbers("r", list(d.r), length=2, positive=True)
    spec = ControlSpec(
        q=(q[0], q[1], q[2], q[3]),
        r=(r[0], r[1]),
        cos_power=t.number("cos_power", d.cos_power, low=0.0, high=16.0),
        fade=t.number("fade", d.fade, positive=True),
    )
    return t.finish(spec)


def read_noise(t: TableReader, model: str) -> NoiseSpec:
    """The noise table; its defaults are the robot model's (``ROBOTS[model].default_noise``): an
    e-puck's are the cited values of :data:`~pipeline.robots.noise.EPUCK_NOISE` (the simulated
    Thymio's the same, an assumption), the unicycle's are zero (the noiseless robot of eq. 1).

    The random wheel error is given either as ``wheel_variance_per_metre`` (m² per metre) or as
    ``wheel_speed_sigma``, the cited per-step form that :func:`wheel_variance` converts; it is
    held as the latter. ``robots`` is one of :data:`~pipeline.robots.noise.ROBOT_SOURCES`; the older
    key ``population`` still says it (true: ``population``, false: ``cited``), but not beside
    ``robots``: a file (or a sweep's override on a base) giving both is an error, rather than
    one silently deciding.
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
    robots = t.string("robots", d.robots, choices=ROBOT_SOURCES)
    if t.has("population"):
        if t.has("robots"):
            raise t.error("population", "give robots or its older spelling population, not both")
        robots = "population" if t.boolean("population") else "cited"
    spec = NoiseSpec(
        wheel_speed_sigma=sigma,
        robots=robots,
        population=robots != "cited",
        initial_position_sigma=t.number(
            "initial_position_sigma", d.initial_position_sigma, nonnegative=True
        ),
        initial_heading_sigma=t.number(
            "initial_heading_sigma", d.initial_heading_sigma, nonnegative=True
        ),
        **scales,
        **spreads,
    )
    return t.finish(spec)


def read_optimize(t: TableReader, *, has_schedule: bool, sim: SimulationSpec) -> OptimizeSpec:
    """The optimizer's settings; ``method`` defaults to ``times`` with a schedule (or a
    ``primitives`` trajectory), else to ``heuristic``."""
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
        cut_radius=t.boolean("cut_radius", d.cut_radius),
        bound=t.boolean("bound", d.bound),
        bound_step=t.number("bound_step", d.bound_step, positive=True, high=sim.duration),
        bound_rtol=t.number("bound_rtol", d.bound_rtol, positive=True, high=1.0),
        rounding=t.boolean("rounding", d.rounding),
        rounding_step=t.number("rounding_step", d.rounding_step, positive=True, high=sim.duration),
    )
    if spec.rounding and spec.method == "heuristic" and not spec.bound:
        raise t.error("rounding", "needs bound = true (it rounds the relaxed optimum)")
    return t.finish(spec)


def read_sensor(t: TableReader) -> SensorSpec:
    """``[sensor]``: the marking width (m), debounce (s) and the detection error model."""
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
    return t.finish(spec)


def read_estimator(t: TableReader) -> EstimatorSpec:
    """``[estimator]``: the filters' noise, gate and the estimator ``conditions`` to run."""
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
        heading_variance=t.number(
            "heading_variance", d.heading_variance, nonnegative=True, high=1.0
        ),
        untuned_wheel_sigma=t.number(
            "untuned_wheel_sigma", d.untuned_wheel_sigma, nonnegative=True, high=1.0
        ),
    )
    return t.finish(spec)


def read_goals(t: TableReader) -> GoalsSpec:
    """``[goals]``: the largest estimate error that counts (m) and the least fraction of robots
    within it."""
    d = GoalsSpec()
    spec = GoalsSpec(
        within=t.number("within", d.within, positive=True),
        fraction=t.number("fraction", d.fraction, positive=True, high=1.0),
    )
    return t.finish(spec)
