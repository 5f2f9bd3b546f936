"""Sweep files: a base scenario plus a grid or a list of overrides of its fields.

A sweep file is TOML (see the README's "Sweeps" section for every field)::

    name = "fig6-noise"
    base = "fig6"                 # a scenario name, or a path relative to this file
    seeds = 100                   # = simulation.seeds of every point (default: the base's)
    seed = 6                      # = simulation.seed (default: the base's)
    chunk = 25                    # seeds per chunk of work
    conditions = ["odometry-only", "beam-updates", "self-calibrating"]
                                  # = estimator.conditions (default: the base's)

    [set]                         # overrides applied to every point
    "sensor.miss_probability" = 0.0

    [[axes]]                      # grid: every combination of the axes' values
    name = "noise_level"          # column of the tables, x axis of the plots
    values = [0.0, 1.0, 2.0]
    [axes.set]                    # one value per axis value, for each dotted path
    "noise.wheel_speed_sigma" = [0.0, 0.0289, 0.0578]

``[[axes]]`` may instead give ``path`` (the axis is then that one field) and ``values``.
``[[points]]`` (each with a ``label`` and a ``set`` table) lists points explicitly instead of a
grid. A dotted path names a scenario field: ``SECTION.FIELD`` for the tables (``noise``,
``sensor``, ``estimator``, ``robot``, ``control``, ``trajectory``, ``simulation``,
``optimize``, ``schedule``, ``initial``) or ``landmarks`` / ``beams`` / ``description``. A
``beams`` value is an array of beam tables, or an array of names picked from the base's beams
and the sweep's ``[[extra_beams]]``.

Every point is built into a :class:`~pipeline.specs.Scenario` and validated before
anything runs; a bad override is an :class:`InputError` naming the sweep file and the field.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..jsonable import jsonable
from ..robots.registry import ROBOTS
from ..specs import (
    ControlSpec,
    EstimatorSpec,
    NoiseSpec,
    OptimizeSpec,
    RobotSpec,
    Scenario,
    SensorSpec,
    SimulationSpec,
    TrajectorySpec,
)
from .reader import TableReader, find_toml, read_toml
from .scenario import find_scenario, parse_scenario

#: Sections whose fields a dotted path may name, with the dataclass listing the fields.
SECTIONS: dict[str, tuple[str, ...]] = {
    "robot": tuple(f.name for f in dataclasses.fields(RobotSpec)),
    "control": tuple(f.name for f in dataclasses.fields(ControlSpec)),
    "trajectory": tuple(f.name for f in dataclasses.fields(TrajectorySpec)),
    "noise": tuple(f.name for f in dataclasses.fields(NoiseSpec)),
    "sensor": tuple(f.name for f in dataclasses.fields(SensorSpec)),
    "estimator": tuple(f.name for f in dataclasses.fields(EstimatorSpec)),
    "simulation": tuple(f.name for f in dataclasses.fields(SimulationSpec)),
    "optimize": tuple(f.name for f in dataclasses.fields(OptimizeSpec)),
    "schedule": ("sequence", "times", "dwell"),
    "initial": ("x", "y", "theta", "v", "omega"),
}
TOP_LEVEL = ("landmarks", "beams", "description")
SCALAR_TYPES = (bool, int, float, str)
MAX_POINTS = 10_000
DEFAULT_CHUNK = 50


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep.

    Attributes
    ----------
    index
        Position in the sweep (0-based), the ``point`` column of the tables.
    label
        A short human-readable name (``noise_level=0.5``).
    values
        Axis name → value at this point (numbers, strings or booleans), table columns.
    overrides
        Dotted path → value applied to the base scenario (the fixed ``[set]`` included).
    scenario
        The validated scenario of this point.
    """

    index: int
    label: str
    values: dict[str, Any]
    overrides: dict[str, Any]
    scenario: Scenario


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: its base scenario, its axes and every point."""

    name: str
    description: str
    source: str
    base: Scenario
    base_path: Path
    axes: tuple[str, ...]
    mode: str  # "grid" or "list"
    chunk: int
    points: tuple[SweepPoint, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (the sweep stage's parameters use it)."""
        return {
            "name": self.name,
            "description": self.description,
            "base": self.base.name,
            "axes": list(self.axes),
            "mode": self.mode,
            "points": [
                {"index": p.index, "label": p.label, "values": p.values, "overrides": p.overrides}
                for p in self.points
            ],
        }


def valid_path(path: str) -> bool:
    """Whether ``path`` names a scenario field a sweep may override."""
    if path in TOP_LEVEL:
        return True
    section, _, name = path.partition(".")
    return section in SECTIONS and name in SECTIONS[section]


def _path_error(source: str, field: str, path: str) -> InputError:
    section, _, name = path.partition(".")
    if section in SECTIONS and name:
        hint = f"{section} has {', '.join(SECTIONS[section])}"
    else:
        hint = (
            f"use SECTION.FIELD with SECTION one of {', '.join(SECTIONS)}, "
            f"or {', '.join(TOP_LEVEL)}"
        )
    return InputError(source, field, f"unknown scenario field {path!r} ({hint})")


def load_sweep(path: str | Path, scenario_dir: Path) -> Sweep:
    """Read and validate a sweep file and every one of its points.

    Raises
    ------
    InputError
        For an unreadable file, bad TOML, an unknown field or path, or a point whose scenario is
        invalid (named by the sweep file, the sweep field and the scenario field).
    """
    p = Path(path)
    return parse_sweep(read_toml(p), str(path), p.parent, scenario_dir, default_name=p.stem)


def _resolve_base(top: TableReader, here: Path, scenario_dir: Path) -> Path:
    base = top.string("base")
    local = here / base
    if base.endswith(".toml") and local.is_file():
        return local
    try:
        return find_scenario(base, scenario_dir)
    except InputError as exc:
        raise top.error("base", f"{exc.message} ({base!r})") from None


def _read_base(source: str, path: Path) -> dict[str, Any]:
    try:
        return read_toml(path)
    except InputError as exc:
        raise InputError(source, "base", f"cannot read {path}: {exc.message}") from None


def parse_sweep(
    data: Any,
    source: str,
    here: Path,
    scenario_dir: Path,
    default_name: str = "sweep",
) -> Sweep:
    """Validate a parsed sweep document; ``here`` is the directory relative paths start from."""
    top = TableReader(data, source)
    name = top.string("name", default_name)
    if not name or not all(ch.isalnum() or ch in "-_." for ch in name):
        raise top.error("name", "use letters, digits, '-', '_' or '.' only")
    description = top.string("description", "")
    base_path = _resolve_base(top, here, scenario_dir)
    base_data = _read_base(source, base_path)
    base = parse_scenario(base_data, str(base_path), default_name=base_path.stem)
    if not ROBOTS[base.robot.model].sweepable:
        raise top.error("base", f"{base.name} is not an e-puck scenario (robot.model = 'epuck')")
    chunk = top.integer("chunk", DEFAULT_CHUNK, low=1)
    fixed: dict[str, Any] = {}
    if top.has("seeds"):
        fixed["simulation.seeds"] = top.integer("seeds", low=1)
    if top.has("seed"):
        fixed["simulation.seed"] = top.integer("seed", low=0)
    if top.has("conditions"):  # the estimators every point runs (validated with the points)
        fixed["estimator.conditions"] = list(top.strings("conditions", min_length=1))
    pool = _beam_pool(top, base_data)
    fixed_fields = {
        "simulation.seeds": top.field("seeds"),
        "simulation.seed": top.field("seed"),
        "estimator.conditions": top.field("conditions"),
    }
    for path, value, field in _paths(top.table("set")):
        fixed[path] = value
        fixed_fields[path] = field
    if top.has("axes") and top.has("points"):
        raise top.error("points", "give either [[axes]] (a grid) or [[points]] (a list), not both")
    if top.has("points"):
        mode = "list"
        specs = _list_points(top)
    else:
        mode = "grid"
        specs = _grid_points(top)
    top.done()
    axes = tuple(dict.fromkeys(k for _, values, _, _ in specs for k in values))
    points = []
    for index, (label, values, overrides, fields) in enumerate(specs):
        merged = {**fixed, **overrides}
        fields = {**{k: fixed_fields[k] for k in fixed}, **fields}
        scenario = _point_scenario(source, base_data, base_path, merged, fields, pool)
        points.append(SweepPoint(index, label, values, jsonable(merged), scenario))
    return Sweep(name, description, source, base, base_path, axes, mode, chunk, tuple(points))


def _paths(reader: TableReader) -> list[tuple[str, Any, str]]:
    """(dotted path, value, field name) of an override table; ``noise.x = 1`` written as a
    nested table (TOML's dotted keys) is accepted like the quoted ``"noise.x" = 1``."""
    out: list[tuple[str, Any, str]] = []
    for key, value in reader.data.items():
        reader.used.add(key)
        if key in SECTIONS and isinstance(value, dict):
            for sub, v in value.items():
                out.append((f"{key}.{sub}", v, f"{reader.field(key)}.{sub}"))
        else:
            out.append((key, value, reader.field(key)))
    for path, _, field in out:
        if not valid_path(path):
            raise _path_error(reader.source, field, path)
    return out


Spec = tuple[str, dict[str, Any], dict[str, Any], dict[str, str]]


def _scalar(reader: TableReader, key: str, value: Any) -> Any:
    if not isinstance(value, SCALAR_TYPES):
        raise reader.error(key, "axis values must be numbers, strings or booleans")
    return value


def _grid_points(top: TableReader) -> list[Spec]:
    axes = []
    names: set[str] = set()
    for ax in top.tables("axes", []):
        raw_values = ax.raw("values")
        if not isinstance(raw_values, list) or not raw_values:
            raise ax.error("values", "expected a non-empty array")
        values = [_scalar(ax, f"values[{j}]", v) for j, v in enumerate(raw_values)]
        if ax.has("path"):
            path = ax.string("path")
            if not valid_path(path):
                raise _path_error(ax.source, ax.field("path"), path)
            if ax.has("set"):
                raise ax.error("set", "give either path or set, not both")
            axis_name = ax.string("name", path)
            sets = {path: (values, ax.field("values"))}
        else:
            axis_name = ax.string("name")
            st = ax.table("set", required=True)
            if not st.data:
                raise st.error("<table>", "needs at least one dotted path")
            sets = {}
            for path, per, field in _paths(st):
                if not isinstance(per, list) or len(per) != len(values):
                    raise InputError(
                        ax.source,
                        field,
                        f"expected {len(values)} values, one per axis value",
                    )
                sets[path] = (per, field)
        if not axis_name or axis_name in names:
            raise ax.error("name", f"axis names must be unique and non-empty, got {axis_name!r}")
        names.add(axis_name)
        ax.done()
        axes.append((axis_name, values, sets))
    if not axes:
        return [("base", {}, {}, {})]
    total = 1
    for _, values, _ in axes:
        total *= len(values)
    if total > MAX_POINTS:
        raise top.error("axes", f"{total} points: at most {MAX_POINTS} per sweep")
    out: list[Spec] = []
    for combo in itertools.product(*[range(len(v)) for _, v, _ in axes]):
        values_at: dict[str, Any] = {}
        overrides: dict[str, Any] = {}
        fields: dict[str, str] = {}
        for (axis_name, values, sets), j in zip(axes, combo, strict=True):
            values_at[axis_name] = values[j]
            for path, (per, field) in sets.items():
                if path in overrides:
                    raise top.error("axes", f"two axes set {path!r}")
                overrides[path] = per[j]
                fields[path] = f"{field}[{j}]"
        label = ", ".join(f"{k}={v}" for k, v in values_at.items())
        out.append((label, values_at, overrides, fields))
    return out


def _list_points(top: TableReader) -> list[Spec]:
    out: list[Spec] = []
    labels: set[str] = set()
    entries = top.tables("points")
    if not entries:
        raise top.error("points", "expected at least one point")
    if len(entries) > MAX_POINTS:
        raise top.error("points", f"{len(entries)} points: at most {MAX_POINTS} per sweep")
    for i, pt in enumerate(entries):
        label = pt.string("label", f"point {i}")
        if label in labels:
            raise pt.error("label", f"duplicate label {label!r}")
        labels.add(label)
        st = pt.table("set")
        overrides: dict[str, Any] = {}
        fields: dict[str, str] = {}
        for path, value, field in _paths(st):
            overrides[path] = value
            fields[path] = field
        pt.done()
        out.append((label, {"point_label": label}, overrides, fields))
    return out


def _beam_pool(top: TableReader, base_data: dict[str, Any]) -> dict[str, Any]:
    """Beam tables by name: the base's beams, then the sweep's ``[[extra_beams]]``."""
    pool: dict[str, Any] = {}
    base_beams = base_data.get("beams", [])
    if isinstance(base_beams, list):
        for b in base_beams:
            if isinstance(b, dict) and isinstance(b.get("name"), str):
                pool[b["name"]] = b
    for i, t in enumerate(top.tables("extra_beams", [])):
        beam_name = t.data.get("name")
        if not isinstance(beam_name, str) or not beam_name:
            raise InputError(t.source, f"extra_beams[{i}].name", "expected a non-empty string")
        if beam_name in pool:
            raise InputError(t.source, f"extra_beams[{i}].name", f"duplicate name {beam_name!r}")
        pool[beam_name] = t.data
    return pool


def apply_override(data: dict[str, Any], path: str, value: Any, pool: dict[str, Any]) -> None:
    """Set ``path`` in a raw scenario document (in place); beam names pick from ``pool``.

    Raises
    ------
    KeyError
        For a beam name not in ``pool`` (the caller names the field).
    """
    if path == "beams" and isinstance(value, list) and all(isinstance(v, str) for v in value):
        value = [copy.deepcopy(pool[v]) for v in value]
    if path in TOP_LEVEL:
        data[path] = copy.deepcopy(value)
        return
    section, _, name = path.partition(".")
    table = data.get(section)
    if not isinstance(table, dict):
        table = {}
        data[section] = table
    table[name] = copy.deepcopy(value)


def _point_scenario(
    source: str,
    base_data: dict[str, Any],
    base_path: Path,
    overrides: dict[str, Any],
    fields: dict[str, str],
    pool: dict[str, Any],
) -> Scenario:
    data = copy.deepcopy(base_data)
    for path, value in overrides.items():
        try:
            apply_override(data, path, value, pool)
        except KeyError as exc:
            known = ", ".join(pool) or "none"
            raise InputError(
                source, fields[path], f"unknown beam {exc.args[0]!r} (known: {known})"
            ) from None
    try:
        return parse_scenario(data, str(base_path), default_name=base_path.stem)
    except InputError as exc:
        culprit = next(
            (fields[p] for p in overrides if exc.field == p or exc.field.startswith(p + "[")),
            None,
        )
        if culprit is None:
            culprit = next(
                (fields[p] for p in overrides if exc.field.startswith(p.split(".")[0])), "<point>"
            )
        raise InputError(source, culprit, f"scenario field {exc.field}: {exc.message}") from None


#: Where sweep files live, inside the scenario directory.
SWEEP_DIR = "sweeps"


def find_sweep(name_or_file: str, scenario_dir: Path) -> Path:
    """A sweep file given by path, or by name in ``SCENARIOS/sweeps/``."""
    return find_toml(name_or_file, scenario_dir / SWEEP_DIR, "sweep")


def list_sweeps(scenario_dir: Path) -> list[Path]:
    """The shipped sweep files, sorted by name."""
    return sorted((scenario_dir / SWEEP_DIR).glob("*.toml"))
