"""Binary detection beams: straight lines, segments and rays in the world frame (paper sec. II;
eqs. (B.1)-(B.4) of docs/method/beams.md).

A beam is supported by the line ``a·x + b·y + c = 0`` (metres), stored normalized so that
``a² + b² = 1``; then ``a·x + b·y + c`` is the signed distance of ``(x, y)`` to the line, positive
on the side the normal ``(a, b)`` points to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

BeamKind = Literal["line", "segment", "ray"]
BEAM_KINDS: tuple[BeamKind, ...] = ("line", "segment", "ray")

#: Relative tolerance under which a length or a normal counts as zero.
_EPS = 1e-12


@dataclass(frozen=True)
class Beam:
    """A named beam supported by a normalized line.

    Attributes
    ----------
    name
        Label of the beam (the robot knows which beam it crossed).
    a, b, c
        Normalized line coefficients, ``a² + b² = 1``; ``a·x + b·y + c`` is a signed distance (m).
    kind
        ``"line"`` (the whole line), ``"segment"`` (between ``start`` and ``end``) or ``"ray"``
        (from ``start`` along ``direction``).
    start
        Segment start point or ray origin (m, world frame); ``None`` for a line.
    end
        Segment end point (m); ``None`` otherwise.
    direction
        Unit direction of a ray; ``None`` otherwise.
    """

    name: str
    a: float
    b: float
    c: float
    kind: BeamKind = "line"
    start: tuple[float, float] | None = None
    end: tuple[float, float] | None = None
    direction: tuple[float, float] | None = None

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_coefficients(cls, name: str, a: float, b: float, c: float) -> Beam:
        """The whole line ``a·x + b·y + c = 0``; raises ``ValueError`` when ``a = b = 0``."""
        norm = math.hypot(a, b)
        if not math.isfinite(norm) or not math.isfinite(c) or norm <= _EPS:
            raise ValueError("a and b must not both be zero (and all must be finite)")
        return cls(name, a / norm, b / norm, c / norm, "line")

    @classmethod
    def from_points(cls, name: str, p: ArrayLike, q: ArrayLike, kind: BeamKind = "line") -> Beam:
        """The beam through points ``p`` and ``q`` (m).

        For ``kind="segment"`` the beam is the segment ``[p, q]``; for ``kind="ray"`` the ray
        from ``p`` through ``q``. The normal is the direction ``q - p`` turned by +90°.
        """
        p_arr = np.asarray(p, dtype=float).reshape(2)
        q_arr = np.asarray(q, dtype=float).reshape(2)
        d = q_arr - p_arr
        length = float(np.hypot(d[0], d[1]))
        if not np.all(np.isfinite(d)) or length <= _EPS * max(1.0, float(np.abs(p_arr).max())):
            raise ValueError("the two points coincide (zero length)")
        u = d / length
        a, b = float(-u[1]), float(u[0])
        c = float(-(a * p_arr[0] + b * p_arr[1]))
        start = (float(p_arr[0]), float(p_arr[1]))
        if kind == "line":
            return cls(name, a, b, c, "line")
        if kind == "segment":
            return cls(name, a, b, c, "segment", start, (float(q_arr[0]), float(q_arr[1])))
        if kind == "ray":
            return cls(name, a, b, c, "ray", start, None, (float(u[0]), float(u[1])))
        raise ValueError(f"unknown beam kind {kind!r}")

    @classmethod
    def ray(cls, name: str, origin: ArrayLike, direction: ArrayLike) -> Beam:
        """The ray from ``origin`` (m) along ``direction`` (any non-zero length)."""
        o = np.asarray(origin, dtype=float).reshape(2)
        d = np.asarray(direction, dtype=float).reshape(2)
        return cls.from_points(name, o, o + d, kind="ray")

    # ------------------------------------------------------------------ queries
    @property
    def line(self) -> NDArray[np.float64]:
        """Line coefficients ``(a, b, c)`` as an array of shape (3,)."""
        return np.array([self.a, self.b, self.c])

    @property
    def normal(self) -> NDArray[np.float64]:
        """Unit normal ``(a, b)``."""
        return np.array([self.a, self.b])

    @property
    def tangent(self) -> NDArray[np.float64]:
        """Unit direction along the line, ``(b, -a)`` turned so that ``normal`` is its left."""
        return np.array([self.b, -self.a])

    def signed_distance(self, xy: ArrayLike) -> NDArray[np.float64]:
        """``a·x + b·y + c`` for points ``xy`` of shape (..., 2), in metres."""
        pts = np.asarray(xy, dtype=float)
        return self.a * pts[..., 0] + self.b * pts[..., 1] + self.c

    def on_support(self, xy: ArrayLike, tol: float = 1e-12) -> NDArray[np.bool_]:
        """Whether points on the supporting line also lie on the beam's extent.

        ``xy`` has shape (..., 2) and is assumed to lie on the line; ``tol`` (m) widens the
        extent so that a crossing exactly at an end point counts.
        """
        pts = np.asarray(xy, dtype=float)
        if self.kind == "line":
            return np.ones(pts.shape[:-1], dtype=bool)
        assert self.start is not None
        rel = pts - np.asarray(self.start)
        if self.kind == "ray":
            assert self.direction is not None
            s = rel @ np.asarray(self.direction)
            return np.asarray(s >= -tol)
        assert self.end is not None
        seg = np.asarray(self.end) - np.asarray(self.start)
        length = float(np.hypot(seg[0], seg[1]))
        s = rel @ (seg / length)
        return np.asarray((s >= -tol) & (s <= length + tol))

    def drawing_points(self, *, extent: float) -> NDArray[np.float64]:
        """Two points (2, 2) to draw the beam; lines and rays are cut at ``extent`` metres."""
        if self.kind == "segment":
            assert self.start is not None and self.end is not None
            return np.array([self.start, self.end])
        t = self.tangent
        if self.kind == "ray":
            assert self.start is not None and self.direction is not None
            o = np.asarray(self.start)
            return np.array([o, o + extent * np.asarray(self.direction)])
        foot = -self.c * self.normal
        return np.array([foot - extent * t, foot + extent * t])


def lines_array(beams: list[Beam] | tuple[Beam, ...]) -> NDArray[np.float64]:
    """Stack the beams' normalized lines into an array of shape (k, 3)."""
    return np.array([bm.line for bm in beams], dtype=float).reshape(-1, 3)
