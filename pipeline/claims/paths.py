"""Random beams, random paths and what their crossings tell (the draws of the sec. III checks).

A trial draws a beam arrangement (:func:`beam_arrangement`) and a smooth unit-speed path
(:func:`random_path`) with one :class:`numpy.random.Generator`; :func:`crossing_data` is what the
robot knows after its first k crossings, and :func:`arrangement` classifies the crossed lines by
the premises of Lemma 2 and Corollary 2. Units: metres, seconds, radians, world frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..geometry import Beam, Crossing, apply_swap, cyclic_order, detect_crossings, swap_lines
from ..geometry.swaplines import swap_pairs

BOX = 2.0  # half-width (m) of the square the beams cross and the path starts in


@dataclass(frozen=True)
class PathSample:
    """A sampled path: times (s), positions (m) and unit velocities (world frame)."""

    t: NDArray[np.float64]
    xy: NDArray[np.float64]
    vel: NDArray[np.float64]


def random_path(
    rng: np.random.Generator, *, duration: float = 40.0, dt: float = 0.01
) -> PathSample:
    """A unit-speed path whose turn rate is a smooth random signal (a few random sinusoids).

    ``duration`` and the sampling step ``dt`` are in seconds; the path starts in the middle half
    of the box.
    """
    t = np.arange(0.0, duration + dt / 2, dt)
    freqs = rng.uniform(0.05, 0.5, 4)
    amps = rng.normal(0.0, 0.6, 4)
    phases = rng.uniform(0, 2 * np.pi, 4)
    omega = (amps[:, None] * np.sin(2 * np.pi * freqs[:, None] * t + phases[:, None])).sum(0)
    theta = rng.uniform(-np.pi, np.pi) + np.concatenate([[0.0], np.cumsum(omega[:-1]) * dt])
    vel = np.column_stack([np.cos(theta), np.sin(theta)])
    start = rng.uniform(-BOX / 2, BOX / 2, 2)
    xy = start + np.concatenate([[[0.0, 0.0]], np.cumsum(vel[:-1], axis=0) * dt])
    return PathSample(t, xy, vel)


def random_lines(rng: np.random.Generator, *, n: int) -> list[Beam]:
    """n lines through uniform points of the box with uniform directions."""
    pts = rng.uniform(-BOX, BOX, (n, 2))
    ang = rng.uniform(0, np.pi, n)
    return [
        Beam.from_points(f"l{i}", p, p + np.array([np.cos(a), np.sin(a)]))
        for i, (p, a) in enumerate(zip(pts, ang, strict=True))
    ]


BEAM_SOURCES = ("random lines", "swap lines", "concurrent lines")


def beam_arrangement(rng: np.random.Generator, source: str) -> list[Beam]:
    """Six random lines; the swap lines of four random landmarks; or three concurrent lines."""
    if source == "random lines":
        return random_lines(rng, n=6)
    if source == "swap lines":
        return swap_lines(rng.uniform(-BOX / 2, BOX / 2, (4, 2)))
    if source == "concurrent lines":
        o = rng.uniform(-BOX / 4, BOX / 4, 2)
        ang = rng.uniform(0, np.pi, 3)
        return [
            Beam.from_points(f"c{i}", o, o + np.array([np.cos(a), np.sin(a)]))
            for i, a in enumerate(ang)
        ]
    raise ValueError(f"unknown beam source {source!r}")


@dataclass(frozen=True)
class CrossingData:
    """What the robot knows after its first k crossings (the k-th happening now)."""

    lines: NDArray[np.float64]  # (k, 3)
    disp_world: NDArray[np.float64]  # (k, 2) displacement since each crossing, world frame
    vel_world: NDArray[np.float64]  # (k, 2) velocity at each crossing, world frame
    signs: NDArray[np.float64]  # (k,)
    position: NDArray[np.float64]  # (2,) true position now
    beams: tuple[Beam, ...]  # the crossed beams, with their extents
    travelled: NDArray[np.float64]  # (k,) distance (m) travelled since each crossing


def crossing_data(
    beams: list[Beam], path: PathSample, crossings: list[Crossing], k: int
) -> CrossingData:
    """The data of the first k crossings."""
    first = crossings[:k]
    now = np.array(first[-1].point)
    pts = np.array([c.point for c in first])
    vel = np.array([[np.interp(c.time, path.t, path.vel[:, j]) for j in range(2)] for c in first])
    return CrossingData(
        np.array([beams[c.beam].line for c in first]),
        now - pts,
        vel,
        np.array([c.sign for c in first], dtype=float),
        now,
        tuple(beams[c.beam] for c in first),
        np.array([first[-1].time - c.time for c in first]),  # unit speed: time = distance
    )


def distinct_lines(lines: NDArray[np.float64], *, tol: float = 1e-9) -> NDArray[np.float64]:
    """The distinct supporting lines among rows ``(a, b, c)`` (normalized, identified up to sign).

    The two swap-line rays of a landmark pair lie on one line: they count once.
    """
    arr = np.asarray(lines, dtype=float).reshape(-1, 3)
    arr = arr / np.hypot(arr[:, 0], arr[:, 1])[:, None]
    flip = (arr[:, 0] < -tol) | ((np.abs(arr[:, 0]) <= tol) & (arr[:, 1] < 0))
    arr = np.where(flip[:, None], -arr, arr)
    out: list[NDArray[np.float64]] = []
    for row in arr:
        if not any(float(np.abs(row - u).max()) <= tol for u in out):
            out.append(row)
    return np.array(out).reshape(-1, 3)


def arrangement(lines: NDArray[np.float64], *, tol: float = 1e-9) -> str:
    """How the supporting lines of crossed beams lie (the premises of Lemma 2 and Corollary 2).

    ``"one line"``; ``"parallel"`` (two of the distinct lines are parallel); ``"two lines"``
    (exactly two, crossing); ``"concurrent"`` (three or more through one point: the stacked
    ``(a, b, c)`` have rank 2); ``"general"`` (three or more non-parallel lines without a
    common point, Corollary 2's premise).
    """
    uniq = distinct_lines(lines, tol=tol)
    if len(uniq) == 1:
        return "one line"
    n = uniq[:, :2]
    cross = np.abs(n[:, None, 0] * n[None, :, 1] - n[:, None, 1] * n[None, :, 0])
    if np.any(cross[np.triu_indices(len(uniq), 1)] <= tol):
        return "parallel"
    if len(uniq) == 2:
        return "two lines"
    sv = np.linalg.svd(uniq, compute_uv=False)
    return "concurrent" if sv[2] <= tol * sv[0] else "general"


class SwapLineExample(NamedTuple):
    """Four landmarks (4, 2) (m), a loop around them, and each change of their cyclic order."""

    landmarks: NDArray[np.float64]
    path: PathSample
    #: One row per swap-line crossing: ``time``, ``x``, ``y``, ``swap``, ``order_after``.
    events: pd.DataFrame


def swap_line_example(rng: np.random.Generator) -> SwapLineExample:
    """Landmarks, a path, and each change of their cyclic order (for the fig. 1/2 figure)."""
    landmarks = np.array([[0.0, 0.0], [1.2, 0.2], [0.5, 1.0], [-0.4, 0.9]])
    # a wobbly loop around the landmarks (random wobble), sampled every 10 ms over 20 s
    t = np.linspace(0.0, 20.0, 2001)
    amp, phase = rng.uniform(0.2, 0.4), rng.uniform(0, 2 * np.pi)
    ang = 2 * np.pi * t / 20.0
    rad = 1.1 + amp * np.sin(3 * ang + phase)
    xy = landmarks.mean(axis=0) + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    vel = np.gradient(xy, t, axis=0)
    path = PathSample(t, xy, vel / np.linalg.norm(vel, axis=1, keepdims=True))
    rays = swap_lines(landmarks, ["A", "B", "C", "D"])
    pairs = swap_pairs(len(landmarks))
    names = "ABCD"
    order = cyclic_order(landmarks, path.xy[0])
    rows = []
    for c in detect_crossings(rays, path.t, path.xy):
        i, j = pairs[c.beam]
        order = apply_swap(order, i, j)
        rows.append(
            {
                "time": c.time,
                "x": c.point[0],
                "y": c.point[1],
                "swap": f"{names[i]}{names[j]}",
                "order_after": "".join(names[m] for m in order),
            }
        )
    events = pd.DataFrame(rows, columns=["time", "x", "y", "swap", "order_after"])
    return SwapLineExample(landmarks, path, events)
