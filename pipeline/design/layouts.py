"""Marking layouts as points of the unit cube: the search space of the layout design.

A layout is K floor markings of one kind, all lines or all segments. The search
(:mod:`pipeline.design.search`) moves a vector ``u ∈ [0, 1]^(K p)`` (``p`` numbers per
marking); :meth:`LayoutSpace.decode` turns it into markings and :meth:`LayoutSpace.violation`
measures how far it is from meeting the user's constraints (0 when it meets them).

**Lines** (``p = 2``): the unit normal ``n = (cos φ, sin φ)`` with ``φ = π u₀`` (a line and
its reverse are the same marking, so φ ∈ [0, π) covers them all) and the signed distance
``ρ = (2u₁ − 1) e(φ)`` of the line from the floor's centre ``c``, where
``e(φ) = (w/2)|cos φ| + (h/2)|sin φ|`` is the floor's half extent along ``n`` (w, h: its width
and height): every line crosses the floor. The line is ``n·p − (n·c + ρ) = 0``.

**Segments** (``p = 3``): the centre ``c + ((u₀ − ½) w, (u₁ − ½) h)`` and the direction
``ψ = π u₂``; the length is the largest ``≤ max_length`` that keeps both ends on the floor.

**Directions.** When the user allows only some directions (tape along the floor's tiles, say),
the angle coordinate picks one of them: ``⌊u n_d⌋`` of the ``n_d`` allowed directions (a
marking's direction is its line's direction, ``φ + π/2`` for a line).

**Constraints** (:meth:`LayoutSpace.violation`, in metres or radians, summed):

* keep-out boxes: how deep a marking runs into one (a line: the box's half extent along the
  normal minus the distance of its centre from the line, when positive; a segment: the largest
  depth of points along it);
* a minimum angle between markings: for every pair, by how much their angle (of lines,
  in [0, π/2]) falls short of it;
* clear points: by how much a marking comes nearer than the clearance to the nearest of them
  (per marking; a line's distance is the perpendicular one, a segment's the distance to its
  nearest point). The design makes the robot's ground sensors at its start clear points, with
  half a marking's width as the clearance: a robot that starts on a marking has a sensor inside it
  at the first sensed step, which the engines report as an entry and the filters take for a
  crossing of the edge, up to half the marking's width from where the sensor is (eq. (G.9) of
  docs/method/layout-design.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..geometry import Beam

Array = NDArray[np.float64]

#: The marking kinds a layout may have.
KINDS = ("line", "segment")
#: Points along a segment at which its depth into a keep-out box is measured.
SEGMENT_SAMPLES = 21


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle ``[x_min, x_max] × [y_min, y_max]`` (m, world frame)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    @property
    def centre(self) -> Array:
        """Its centre (m)."""
        return np.array([0.5 * (self.x_min + self.x_max), 0.5 * (self.y_min + self.y_max)])

    @property
    def size(self) -> Array:
        """Its width and height (m)."""
        return np.array([self.x_max - self.x_min, self.y_max - self.y_min])

    def depth(self, p: Array) -> Array:
        """How far points ``p`` (..., 2) lie inside the box (m; 0 outside)."""
        d = np.minimum.reduce(
            [
                p[..., 0] - self.x_min,
                self.x_max - p[..., 0],
                p[..., 1] - self.y_min,
                self.y_max - p[..., 1],
            ]
        )
        return np.asarray(np.maximum(d, 0.0))


@dataclass(frozen=True)
class LayoutSpace:
    """K markings of one kind on a floor, and the user's constraints.

    Attributes
    ----------
    markings
        K, the number of markings (≥ 1).
    kind
        ``"line"`` or ``"segment"``.
    floor
        The floor's bounds (m): lines cross it, segments lie on it.
    max_length
        Longest segment (m; segments only).
    keep_out
        Boxes no marking may enter (m).
    min_angle
        Smallest angle between two markings (rad, in [0, π/2]).
    directions
        The allowed marking directions (rad, the direction along the tape), or empty for any.
    clear_of
        Points ``(x, y)`` (m) no marking may come within ``clearance`` of (the robot's ground
        sensors at its start, :func:`~pipeline.design.crossings.start_sensors`).
    clearance
        The least distance (m) of every marking from every point of ``clear_of``.
    """

    markings: int
    kind: str
    floor: Box
    max_length: float = math.inf
    keep_out: tuple[Box, ...] = ()
    min_angle: float = 0.0
    directions: tuple[float, ...] = field(default=())
    clear_of: tuple[tuple[float, float], ...] = ()
    clearance: float = 0.0

    def __post_init__(self) -> None:
        if self.markings < 1:
            raise InputError("command line", "--markings", "must be at least 1")
        if self.kind not in KINDS:
            raise InputError("command line", "--kind", f"must be one of {', '.join(KINDS)}")
        w, h = self.floor.size
        if not (w > 0.0 and h > 0.0):
            raise InputError(
                "command line", "--floor", "the floor has no area (x_max ≤ x_min or y_max ≤ y_min)"
            )
        if self.kind == "segment" and not (
            self.max_length > 0.0 and math.isfinite(self.max_length)
        ):
            raise InputError(
                "command line", "--max-length", "segments need a positive, finite maximum length"
            )
        if not self.clearance >= 0.0:
            raise InputError("command line", "clearance", "must not be negative")
        if not 0.0 <= self.min_angle <= 0.5 * math.pi:
            raise InputError("command line", "--min-angle", "must be between 0 and 90 degrees")
        if self.directions and self.min_angle > 0.0 and self.markings > 1:
            allowed = _distinct_directions(self.directions, self.min_angle)
            if allowed < self.markings:
                raise InputError(
                    "command line",
                    "--directions",
                    f"only {allowed} of the allowed directions are "
                    f"{math.degrees(self.min_angle):g}° apart: no layout of {self.markings} "
                    "markings meets --min-angle",
                )
        if self.markings > 1 and self.min_angle > math.pi / self.markings + 1e-12:
            raise InputError(
                "command line",
                "--min-angle",
                f"{self.markings} markings cannot be {math.degrees(self.min_angle):g}° apart "
                f"(at most {180.0 / self.markings:g}°)",
            )

    @property
    def per_marking(self) -> int:
        """Coordinates per marking (2 for lines, 3 for segments)."""
        return 2 if self.kind == "line" else 3

    @property
    def dimension(self) -> int:
        """Length of the search vector."""
        return self.markings * self.per_marking

    def _angle(self, u: Array) -> Array:
        """The marking's direction ψ (rad) from its angle coordinate ``u`` ∈ [0, 1]."""
        if self.directions:
            d = np.asarray(self.directions, dtype=float)
            idx = np.minimum((np.clip(u, 0.0, 1.0) * d.size).astype(np.int64), d.size - 1)
            return np.asarray(d[idx])
        return np.asarray(math.pi * np.clip(u, 0.0, 1.0))

    def decode(self, u: Array) -> Layout:
        """The layout of the search vector ``u`` (dimension,)."""
        v = np.clip(np.asarray(u, dtype=float).reshape(self.markings, self.per_marking), 0, 1)
        c, (w, h) = self.floor.centre, self.floor.size
        if self.kind == "line":
            psi = self._angle(v[:, 0])
            phi = psi + 0.5 * math.pi  # the normal is the direction turned by 90°
            n = np.stack([np.cos(phi), np.sin(phi)], axis=1)
            extent = 0.5 * w * np.abs(n[:, 0]) + 0.5 * h * np.abs(n[:, 1])
            rho = (2.0 * v[:, 1] - 1.0) * extent
            cc = -(n @ c + rho)
            lines = np.column_stack([n, cc])
            points = c + rho[:, None] * n  # the line's point nearest the floor's centre
            d = np.stack([-n[:, 1], n[:, 0]], axis=1)
            return Layout(self.kind, lines, points, d, np.full(self.markings, math.inf))
        centre = c + (v[:, :2] - 0.5) * np.array([w, h])
        psi = self._angle(v[:, 2])
        d = np.stack([np.cos(psi), np.sin(psi)], axis=1)
        half = 0.5 * np.minimum(self.max_length, 2.0 * _room(centre, d, self.floor))
        start = centre - half[:, None] * d
        n = np.stack([-d[:, 1], d[:, 0]], axis=1)
        lines = np.column_stack([n, -np.einsum("ij,ij->i", n, centre)])
        return Layout(self.kind, lines, start, d, 2.0 * half)

    def violation(self, layout: Layout) -> float:
        """How far ``layout`` is from meeting the constraints (m and rad summed; 0: it meets
        them), see the module docstring."""
        total = 0.0
        for box in self.keep_out:
            total += float(np.sum(layout.depth_into(box)))
        if self.min_angle > 0.0 and self.markings > 1:
            psi = np.arctan2(layout.direction[:, 1], layout.direction[:, 0])
            i, j = np.triu_indices(self.markings, k=1)
            total += float(np.sum(np.maximum(self.min_angle - line_angle(psi[i], psi[j]), 0.0)))
        if self.clear_of and self.clearance > 0.0:
            near = layout.distance(np.asarray(self.clear_of, dtype=float)).min(axis=1)
            total += float(np.sum(np.maximum(self.clearance - near, 0.0)))
        return total


def line_angle(a: Array, b: Array) -> Array:
    """The angle (rad, in [0, π/2]) between lines of directions ``a`` and ``b`` (rad)."""
    d = np.mod(np.asarray(a) - np.asarray(b), math.pi)
    return np.asarray(np.minimum(d, math.pi - d))


def _distinct_directions(directions: tuple[float, ...], min_angle: float) -> int:
    """The most directions of ``directions`` that are pairwise at least ``min_angle`` apart
    (greedy in angle order, exact for directions on a circle of lines when few)."""
    psi = sorted(float(np.mod(d, math.pi)) for d in directions)
    best = 0
    for s in range(len(psi)):  # start anywhere on the circle, take greedily
        chosen = [psi[s]]
        for p in psi[s + 1 :] + psi[:s]:
            if all(line_angle(np.array(p), np.array(q)) >= min_angle - 1e-12 for q in chosen):
                chosen.append(p)
        best = max(best, len(chosen))
    return best


def _room(centre: Array, d: Array, floor: Box) -> Array:
    """The largest ``t ≥ 0`` with ``centre ± t d`` on the floor, per row (m)."""
    t = np.full(centre.shape[0], math.inf)
    for axis, (lo, hi) in enumerate(((floor.x_min, floor.x_max), (floor.y_min, floor.y_max))):
        dc = np.abs(d[:, axis])
        room = np.minimum(centre[:, axis] - lo, hi - centre[:, axis])
        with np.errstate(over="ignore"):  # a nearly axis-parallel direction: room to spare
            t = np.minimum(t, np.divide(room, dc, out=np.full_like(room, math.inf), where=dc > 0))
    return np.asarray(np.maximum(t, 0.0))


@dataclass(frozen=True)
class Layout:
    """K markings: centre lines ``a x + b y + c = 0`` (unit normals, (K, 3)), each marking's
    start point (a line: its point nearest the floor's centre) and unit direction (K, 2), and
    length (K,; ∞ for lines), m."""

    kind: str
    lines: Array
    start: Array
    direction: Array
    length: Array

    def beams(self, prefix: str = "d") -> tuple[Beam, ...]:
        """The layout as scenario beams (named ``prefix0``, ``prefix1``, …)."""
        out = []
        for i in range(self.lines.shape[0]):
            if self.kind == "line":
                a, b, c = (float(x) for x in self.lines[i])
                out.append(Beam.from_coefficients(f"{prefix}{i}", a, b, c))
            else:
                p0 = self.start[i]
                p1 = p0 + self.length[i] * self.direction[i]
                out.append(Beam.from_points(f"{prefix}{i}", p0, p1, "segment"))
        return tuple(out)

    def distance(self, points: Array) -> Array:
        """Each marking's distance (m) from each of ``points`` (P, 2), (K, P): a line's
        perpendicular distance, a segment's distance to its nearest point."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if self.kind == "line":
            return np.asarray(np.abs(p @ self.lines[:, :2].T + self.lines[:, 2]).T)
        rel = p[None, :, :] - self.start[:, None, :]  # (K, P, 2)
        along = np.clip(np.einsum("kpi,ki->kp", rel, self.direction), 0.0, self.length[:, None])
        nearest = self.start[:, None, :] + along[..., None] * self.direction[:, None, :]
        return np.asarray(np.linalg.norm(p[None, :, :] - nearest, axis=-1))

    def depth_into(self, box: Box) -> Array:
        """How deep each marking runs into ``box`` (m, (K,))."""
        if self.kind == "line":
            n, cc = self.lines[:, :2], self.lines[:, 2]
            dist = np.abs(n @ box.centre + cc)
            reach = 0.5 * box.size[0] * np.abs(n[:, 0]) + 0.5 * box.size[1] * np.abs(n[:, 1])
            return np.asarray(np.maximum(reach - dist, 0.0))
        s = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)
        pts = (
            self.start[:, None, :]
            + (s[None, :, None] * self.length[:, None, None]) * (self.direction[:, None, :])
        )
        return np.asarray(box.depth(pts).max(axis=1))
