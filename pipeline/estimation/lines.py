"""Helpers on line coefficient arrays ``(a, b, c)`` of ``a·x + b·y + c = 0``."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def normalize_lines(lines: ArrayLike) -> NDArray[np.float64]:
    """Rows ``(a, b, c)`` scaled so that ``a² + b² = 1``; shape (k, 3).

    Raises ``ValueError`` for a row with ``a = b = 0`` or a non-finite entry.
    """
    arr = np.asarray(lines, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(arr)):
        raise ValueError("line coefficients must be finite")
    norm = np.hypot(arr[:, 0], arr[:, 1])
    if np.any(norm == 0.0):
        raise ValueError(f"line {int(np.flatnonzero(norm == 0.0)[0])} has a = b = 0")
    return np.asarray(arr / norm[:, None])


def rotation(psi: float) -> NDArray[np.float64]:
    """The 2×2 rotation by ``psi`` radians (counter-clockwise)."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s], [s, c]])
