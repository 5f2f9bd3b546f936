"""Fixed-step simulation of a switched system under a schedule, paper eqs. (9) and (15)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .modes import Mode, VectorField


@dataclass(frozen=True)
class ScheduleTrajectory:
    """A sampled trajectory of a switched system.

    Attributes
    ----------
    t
        Sample times (s), shape (N,); every switching time is a sample.
    x
        States, shape (N, n).
    mode
        Index into the schedule's sequence of the mode active on ``[t[i], t[i+1])``, shape (N,).
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    mode: NDArray[np.int64]


def rk4_step(f: VectorField, x: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """One classical Runge-Kutta step of ``ẋ = f(x)`` with step ``h`` (s)."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return np.asarray(x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4))


def time_grid(t0: float, tf: float, dt: float, switches: ArrayLike) -> NDArray[np.float64]:
    """Times ``t0, t0+dt, …, tf`` with the switching times inserted (duplicates removed)."""
    n = max(1, round((tf - t0) / dt))
    base = np.linspace(t0, tf, n + 1)
    sw = np.asarray(switches, dtype=float).reshape(-1)
    grid = np.union1d(base, sw[(sw > t0) & (sw < tf)])
    keep = np.concatenate([[True], np.diff(grid) > 1e-12 * max(1.0, abs(tf))])
    return np.asarray(grid[keep])


def simulate_schedule(
    modes: Sequence[Mode],
    sequence: Sequence[int],
    switch_times: ArrayLike,
    x0: ArrayLike,
    t0: float,
    tf: float,
    dt: float,
) -> ScheduleTrajectory:
    """Integrate eq. (15): mode ``sequence[i]`` is active on ``[τ_i, τ_{i+1})``.

    Parameters
    ----------
    modes
        The available modes.
    sequence
        Indices into ``modes``, length m.
    switch_times
        The m − 1 interior switching times (s), non-decreasing, inside ``[t0, tf]``.
    x0
        Initial state at ``t0``.
    dt
        Nominal RK4 step (s); each step containing a switch is split at it, so every switch lands
        exactly on a sample.
    """
    tau = np.asarray(switch_times, dtype=float).reshape(-1)
    if len(sequence) != tau.size + 1:
        raise ValueError("need len(sequence) - 1 switching times")
    if np.any(np.diff(tau) < 0) or (tau.size and (tau[0] < t0 or tau[-1] > tf)):
        raise ValueError("switching times must be ordered and inside [t0, tf]")
    grid = time_grid(t0, tf, dt, tau)
    seg = np.searchsorted(tau, grid, side="right")  # active segment at each sample
    xs = np.empty((grid.size, np.asarray(x0).size))
    xs[0] = np.asarray(x0, dtype=float)
    for i in range(grid.size - 1):
        f = modes[sequence[int(seg[i])]].f
        xs[i + 1] = rk4_step(f, xs[i], float(grid[i + 1] - grid[i]))
    return ScheduleTrajectory(grid, xs, seg.astype(np.int64))
