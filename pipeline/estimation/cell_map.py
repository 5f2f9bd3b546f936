"""The floor of a global search as a grid of square cells: its beams (every edge between two
cells of different colour, the unit normal into the white cell) in lookup tables, the colour
under a point, where a ground sensor is and which way it moves, and the distance from a sensor
point to the nearest beam it can have crossed the way it reported
(:mod:`pipeline.estimation.particle_filter` weighs its particles by these).

Frames: world (m); the map frame is the world frame moved by the map's offset; a sensor at
``(f, l)`` in the robot frame (f forward, l to the left, m).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .kernel_formulas import sensor_position

Array = NDArray[np.float64]

#: Cell padding of the colour grid (cells off the map read "outside").
PAD = 2


@dataclass(frozen=True)
class CellMap:
    """A floor of square cells in the world frame, with lookup tables of its beams.

    Attributes
    ----------
    white
        (nx, ny) booleans: cell ``(I, J)`` is white; it covers map-frame ``x ∈ [I c, (I+1) c)``,
        ``y ∈ [J c, (J+1) c)``.
    cell
        Cell size ``c`` (m).
    offset
        (2,) the map frame is the world frame moved by this (m): world point p is map point
        ``p + offset``.
    grid
        (nx + 2·pad, ny + 2·pad) int8 colours (1 white, 0 black, −1 off the map), padded.
    vertical, horizontal
        Same shape, int8: the beam on the left (bottom) edge of each padded cell: +1 when its
        normal points along +x (+y, the cell itself is white), −1 along −x (−y), 0 no beam.
    """

    white: NDArray[np.bool_]
    cell: float
    offset: Array
    grid: NDArray[np.int8] = field(init=False, repr=False)
    vertical: NDArray[np.int8] = field(init=False, repr=False)
    horizontal: NDArray[np.int8] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        nx, ny = self.white.shape
        g = np.full((nx + 2 * PAD, ny + 2 * PAD), -1, dtype=np.int8)
        g[PAD : nx + PAD, PAD : ny + PAD] = self.white
        v = np.zeros_like(g)
        h = np.zeros_like(g)
        lo, hi = g[:-1, :], g[1:, :]
        v[1:, :] = np.where((lo >= 0) & (hi >= 0) & (lo != hi), np.where(hi == 1, 1, -1), 0)
        lo, hi = g[:, :-1], g[:, 1:]
        h[:, 1:] = np.where((lo >= 0) & (hi >= 0) & (lo != hi), np.where(hi == 1, 1, -1), 0)
        object.__setattr__(self, "offset", np.asarray(self.offset, dtype=float))
        object.__setattr__(self, "grid", g)
        object.__setattr__(self, "vertical", v)
        object.__setattr__(self, "horizontal", h)

    def cells(self, points: Array) -> tuple[NDArray[np.int64], Array, Array, NDArray[np.bool_]]:
        """Flat index into the padded tables of the cell under each world point (rows of
        ``points``, (2, N), m), the point's position inside it (fractions of a cell along x
        and y), and whether the index was clipped to the padding (the point lies more than a
        cell off the map: the index is then a padding cell, not the point's own)."""
        qx = (points[0] + self.offset[0]) / self.cell
        qy = (points[1] + self.offset[1]) / self.cell
        fi = np.floor(qx)
        fj = np.floor(qy)
        nx, ny = self.grid.shape
        i = fi.astype(np.int64) + PAD
        j = fj.astype(np.int64) + PAD
        ic = np.clip(i, 1, nx - 2)
        jc = np.clip(j, 1, ny - 2)
        return ic * ny + jc, qx - fi, qy - fj, (ic != i) | (jc != j)


def sensor_points(state: Array, offset: tuple[float, float]) -> Array:
    """(2, N) world positions (m) of the sensor at ``offset = (f, l)`` (m, robot frame, l to
    the left) for the states ``state`` (≥3, N) whose first rows are x, y (m) and θ (rad):
    ``(x + f cos θ − l sin θ, y + f sin θ + l cos θ)``."""
    f, lat = offset
    c, s = np.cos(state[2]), np.sin(state[2])
    return np.stack(sensor_position(state[0], state[1], c, s, f, lat))


def sensor_directions(state: Array, body_velocity: Array) -> Array:
    """(2, N) world directions of a sensor moving by ``body_velocity`` (2,) in the robot frame
    (unit vectors; zero when the sensor does not move)."""
    vb = np.asarray(body_velocity, dtype=float)
    speed = float(np.hypot(vb[0], vb[1]))
    if speed < 1e-12:
        return np.zeros((2, state.shape[1]))
    u = vb / speed
    c, s = np.cos(state[2]), np.sin(state[2])
    return np.stack([c * u[0] - s * u[1], s * u[0] + c * u[1]])


def body_velocity(offset: tuple[float, float], ds: float, dth: float) -> Array:
    """Displacement (2,) in the robot frame of the sensor at ``offset`` over a step of travel
    ``ds`` (m) and turn ``dth`` (rad), to first order."""
    f, lat = offset
    return np.array([ds - dth * lat, dth * f])


def colours(cmap: CellMap, points: Array) -> NDArray[np.int8]:
    """(N,) colour under world ``points`` (2, N; m): 1 white, 0 black, −1 off the map."""
    idx, _, _, _ = cmap.cells(points)  # a clipped index is a padding cell: off the map
    return np.asarray(np.take(cmap.grid.ravel(), idx))


def boundary_distance(
    cmap: CellMap, points: Array, directions: Array, entered_white: bool, tolerance: float
) -> Array:
    """(N,) distance (m) from each sensor point (``points``, (2, N), m, world frame) to the
    nearest beam it can have crossed into the colour it entered, moving along
    ``directions`` ((2, N) unit vectors; zero columns accept every beam); ``inf`` when there is
    none within a cell.

    Exact for distances below one cell: the candidates are the two vertical and two
    horizontal grid lines around the point's cell, each over the three cells along it.
    """
    idx, fx, fy, far = cmap.cells(points)
    ny = cmap.grid.shape[1]
    lim = -np.sin(tolerance)
    sign = 1.0 if entered_white else -1.0
    still = np.hypot(directions[0], directions[1]) < 0.5
    best = np.full(len(idx), np.inf)
    for table, across, along, step_line, step_along, d in (
        (cmap.vertical, fx, fy, ny, 1, directions[0]),
        (cmap.horizontal, fy, fx, 1, ny, directions[1]),
    ):
        flat = table.ravel()
        a2 = (across * across, (1.0 - across) ** 2)  # to the lines at the cell's two edges
        b2 = (along * along, np.zeros_like(along), (1.0 - along) ** 2)  # over 3 cells
        for la, line in enumerate((0, step_line)):
            for lb, shift in enumerate((-step_along, 0, step_along)):
                code = np.take(flat, idx + (line + shift))
                ok = (code != 0) & ((sign * code * d >= lim) | still)
                best = np.where(ok, np.minimum(best, a2[la] + b2[lb]), best)
    best[far] = np.inf  # more than a cell off the map: no beam within a cell
    return np.asarray(np.sqrt(best) * cmap.cell)
