"""Registration of a recorded run: the map against the motion-capture frame, the odometry
frame against the truth.

**Map to truth** (the published map and the motion-capture frame differ by a few
centimetres): the map frame is taken to be the world frame moved by a constant offset
``d = (dx, dy)``, and the sensor samples to lag the truth by a whole number of samples ``ℓ``.
Both are found by exhaustive search over a grid (offsets every ``step`` up to ``max_offset``
in x and y, lags ``lag_min`` … ``lag_max``), maximizing the *agreement*: the fraction of
samples (both sensors) whose thresholded reading (at the midpoint of the hysteresis
thresholds) equals the colour of the map cell under the sensor at the truth pose
``ℓ`` samples earlier. Ties go to the smallest offset, then the smallest lag. Along a straight
path an offset along the motion and a lag trade off; a dataset file can fix the lag
(``lag_min = lag_max``).

**Odometry to truth**: the estimate starts at the initial truth pose (the median of the first
truth samples, while the robot stands still); odometry is used through its increments only,
and its trajectory is drawn after the rigid motion that puts its first pose there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..estimation.particle_filter import sensor_points as sensor_points_of
from .dataset_spec import RegistrationSpec
from .groundmap import GroundMap


@dataclass(frozen=True)
class Registration:
    """The result of :func:`register_map`.

    Attributes
    ----------
    offset
        (2,) the map frame is the world frame moved by this (m): world point p lies on map
        point p + offset.
    lag
        Sensor samples lag the truth by this many samples (negative: they lead).
    agreement
        Agreement at the optimum (fraction of sensor samples).
    agreement_unregistered
        Agreement at offset 0, lag 0.
    offsets
        (k,) the offsets searched along each axis (m).
    lags
        (l,) the lags searched.
    grid
        (l, k, k) agreement at every lag, dx, dy.
    """

    offset: NDArray[np.float64]
    lag: int
    agreement: float
    agreement_unregistered: float
    offsets: NDArray[np.float64]
    lags: NDArray[np.int64]
    grid: NDArray[np.float64]


def sensor_points(
    poses: NDArray[np.float64], forward: float, lateral: float
) -> NDArray[np.float64]:
    """(n, 2) world positions (m) of a sensor at ``(forward, lateral)`` (m, robot frame, left
    positive) for (n, 3) poses (x, y, θ) (:func:`pipeline.estimation.particle_filter.sensor_points`
    on rows)."""
    return sensor_points_of(poses.T, (forward, lateral)).T


class RegistrationProblem(NamedTuple):
    """What the map is registered against.

    Attributes
    ----------
    gmap
        The map.
    truth
        (n, 3) truth poses (world frame).
    white
        (n, k) thresholded sensor colours.
    forward, lateral
        Sensor positions (m, robot frame): one forward distance, one lateral per sensor.
    """

    gmap: GroundMap
    truth: NDArray[np.float64]
    white: NDArray[np.bool_]
    forward: float
    lateral: tuple[float, ...]


def agreement(problem: RegistrationProblem, *, offset: NDArray[np.float64], lag: int) -> float:
    """Fraction of (sample, sensor) pairs, sensor over the map, whose thresholded colour
    ``white[k, j]`` equals the map colour under sensor j at truth pose ``k − lag`` moved by
    ``offset`` into the map frame."""
    gmap, truth, white, forward, lateral = problem
    n = truth.shape[0]
    k = np.arange(max(0, lag), min(n, n + lag))
    hits = 0
    total = 0
    for j, lat in enumerate(lateral):
        pts = sensor_points(truth[k - lag], forward, lat) + offset
        col = gmap.colour_at(pts)
        ok = ~np.isnan(col)
        hits += int(np.count_nonzero((col[ok] > 0.5) == white[k[ok], j]))
        total += int(np.count_nonzero(ok))
    return hits / total if total else 0.0


def search_grid(
    search: RegistrationSpec, lag_min: int | None = None, lag_max: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The offsets (m, along each axis) and lags (samples) of a search: offsets every
    ``search.step`` up to ``search.max_offset``, lags ``lag_min`` … ``lag_max`` (default the
    search's own)."""
    m = round(search.max_offset / search.step)
    lo = search.lag_min if lag_min is None else lag_min
    hi = search.lag_max if lag_max is None else lag_max
    return (
        np.arange(-m, m + 1, dtype=float) * search.step,
        np.arange(lo, hi + 1, dtype=np.int64),
    )


def agreement_grid(
    problem: RegistrationProblem, offsets: NDArray[np.float64], lags: NDArray[np.int64]
) -> NDArray[np.float64]:
    """(l, k, k) :func:`agreement` at every lag of ``lags`` (samples) and offset ``(dx, dy)``
    of ``offsets × offsets`` (m); 0 where no sensor sample lies over the map."""
    gmap, truth, white, forward, lateral = problem
    grid = np.zeros((len(lags), len(offsets), len(offsets)))
    n = truth.shape[0]
    nx, ny = gmap.white.shape
    points = [sensor_points(truth, forward, lat) for lat in lateral]
    for a, lag in enumerate(lags):
        k = np.arange(max(0, int(lag)), min(n, n + int(lag)))
        pts = np.concatenate([p[k - lag] for p in points])
        obs = np.concatenate([white[k, j] for j in range(len(lateral))])
        # cell indices of every point under every offset, as GroundMap.colour_at computes them
        ix = np.floor((pts[None, :, 0] + offsets[:, None]) / gmap.cell).astype(np.int64)
        iy = np.floor((pts[None, :, 1] + offsets[:, None]) / gmap.cell).astype(np.int64)
        in_x, in_y = (ix >= 0) & (ix < nx), (iy >= 0) & (iy < ny)
        ix, iy = np.clip(ix, 0, nx - 1), np.clip(iy, 0, ny - 1)
        for b in range(len(offsets)):
            ok = in_x[b][None, :] & in_y
            same = gmap.white[ix[b][None, :], iy] == obs[None, :]
            total = np.count_nonzero(ok, axis=1)
            hits = np.count_nonzero(ok & same, axis=1)
            grid[a, b] = np.where(total > 0, hits / np.maximum(total, 1), 0.0)
    return grid


def best_offset(
    grid: NDArray[np.float64], offsets: NDArray[np.float64], lags: NDArray[np.int64]
) -> tuple[NDArray[np.float64], int, float]:
    """The offset (m), lag (samples) and agreement of the best cell of an agreement ``grid``
    (l, k, k); ties go to the smallest offset norm, then the smallest ``|lag|``."""
    norm = np.hypot(offsets[:, None], offsets[None, :])
    key = np.lexsort(
        (
            np.broadcast_to(np.abs(lags)[:, None, None], grid.shape).ravel(),
            np.broadcast_to(norm[None], grid.shape).ravel(),
            -grid.ravel(),
        )
    )
    ia, ib, ic = (int(v) for v in np.unravel_index(int(key[0]), grid.shape))
    return np.array([offsets[ib], offsets[ic]]), int(lags[ia]), float(grid[ia, ib, ic])


def register_map(problem: RegistrationProblem, search: RegistrationSpec) -> Registration:
    """The offset and lag of best agreement over the search grid (see the module docstring):
    offsets every ``search.step`` up to ``search.max_offset`` (m), lags ``search.lag_min`` …
    ``search.lag_max`` (samples)."""
    offsets, lags = search_grid(search)
    grid = agreement_grid(problem, offsets, lags)
    offset, lag, best = best_offset(grid, offsets, lags)
    return Registration(
        offset,
        lag,
        best,
        agreement(problem, offset=np.zeros(2), lag=0),
        offsets,
        lags,
        grid,
    )


def pooled_registration(
    grids: list[NDArray[np.float64]], offsets: NDArray[np.float64], lags: NDArray[np.int64]
) -> tuple[NDArray[np.float64], int, float]:
    """One offset (m) and lag (samples) for several runs of one set-up: the best cell of the
    mean of their agreement grids (each (l, k, k) over ``lags`` and ``offsets × offsets``), so
    each run counts once whatever its length; ties as :func:`best_offset`. Returns the offset,
    the lag and the mean agreement there. ``ValueError`` for no runs."""
    if not grids:
        raise ValueError("no calibration runs")
    return best_offset(np.mean(grids, axis=0), offsets, lags)


def offset_spread(
    grids: list[NDArray[np.float64]],
    offsets: NDArray[np.float64],
    lags: NDArray[np.int64],
    lag: int,
) -> NDArray[np.float64]:
    """The covariance (2, 2) (m²) of the map offset of a further run of the set-up about the
    pooled one: each calibration run's own best offset at the pooled ``lag`` (ties as
    :func:`best_offset`), their sample covariance ``S`` over the ``m`` runs, and the
    prediction covariance of one more run ``S (1 + 1/m)`` ((D.11) of docs/method/replay.md).
    Zero for fewer than two runs (no spread to estimate)."""
    m = len(grids)
    if m < 2:
        return np.zeros((2, 2))
    li = int(np.flatnonzero(lags == lag)[0])
    own = np.array([best_offset(g[li : li + 1], offsets, lags[li : li + 1])[0] for g in grids])
    return np.asarray(np.cov(own, rowvar=False) * (1.0 + 1.0 / m))


def initial_pose(truth: NDArray[np.float64], *, samples: int) -> NDArray[np.float64]:
    """Median of the first ``samples`` truth poses (heading unwrapped about the first)."""
    head = truth[:samples].copy()
    head[:, 2] = truth[0, 2] + np.remainder(head[:, 2] - truth[0, 2] + np.pi, 2 * np.pi) - np.pi
    return np.asarray(np.median(head, axis=0), dtype=np.float64)


def align_odometry(
    odometry: NDArray[np.float64], start: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The odometry trajectory moved rigidly so that its first pose is ``start`` (world)."""
    dth = start[2] - odometry[0, 2]
    c, s = np.cos(dth), np.sin(dth)
    rel = odometry[:, :2] - odometry[0, :2]
    xy = np.column_stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]])
    return np.column_stack([xy + start[:2], odometry[:, 2] + dth])
