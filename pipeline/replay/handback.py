"""What a replayed EKF takes from a global search: its state before the first hand-back from an
unknown start (:func:`unknown_prior`), the recovered pose at the hand-back (:func:`hand_back`)
and, for a self-calibrating filter, the scale ratios it had before the
detections that raised the alarm (:func:`restore_scales`). Pure functions of arrays."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..estimation.cell_map import CellMap

Array = NDArray[np.float64]


def hand_back(s: Array, P: Array, pose: Array, cov: Array) -> tuple[Array, Array]:
    """The EKF state and covariance after taking a recovered ``pose`` (3,) with covariance
    ``cov`` (3, 3): the heading on the EKF's unwrapped branch; a six-state filter keeps its
    scale ratios and their covariance, uncorrelated with the new pose."""
    s = s.copy()
    s[:2] = pose[:2]
    s[2] += float(np.remainder(pose[2] - s[2] + np.pi, 2 * np.pi) - np.pi)
    new = np.zeros_like(P)
    new[:3, :3] = cov
    new[3:, 3:] = P[3:, 3:]
    return s, new


def restore_scales(s: Array, P: Array, scales: Array, cov: Array) -> tuple[Array, Array]:
    """The state with the scale ratios (and their covariance, uncorrelated with the pose) of
    an earlier moment."""
    s = s.copy()
    s[3:] = scales
    P = P.copy()
    P[3:, :] = 0.0
    P[:, 3:] = 0.0
    P[3:, 3:] = cov
    return s, P


def unknown_prior(cells: CellMap, s: Array, P: Array) -> tuple[Array, Array]:
    """The state before the first hand-back from an unknown start: the map's centre (m, map
    frame), heading 0, with the spread of a uniform prior over the map and the headings (what
    the EKF predicts meanwhile is not used for anything but the output)."""
    nx, ny = cells.white.shape
    size = np.array([nx, ny], dtype=float) * cells.cell
    s, P = s.copy(), P.copy()
    s[:2] = 0.5 * size - cells.offset
    s[2] = 0.0
    P[:2, :2] = np.diag(size**2 / 12.0)
    P[2, 2] = np.pi**2 / 3.0
    return s, P
