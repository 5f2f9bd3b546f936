"""The acceleration-controlled unicycle of the paper, eq. (1).

State ``x = (q^x, q^y, q^θ, v, ω)``: position (m, world frame), heading (rad, counter-clockwise
from the world x axis), forward speed (m/s) and turn rate (rad/s). Input ``u = (u^v, u^θ)``:
forward acceleration (m/s²) and angular acceleration (rad/s²).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

STATE_DIM = 5
STATE_NAMES = ("x", "y", "theta", "v", "omega")


def unicycle_rhs(x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Eq. (1): ``ẋ = (v cos θ, v sin θ, ω, u^v, u^θ)``.

    Works on one state (5,) with input (2,), or batched states (..., 5) with inputs (..., 2).
    """
    theta, v, omega = x[..., 2], x[..., 3], x[..., 4]
    return np.stack([v * np.cos(theta), v * np.sin(theta), omega, u[..., 0], u[..., 1]], axis=-1)


class UnicycleJacobians(NamedTuple):
    """The Jacobians of eq. (1) at one state: ``a = ∂f/∂x`` (5, 5) and ``b = ∂f/∂u`` (5, 2)."""

    a: NDArray[np.float64]
    b: NDArray[np.float64]


def unicycle_jacobians(x: NDArray[np.float64]) -> UnicycleJacobians:
    """``(∂f/∂x, ∂f/∂u)`` of eq. (1) at one state, shapes (5, 5) and (5, 2)."""
    theta, v = float(x[2]), float(x[3])
    a = np.zeros((5, 5))
    a[0, 2] = -v * np.sin(theta)
    a[0, 3] = np.cos(theta)
    a[1, 2] = v * np.cos(theta)
    a[1, 3] = np.sin(theta)
    a[2, 4] = 1.0
    b = np.zeros((5, 2))
    b[3, 0] = 1.0
    b[4, 1] = 1.0
    return UnicycleJacobians(a, b)
