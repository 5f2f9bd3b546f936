"""The world of a scenario file: its ``[[landmarks]]`` and ``[[beams]]`` (m, world frame)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar

from ..errors import InputError
from ..fields import FieldDoc
from ..geometry import BEAM_KINDS, Beam
from ..specs import Landmark
from .reader import TableReader

T = TypeVar("T")

#: The keys of a ``[[beams]]`` table (a :class:`~pipeline.geometry.Beam` once read).
BEAM_FIELDS: tuple[FieldDoc, ...] = (
    FieldDoc("name", "string", "", "required", "beam label (the robot knows which beam it hit)"),
    FieldDoc("kind", "string", "", "`line`", "extent of the beam: `line`, `segment` or `ray`"),
    FieldDoc(
        "a", "number", "", "", "`line` only: a line a·x + b·y + c = 0 (normalized on reading)"
    ),
    FieldDoc("b", "number", "", "", "see `a`; a and b not both zero"),
    FieldDoc("c", "number", "m", "", "see `a`"),
    FieldDoc(
        "points",
        "array of 2 points",
        "m",
        "",
        "a line through two points, a segment between them, or a ray from the first through"
        " the second",
    ),
    FieldDoc("origin", "point", "m", "", "`ray`: the ray's origin `[x, y]`"),
    FieldDoc("direction", "point", "", "", "`ray`: its direction `[dx, dy]`, non-zero"),
)


def named_tables(
    top: TableReader, key: str, build: Callable[[TableReader, str], T]
) -> tuple[T, ...]:
    """Each table of the array ``key`` (``[[key]]``), built by ``build(table, name)``.

    Every table has a ``name``, non-empty and unique in the array; unknown fields are errors.
    """
    out: list[T] = []
    seen: set[str] = set()
    for i, t in enumerate(top.tables(key, [])):
        name = t.string("name")
        if name in seen:
            raise InputError(top.source, f"{key}[{i}].name", f"duplicate name {name!r}")
        if not name:
            raise InputError(top.source, f"{key}[{i}].name", "must not be empty")
        seen.add(name)
        out.append(build(t, name))
        t.done()
    return tuple(out)


def read_landmarks(top: TableReader) -> tuple[Landmark, ...]:
    """The ``[[landmarks]]``: ``name``, ``x``, ``y`` (m)."""
    return named_tables(
        top, "landmarks", lambda t, name: Landmark(name, t.number("x"), t.number("y"))
    )


def read_beams(top: TableReader) -> tuple[Beam, ...]:
    """The ``[[beams]]``: a ``name``, a ``kind`` (line, segment, ray) and its geometry."""
    return named_tables(
        top,
        "beams",
        lambda t, name: _one_beam(t, name, t.string("kind", "line", choices=BEAM_KINDS)),
    )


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
