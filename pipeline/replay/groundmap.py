"""The floor map: a grid of black and white cells, and the beams it makes.

Every boundary between two neighbouring cells of different colour is a beam: a segment the
robot's ground sensors can cross, known from the map but unlabelled. Which colour a sensor
enters says from which side it crossed. Coordinates are in the map frame (m): cell ``(I, J)``
covers ``x ∈ [I·c, (I + 1)·c)`` and ``y ∈ [J·c, (J + 1)·c)`` for the cell size ``c``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError


@dataclass(frozen=True)
class GroundMap:
    """A cell map and its beams.

    Attributes
    ----------
    white
        (nx, ny) booleans: cell ``(I, J)`` is white.
    cell
        Cell size (m).
    p0, p1
        (m, 2) end points of the beam segments (m, map frame).
    normal
        (m, 2) unit normals of the segments, pointing into the white cell.
    """

    white: NDArray[np.bool_]
    cell: float
    p0: NDArray[np.float64]
    p1: NDArray[np.float64]
    normal: NDArray[np.float64]

    @property
    def extent(self) -> tuple[float, float]:
        """Size of the map (m) along x and y."""
        return (self.white.shape[0] * self.cell, self.white.shape[1] * self.cell)

    def colour_at(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """1.0 (white), 0.0 (black) or NaN (outside the map) at (n, 2) points (m, map frame)."""
        idx = np.floor(np.asarray(points, dtype=float) / self.cell).astype(np.int64)
        nx, ny = self.white.shape
        inside = (idx[:, 0] >= 0) & (idx[:, 0] < nx) & (idx[:, 1] >= 0) & (idx[:, 1] < ny)
        out = np.full(len(idx), np.nan)
        out[inside] = self.white[idx[inside, 0], idx[inside, 1]]
        return out

    def shifted(self, offset: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """Segment end points moved by ``-offset`` (map frame → world frame when the map frame
        is the world frame moved by ``offset``): ``(p0, p1)``."""
        d = np.asarray(offset, dtype=float)
        return (self.p0 - d, self.p1 - d)


def grid_from_cells(white: NDArray[np.bool_], cell: float) -> GroundMap:
    """The beams of a cell grid: one segment per pair of edge-sharing cells of different
    colour, its normal pointing into the white one."""
    w = np.asarray(white, dtype=bool)
    p0: list[tuple[float, float]] = []
    p1: list[tuple[float, float]] = []
    nrm: list[tuple[float, float]] = []
    # boundaries x = I·c between cells (I−1, J) and (I, J)
    ii, jj = np.nonzero(w[1:, :] != w[:-1, :])
    for i, j in zip(ii + 1, jj, strict=True):
        x = i * cell
        p0.append((x, j * cell))
        p1.append((x, (j + 1) * cell))
        nrm.append((1.0, 0.0) if w[i, j] else (-1.0, 0.0))
    # boundaries y = J·c between cells (I, J−1) and (I, J)
    ii, jj = np.nonzero(w[:, 1:] != w[:, :-1])
    for i, j in zip(ii, jj + 1, strict=True):
        y = j * cell
        p0.append((i * cell, y))
        p1.append(((i + 1) * cell, y))
        nrm.append((0.0, 1.0) if w[i, j] else (0.0, -1.0))
    return GroundMap(
        w,
        float(cell),
        np.asarray(p0, dtype=float).reshape(-1, 2),
        np.asarray(p1, dtype=float).reshape(-1, 2),
        np.asarray(nrm, dtype=float).reshape(-1, 2),
    )


def load_ground_map(
    path: str | Path, *, resolution: float, cell: float, white_above: float = 0.5
) -> GroundMap:
    """Read a map image (PNG, any bit depth; values scaled to 0-1) of square cells.

    Pixel ``[i, j]`` is at x = i, y = j pixels (the row index runs along x). Every cell must be
    one colour.

    Raises
    ------
    InputError
        For an unreadable image, or one that is not a grid of ``cell``-sized one-colour cells.
    """
    import matplotlib.image as mpimg

    source = str(path)
    try:
        img = np.asarray(mpimg.imread(source), dtype=float)
    except FileNotFoundError:
        raise InputError(source, "<file>", "no such file") from None
    except (OSError, ValueError, SyntaxError) as exc:
        raise InputError(source, "<file>", f"not a readable image: {exc}") from None
    if img.ndim == 3:
        img = img[..., :3].mean(axis=2)
    if img.ndim != 2:
        raise InputError(source, "<image>", f"expected a grey image, got shape {img.shape}")
    top = float(img.max())
    if top > 1.0:
        img = img / top
    px = round(cell / resolution)
    nx, ny = img.shape
    if nx % px or ny % px:
        raise InputError(source, "<image>", f"{nx} x {ny} pixels is not a whole number of cells")
    white_px = img > white_above
    blocks = white_px.reshape(nx // px, px, ny // px, px)
    cells = blocks[:, 0, :, 0]
    uniform = np.all(blocks == cells[:, None, :, None], axis=(1, 3))
    if not np.all(uniform):
        i, j = np.argwhere(~uniform)[0]
        raise InputError(
            source, "<image>", f"cell ({i}, {j}) is not one colour: not a grid of {px}-pixel cells"
        )
    return grid_from_cells(cells, cell)
