"""The motion of a scenario file: ``[simulation]``, ``[trajectory]`` (the desired trajectory
x_d), ``[schedule]`` and ``[initial]``. Units: metres, seconds, radians.
"""

from __future__ import annotations

import itertools
import math

from ..errors import InputError
from ..fields import FieldDoc
from ..specs import TRAJECTORY_KINDS, ScheduleSpec, SimulationSpec, TrajectorySpec
from .reader import TableReader

#: The keys of the ``[initial]`` table: the initial state (x, y, θ, v, ω).
INITIAL_FIELDS: tuple[FieldDoc, ...] = (
    FieldDoc("x", "number", "m", "required", "initial x (without the table: x_d(0))"),
    FieldDoc("y", "number", "m", "required", "initial y"),
    FieldDoc("theta", "number", "rad", "0", "initial heading, counter-clockwise from x"),
    FieldDoc("v", "number", "m/s", "0", "initial speed"),
    FieldDoc("omega", "number", "rad/s", "0", "initial turn rate"),
)

#: The ``[schedule]`` key that is no field of :class:`~pipeline.specs.ScheduleSpec`.
SCHEDULE_DWELL = FieldDoc(
    "dwell",
    "number",
    "s",
    "",
    "instead of `times`: the sequence repeated, switching every `dwell` seconds to the end",
)


def read_simulation(t: TableReader) -> SimulationSpec:
    """``[simulation]``: step ``dt`` and ``duration`` (s), ``seeds`` and the first ``seed``."""
    dt = t.number("dt", positive=True)
    duration = t.number("duration", positive=True)
    if dt >= duration:
        raise t.error("dt", f"must be smaller than duration ({duration:g} s)")
    if duration / dt > 5e6:
        raise t.error("dt", "more than 5,000,000 steps: use a larger dt")
    spec = SimulationSpec(dt, duration, t.integer("seeds", 1, low=1), t.integer("seed", 0, low=0))
    return t.finish(spec)


def _sequence(t: TableReader, names: set[str]) -> tuple[str, ...]:
    seq = t.strings("sequence", min_length=1)
    for i, s in enumerate(seq):
        if s not in names:
            raise InputError(t.source, f"{t.field('sequence')}[{i}]", f"undefined landmark {s!r}")
    return seq


def read_trajectory(t: TableReader, names: set[str], sim: SimulationSpec) -> TrajectorySpec:
    """``[trajectory]``: the desired trajectory x_d of one ``kind`` (``names``: the landmarks)."""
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
    return t.finish(spec)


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


def read_initial(top: TableReader) -> tuple[float, float, float, float, float] | None:
    """``[initial]``: the initial state ``(x, y, θ, v, ω)`` (m, rad, m/s, rad/s), or ``None``."""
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


def read_schedule(t: TableReader, names: set[str], sim: SimulationSpec) -> ScheduleSpec:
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
