"""The reference of every key of the input files, generated from where the readers take them.

Each table of a scenario, sweep or dataset file is documented by the dataclass its reader fills
(its fields declared with :func:`pipeline.fields.documented`: default, unit, meaning) and by the
:class:`~pipeline.fields.FieldDoc` rows the reader modules declare for keys that are no
dataclass field. :func:`reference` lists the tables of one kind of file, :func:`render` writes
them as Markdown tables (the documentation's reference pages are this output), and
:func:`documented_keys` gives the ``(table, key)`` pairs, which the tests hold against the keys
the readers actually ask for.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Iterable
from typing import Any, NamedTuple

from .. import specs
from ..fields import MEANING, SHOWN, UNIT, FieldDoc
from ..replay import dataset_spec as ds
from ..replay import estimator_spec as es
from ..robots.drive import RobotSpec
from ..robots.noise import NoiseSpec
from ..robots.registry import ROBOTS
from .scenario import SCENARIO_TOP_FIELDS
from .scenario_motion import INITIAL_FIELDS, SCHEDULE_DWELL
from .scenario_settings import NOISE_VARIANCE
from .scenario_world import BEAM_FIELDS
from .sweep_file import AXIS_FIELDS, POINT_FIELDS, SWEEP_FIELDS


class Table(NamedTuple):
    """One table of an input file: its dotted ``path`` (``""`` at the top, ``beams`` for
    ``[[beams]]``), its heading as TOML writes it, and its keys."""

    path: str
    heading: str
    rows: tuple[FieldDoc, ...]


_TYPES = {
    "str": "string",
    "float": "number",
    "int": "integer",
    "bool": "boolean",
    "tuple[float, ...]": "array of numbers",
    "tuple[str, ...]": "array of strings",
    "tuple[tuple[float, float], ...]": "array of points",
    "RecoveryConfig | None": "table",
    "MarkovConfig | None": "table",
}


def _type_name(annotation: Any) -> str:
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", "")
    if text in _TYPES:
        return _TYPES[text]
    fixed = re.fullmatch(r"tuple\[(float(?:, float)*)\]", text)
    if fixed:
        return f"{fixed.group(1).count('float')} numbers"
    return text


def format_value(value: Any) -> str:
    """A default as a TOML literal (Markdown code)."""
    return f"`{_toml(value)}`"


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:g}"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return str(value)


def dataclass_rows(
    cls: type,
    *,
    defaults: dict[str, Any] | None = None,
    skip: Iterable[str] = (),
) -> tuple[FieldDoc, ...]:
    """The rows of a spec dataclass's fields, from their metadata.

    ``defaults``: label → an instance whose values are the defaults shown (several labels when
    the defaults depend on a choice, such as the robot model's noise); without it, the fields'
    own defaults.
    """
    skipped = set(skip)
    rows = []
    for f in dataclasses.fields(cls):
        if f.name in skipped:
            continue
        if UNIT not in f.metadata:
            raise ValueError(f"{cls.__name__}.{f.name} has no unit and meaning")
        shown = str(f.metadata[SHOWN])
        if not shown:
            if defaults:
                values = {label: getattr(obj, f.name) for label, obj in defaults.items()}
                if len({repr(v) for v in values.values()}) == 1:
                    shown = format_value(next(iter(values.values())))
                else:
                    shown = "; ".join(f"{k} {format_value(v)}" for k, v in values.items())
            elif f.default is not dataclasses.MISSING:
                shown = format_value(f.default)
        rows.append(
            FieldDoc(
                f.name,
                _type_name(f.type),
                str(f.metadata[UNIT]),
                shown,
                str(f.metadata[MEANING]),
            )
        )
    return tuple(rows)


def _recovery_model_rows() -> tuple[FieldDoc, ...]:
    model = es.RECOVERY_PARTICLES
    rows = []
    for f in dataclasses.fields(model):
        unit, meaning = es.RECOVERY_MODEL_DOCS[f.name]
        value = getattr(model, f.name)
        rows.append(FieldDoc(f.name, _type_name(f.type), unit, format_value(value), meaning))
    return tuple(rows)


def robot_tables() -> tuple[Table, ...]:
    """``[robot]`` once per spec class of the robot models (:data:`ROBOTS`), each with its own
    defaults and sources: :class:`~pipeline.robots.drive.RobotSpec` as ``[robot]``, a model's
    own subclass as ``[robot]`` with ``model = "NAME"``."""
    out: dict[type, Table] = {}
    for name, robot in ROBOTS.items():
        if robot.spec not in out:
            heading = "[robot]" if robot.spec is RobotSpec else f'[robot] (model = "{name}")'
            out[robot.spec] = Table("robot", heading, dataclass_rows(robot.spec))
    return tuple(out.values())


def scenario_tables() -> tuple[Table, ...]:
    """The tables of a scenario file."""
    noise_defaults = {name: robot.default_noise for name, robot in ROBOTS.items()}
    return (
        Table("", "top level", SCENARIO_TOP_FIELDS),
        Table("landmarks", "[[landmarks]]", dataclass_rows(specs.Landmark)),
        Table("beams", "[[beams]]", BEAM_FIELDS),
        *robot_tables(),
        Table("control", "[control]", dataclass_rows(specs.ControlSpec)),
        Table("trajectory", "[trajectory]", dataclass_rows(specs.TrajectorySpec)),
        Table("initial", "[initial]", INITIAL_FIELDS),
        Table("schedule", "[schedule]", (*dataclass_rows(specs.ScheduleSpec), SCHEDULE_DWELL)),
        Table(
            "noise",
            "[noise]",
            (*dataclass_rows(NoiseSpec, defaults=noise_defaults), NOISE_VARIANCE),
        ),
        Table("sensor", "[sensor]", dataclass_rows(specs.SensorSpec)),
        Table("estimator", "[estimator]", dataclass_rows(specs.EstimatorSpec)),
        Table("goals", "[goals]", dataclass_rows(specs.GoalsSpec)),
        Table("optimize", "[optimize]", dataclass_rows(specs.OptimizeSpec)),
        Table("simulation", "[simulation]", dataclass_rows(specs.SimulationSpec)),
    )


def sweep_tables() -> tuple[Table, ...]:
    """The tables of a sweep file."""
    return (
        Table("", "top level", SWEEP_FIELDS),
        Table("axes", "[[axes]]", AXIS_FIELDS),
        Table("points", "[[points]]", POINT_FIELDS),
    )


def dataset_tables() -> tuple[Table, ...]:
    """The tables of a dataset file."""
    return (
        Table("", "top level", ds.DATASET_TOP_FIELDS),
        Table("log", "[log]", dataclass_rows(ds.LogSpec)),
        Table("map", "[map]", dataclass_rows(ds.MapSpec)),
        Table("robot", "[robot]", dataclass_rows(ds.RobotGeometry)),
        Table("sensor", "[sensor]", dataclass_rows(ds.DetectionSpec)),
        Table("calibration", "[calibration]", dataclass_rows(ds.CalibrationSpec)),
        Table("registration", "[registration]", dataclass_rows(ds.RegistrationSpec)),
        Table("evaluation", "[evaluation]", dataclass_rows(ds.EvaluationSpec)),
        Table("estimators", "[[estimators]]", dataclass_rows(es.EstimatorConfig)),
        Table("estimators.markov", "[estimators.markov]", dataclass_rows(es.MarkovConfig)),
        Table(
            "estimators.recovery",
            "[estimators.recovery]",
            (*dataclass_rows(es.RecoveryConfig, skip=("model",)), *_recovery_model_rows()),
        ),
    )


#: The kinds of input file and their tables.
REFERENCES: dict[str, Callable[[], tuple[Table, ...]]] = {
    "scenario": scenario_tables,
    "sweep": sweep_tables,
    "dataset": dataset_tables,
}


def reference(kind: str) -> tuple[Table, ...]:
    """The tables of one kind of input file (a key of :data:`REFERENCES`)."""
    return REFERENCES[kind]()


def documented_keys(kind: str) -> set[tuple[str, str]]:
    """Every ``(table path, key)`` the reference of ``kind`` documents, a table's own name
    among its parent's keys (``("", "robot")``, ``("estimators", "recovery")``)."""
    tables = reference(kind)
    keys = {(t.path, row.key) for t in tables for row in t.rows}
    for t in tables:
        if t.path:
            parent, _, name = t.path.rpartition(".")
            keys.add((parent, name))
    return keys


def _cell(text: str) -> str:
    return text.replace("|", "\\|") if text else "–"


def render(kind: str) -> str:
    """The reference of ``kind`` as Markdown: one table per TOML table."""
    parts = []
    for table in reference(kind):
        parts.append(f"### `{table.heading}`" if table.path else "### Top level")
        parts.append("")
        parts.append("| key | type | unit | default | meaning |")
        parts.append("|---|---|---|---|---|")
        for r in table.rows:
            cells = (f"`{r.key}`", r.type, r.unit, r.default, r.meaning)
            parts.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        parts.append("")
    return "\n".join(parts)


#: A page line that the documentation build replaces by a reference (``KIND``: scenario, sweep,
#: dataset).
MARKER = re.compile(r"^<!-- reference: ([a-z]+) -->$", re.MULTILINE)


def expand_references(markdown: str) -> str:
    """``markdown`` with every reference marker replaced by its tables (the documentation's
    mkdocs hook, docs/config/mkdocs_hooks.py, calls it on every page)."""

    def one(match: re.Match[str]) -> str:
        kind = match.group(1)
        if kind not in REFERENCES:
            raise ValueError(f"unknown reference {kind!r} (known: {', '.join(REFERENCES)})")
        return render(kind)

    return MARKER.sub(one, markdown)
