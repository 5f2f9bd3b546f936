"""The domain model: a scenario and its parts, as frozen, validated objects.

:func:`pipeline.io.scenario.load_scenario` builds a :class:`Scenario` from a TOML file; the core
(control, switching, estimation, sim, sweeps) takes it from here and never parses anything.
Units everywhere: metres, seconds, radians. The README documents every field.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from .estimation.registry import DEFAULT_CONDITIONS
from .geometry import Beam
from .jsonable import jsonable
from .robots.epuck import EpuckParams
from .switching.defaults import GTOL, SCENARIO_MAX_ITER, SCENARIO_MAX_MODES, SCENARIO_STEPS
from .switching.heuristic import HeuristicOptions

TRAJECTORY_KINDS: tuple[str, ...] = ("primitives", "line", "circle", "lemniscate", "polyline")


@dataclass(frozen=True)
class Landmark:
    """A named landmark at ``(x, y)`` (m, world frame)."""

    name: str
    x: float
    y: float


#: The e-puck's nominal geometry and limits, the defaults of :class:`RobotSpec`.
_EPUCK = EpuckParams()


@dataclass(frozen=True)
class RobotSpec:
    """The robot model and its parameters.

    ``unicycle`` is eq. (1). The ``epuck`` fields (sec. V) default to the nominal values of
    :class:`pipeline.robots.epuck.EpuckParams`, from the e-puck's public simulator models and
    documentation (sources there): wheel radius 20.5 mm and axle 53 mm (ARGoS, GCtronic), 1000
    encoder steps per revolution and at most 1000 steps/s (e-puck documentation), ground sensors
    30 mm ahead of the axle at −9, 0, +9 mm (ARGoS/Webots).
    """

    model: str = "unicycle"
    wheel_radius: float = _EPUCK.wheel_radius
    axle_length: float = _EPUCK.axle_length
    steps_per_revolution: int = _EPUCK.steps_per_revolution
    max_steps_per_second: float = _EPUCK.max_steps_per_second
    sensor_forward: float = _EPUCK.sensor_forward
    sensor_lateral: tuple[float, ...] = _EPUCK.sensor_lateral


@dataclass(frozen=True)
class ControlSpec:
    """Chase-primitive parameters: LQR weight diagonals (eq. 12) and the exponent k of eq. (17)."""

    q: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    r: tuple[float, float] = (1.0, 1.0)
    cos_power: float = 0.0
    fade: float = 1e-3


@dataclass(frozen=True)
class TrajectorySpec:
    """The desired trajectory ``x_d``.

    ``kind`` selects which fields matter: ``primitives`` (``sequence`` of landmark names and the
    interior switching ``times``, s); ``line`` (``start``, ``heading``, ``speed``); ``circle``
    (``center``, ``radius``, ``speed``, ``start_angle``, ``direction``); ``lemniscate``
    (``center``, ``half_width``, ``period``); ``polyline`` (``points``, ``speed``, ``closed``).
    """

    kind: str
    sequence: tuple[str, ...] = ()
    times: tuple[float, ...] = ()
    start: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    speed: float = 0.0
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0
    start_angle: float = 0.0
    direction: int = 1
    half_width: float = 0.0
    period: float = 0.0
    points: tuple[tuple[float, float], ...] = ()
    closed: bool = False


@dataclass(frozen=True)
class ScheduleSpec:
    """An explicit switching schedule: landmark names and the interior switching times (s)."""

    sequence: tuple[str, ...]
    times: tuple[float, ...]


@dataclass(frozen=True)
class NoiseSpec:
    """Noise of the true motion (sec. V; the noiseless unicycle ignores it).

    Attributes
    ----------
    wheel_speed_sigma
        The random wheel error, held in the form the cited simulator model gives it: the
        standard deviation (dimensionless) of a multiplicative per-wheel speed error drawn afresh
        every :data:`NOISE_CONVERSION_STEP` at :data:`NOISE_CONVERSION_SPEED`. The simulator uses
        its variance per distance, :attr:`wheel_variance_per_metre`; it does *not* follow
        ``simulation.dt``. (A scenario file may give either form; sweeps set this one.)
    left_wheel_scale, right_wheel_scale, axle_scale
        Systematic ratios of the true to the nominal left/right wheel radius and axle length
        (the one cited robot; the population's mean when ``population`` is on).
    population
        Whether each seed is its own robot, its three ratios drawn (from a random stream of
        their own) as ``scale + spread · ε``, ε standard normal clipped to ±3.
    wheel_scale_spread, axle_scale_spread
        The population's standard deviations of each wheel ratio (independent) and of the axle
        ratio (ratios, dimensionless).
    initial_position_sigma, initial_heading_sigma
        Standard deviations of the initial estimate error (m, rad).
    """

    wheel_speed_sigma: float = 0.0
    left_wheel_scale: float = 1.0
    right_wheel_scale: float = 1.0
    axle_scale: float = 1.0
    population: bool = False
    wheel_scale_spread: float = 0.0
    axle_scale_spread: float = 0.0
    initial_position_sigma: float = 0.0
    initial_heading_sigma: float = 0.0

    @property
    def wheel_variance_per_metre(self) -> float:
        """The random wheel error the simulator uses (m² per metre): each wheel's travel is off
        by a zero-mean normal error whose variance grows by this much per metre it travels,
        whatever the step length (:func:`wheel_variance` of :attr:`wheel_speed_sigma`)."""
        return wheel_variance(self.wheel_speed_sigma)


@dataclass(frozen=True)
class SensorSpec:
    """Ground sensors and floor markings (sec. V).

    ``marking_width`` (m): the markings' width (19 mm: common electrical tape); ``debounce`` (s):
    least time between two detections of one marking; ``miss_probability``: chance that an entry
    is not reported; ``false_rate`` (1/s): false detections per second; ``labelled``: whether
    the robot knows which marking it saw (the paper's assumption) or must associate it;
    ``sigma`` (m): standard deviation of the entry point across the marking's edge (footprint and
    threshold of an IR ground sensor, a few mm).
    """

    marking_width: float = 0.019
    debounce: float = 0.3
    miss_probability: float = 0.0
    false_rate: float = 0.0
    labelled: bool = True
    sigma: float = 0.003


@dataclass(frozen=True)
class EstimatorSpec:
    """The estimators that run and their own model (kept apart from the world's noise).

    ``conditions``: the estimators to run, by name (:mod:`pipeline.estimation.registry`;
    default: every registered one, ``odometry-only``, ``beam-updates``, ``self-calibrating``);
    ``wheel_sigma``: the per-wheel multiplicative speed noise the pose-only filters assume (they
    cannot know the systematic errors and cover them with a larger random term);
    ``calibrating_wheel_sigma``: the same for the self-calibrating filter, which estimates the
    systematic errors and assumes the cited random error only (0.0289, ±5 % uniform);
    ``wheel_scale_sigma``, ``axle_scale_sigma``: that filter's prior standard deviations of
    the wheel and axle ratios about 1, from the cited calibration's spread (wheel diameters
    41.6 / 40.4 mm against 41 mm: 0.0146; an effective axle 3 mm wider than 53 mm: 0.0566);
    ``gate``: χ² (1 dof) gate for associating anonymous detections (6.63: 99 %);
    ``lost_threshold`` (m): estimate error above which a run counts as lost. Both wheel sigmas
    are turned into variances per distance like the noise's (:func:`wheel_variance`).
    """

    wheel_sigma: float = 0.05
    gate: float = 6.63
    lost_threshold: float = 0.05
    conditions: tuple[str, ...] = DEFAULT_CONDITIONS
    calibrating_wheel_sigma: float = 0.0289
    wheel_scale_sigma: float = 0.0146
    axle_scale_sigma: float = 0.0566


@dataclass(frozen=True)
class SimulationSpec:
    """Time step ``dt`` (s), ``duration`` (s), number of ``seeds`` and the root ``seed``."""

    dt: float
    duration: float
    seeds: int = 1
    seed: int = 0


OPTIMIZE_METHODS: tuple[str, ...] = ("given", "times", "heuristic")

#: The heuristic's library defaults, which scenarios share (all but ``max_modes`` and ``steps``).
_HEURISTIC = HeuristicOptions()


@dataclass(frozen=True)
class OptimizeSpec:
    """How the optimize stage builds the schedule (sec. IV).

    ``method``: ``given`` evaluates the scenario's ``[schedule]`` as written; ``times`` optimizes
    its switching times (trust-region Newton, sec. IV-B); ``heuristic`` builds the mode sequence
    too (sec. IV-C). Default: ``times`` when a ``[schedule]`` is given, else ``heuristic``.
    ``weight``: W (diagonal over x, y, θ, v, ω) of the cost (eq. 16, squared). ``window``: the
    heuristic's window (s; 0: the whole horizon at once). The rest are the optimizer's
    (``steps``, ``gtol``, ``max_iter`` of ``times``) and the heuristic's parameters
    (:class:`pipeline.switching.heuristic.HeuristicOptions`). Their defaults are the heuristic's,
    except ``steps``, ``max_iter`` and ``max_modes``, whose scenario defaults differ from a
    library call's (:mod:`pipeline.switching.defaults` says why). ``bound``: compute the
    relaxed lower bound on J (:mod:`pipeline.switching.relaxed`) on a mesh of ``bound_step``
    seconds, refined until the optimum changes by less than ``bound_rtol`` (relative);
    ``rounding``: with ``heuristic``, also build a schedule by sum-up rounding the relaxed
    weights on a ``rounding_step`` grid (:mod:`pipeline.switching.rounding`) and keep the
    better of the two (off by default: the committed reference schedules are the
    heuristic's).
    """

    weight: tuple[float, float, float, float, float] = (1.0, 1.0, 0.0, 0.0, 0.0)
    method: str = ""
    steps: int = SCENARIO_STEPS
    window: float = 0.0
    gtol: float = GTOL
    max_iter: int = SCENARIO_MAX_ITER
    switches_per_segment: int = _HEURISTIC.switches_per_segment
    min_dwell: float = _HEURISTIC.min_dwell
    insert_threshold: float = _HEURISTIC.insert_threshold
    epsilon: float = _HEURISTIC.epsilon
    max_rounds: int = _HEURISTIC.max_rounds
    max_modes: int = SCENARIO_MAX_MODES
    min_segment: float = _HEURISTIC.min_segment
    inner_max_iter: int = _HEURISTIC.inner_max_iter
    bound: bool = True
    bound_step: float = 0.5
    bound_rtol: float = 1e-3
    rounding: bool = False
    rounding_step: float = 0.5


@dataclass(frozen=True)
class Scenario:
    """A fully validated scenario."""

    name: str
    description: str
    figure: str
    landmarks: tuple[Landmark, ...]
    beams: tuple[Beam, ...]
    robot: RobotSpec
    control: ControlSpec
    trajectory: TrajectorySpec
    initial: tuple[float, float, float, float, float] | None
    noise: NoiseSpec
    simulation: SimulationSpec
    schedule: ScheduleSpec | None
    optimize: OptimizeSpec = field(default_factory=OptimizeSpec)
    sensor: SensorSpec = field(default_factory=SensorSpec)
    estimator: EstimatorSpec = field(default_factory=EstimatorSpec)

    def landmark_index(self, name: str) -> int:
        """Index of the landmark called ``name``."""
        for i, lm in enumerate(self.landmarks):
            if lm.name == name:
                return i
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary of every resolved field (the build stage's parameters)."""
        out: dict[str, Any] = jsonable(dataclasses.asdict(self))
        return out


#: The step (s) and wheel speed (m/s) at which a per-step speed noise model is turned into a
#: variance per distance: the Webots e-puck controller step, and the pace of fig6's x_d (the
#: wheels' mean speed is 0.050 m/s on fig6 and 0.036 m/s on fig7 under their schedules).
NOISE_CONVERSION_STEP = 0.032
NOISE_CONVERSION_SPEED = 0.05


def wheel_variance(speed_sigma: float) -> float:
    """Variance per metre travelled (m² per m) of a per-step multiplicative speed noise.

    A wheel at speed v whose speed is off by a factor ``1 + σε`` drawn afresh every step Δt
    travels ``d = vΔt`` per step with error variance ``σ²d²``; over a distance D (D/d steps) the
    variance is ``σ² d D``. So the model means ``q = σ² v Δt`` per metre, which depends on the
    step; it is taken at :data:`NOISE_CONVERSION_STEP` and :data:`NOISE_CONVERSION_SPEED`.
    """
    return speed_sigma * speed_sigma * NOISE_CONVERSION_SPEED * NOISE_CONVERSION_STEP


#: e-puck defaults, with sources: ±5 % uniform per-wheel speed noise (a common simulator model,
#: σ = 0.05/√3 = 0.0289 per 32 ms step), as a variance per distance: 0.0289² × 0.05 m/s ×
#: 0.032 s = 1.34·10⁻⁶ m² per m (1.2 mm per wheel after a metre); wheel diameters 41.6 / 40.4 mm
#: against 41 mm nominal and an effective axle 3 mm wider than 53 mm (a published odometry
#: calibration of an e-puck); for a population, spreads equal to that robot's deviations from
#: nominal (1.46 % per wheel, 5.66 % for the axle: our assumption, the one calibrated robot
#: being all we know of how far e-pucks are from nominal); 5 mm / 3° initial placement error
#: (our assumption for a robot placed by hand).
EPUCK_NOISE = NoiseSpec(
    wheel_speed_sigma=0.0289,
    left_wheel_scale=1.0146,
    right_wheel_scale=0.9854,
    axle_scale=1.0566,
    population=False,
    wheel_scale_spread=0.0146,
    axle_scale_spread=0.0566,
    initial_position_sigma=0.005,
    initial_heading_sigma=0.05,
)
