"""Global localisation from anonymous beam crossings on a cell map: a particle filter.

A robot that has lost its pose (it was carried elsewhere, or its filter diverged) can find it
again from the crossings alone. The floor is a grid of black and white square cells of side
``c`` (m); every edge between two cells of different colour is a beam, anonymous, whose unit
normal points into the white cell. A ground sensor at ``(f, l)`` in the robot frame (f
forward, l to the left, m) reports when it changes colour and which colour it entered. This
module estimates the pose ``(x, y, θ)`` (m, m, rad, world frame) from those reports and the
wheel odometry, with the particles in numpy arrays (no loop over particles).

**State.** Each particle is ``(x, y, θ, k_l, k_r)``: a pose and its own left and right wheel
scale ratios (true over nominal travel), drawn once around 1 and kept through resampling, so
that a systematic wheel error of a few per cent is carried by the particles that have it
right instead of by extra noise.

**Motion.** Each step's odometry wheel travels ``d_l, d_r`` (m) become ``k d + ε`` per wheel,
``ε ~ N(0, q_d |d| + q_t Δt)``, drawn per particle, then the midpoint motion model of
:func:`pipeline.estimation.odometry_filters.predict`.

**Crossing likelihood.** A report "sensor j entered white (black)" weights each particle by

    L = ε + (1 − ε) exp(−d² / 2σ²),

where ``d`` (m) is the distance from the particle's sensor point to the nearest beam the
sensor can have crossed that way: a boundary whose normal agrees with the sensor's motion
when it entered white, disagrees when it entered black (up to a tolerance angle past
perpendicular). ``σ`` is the crossing point's spread, ``ε`` the probability that a report is
not a crossing of a mapped boundary at all (noisy traces, map errors).

**Colour likelihood.** Between reports a sensor stays on the colour it last entered: that is
what the reports say, not an extra sensor. Every ``spacing`` metres of odometry travel each
particle whose sensor is on the other colour (or off the map) is weighted by ``miss``.

**Initialisation** (global, on the first report after the start): the sensor point is drawn
uniformly on the map's beams, across the beam with spread ``σ``, and the heading uniformly
among those for which the sensor's motion crosses that beam the reported way; the robot pose
follows from the sensor offset. This is the posterior after that report under a uniform prior
over the map and the headings (up to the outlier term), sampled directly instead of through
weights, which would need far more particles.

**Resampling** (systematic) happens when the effective sample size falls below half the
particle count; the new count is a fixed number per occupied cell of a coarse pose grid,
between a floor and the initial count (a simplified KLD-sampling, Fox 2003), so the filter
slims down once it has converged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Cell padding of the colour grid (cells off the map read "outside").
_PAD = 2
#: Grid of the simplified KLD-sampling: position bin (m) and heading bin (rad).
BIN_POSITION = 0.02
BIN_HEADING = 2 * np.pi / 36
_HEADING_BINS = 36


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
        g = np.full((nx + 2 * _PAD, ny + 2 * _PAD), -1, dtype=np.int8)
        g[_PAD : nx + _PAD, _PAD : ny + _PAD] = self.white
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
        i = fi.astype(np.int64) + _PAD
        j = fj.astype(np.int64) + _PAD
        ic = np.clip(i, 1, nx - 2)
        jc = np.clip(j, 1, ny - 2)
        return ic * ny + jc, qx - fi, qy - fj, (ic != i) | (jc != j)


@dataclass(frozen=True)
class ParticleModel:
    """The particle filter's models and sizes.

    Attributes
    ----------
    particles
        Particles drawn at initialisation (and the most ever kept).
    min_particles
        Fewest particles kept after resampling.
    per_bin
        Particles per occupied pose bin (2 cm, 2 cm, 10°) after resampling.
    wheel_variance_per_metre, wheel_variance_per_second
        ``q_d`` (m² per m of the wheel's travel) and ``q_t`` (m² per s) of the per-particle
        wheel noise.
    scale_sigma
        Standard deviation of the particles' wheel scale ratios around 1.
    hit_sigma
        ``σ`` (m): spread of the crossing point across the beam.
    outlier
        ``ε``: probability that a report is not the crossing of a mapped boundary.
    colour_miss
        Weight of a particle whose sensor is on the wrong colour (per colour check).
    colour_spacing
        Odometry travel (m) between colour checks.
    direction_tolerance
        Angle (rad) past perpendicular by which the sensor's motion may point against the
        crossing direction its colour change implies.
    """

    particles: int = 50000
    min_particles: int = 2000
    per_bin: int = 50
    wheel_variance_per_metre: float = 1e-4
    wheel_variance_per_second: float = 1e-6
    scale_sigma: float = 0.03
    hit_sigma: float = 0.005
    outlier: float = 0.1
    colour_miss: float = 0.3
    colour_spacing: float = 0.01
    direction_tolerance: float = 0.1


@dataclass
class Particles:
    """A weighted particle set.

    Attributes
    ----------
    state
        (5, N) rows ``x, y`` (m, world frame), ``θ`` (rad, not wrapped), ``k_l, k_r``
        (ratios); one contiguous row per quantity.
    log_weight
        (N,) unnormalised log weights.
    """

    state: Array
    log_weight: Array

    def __len__(self) -> int:
        return int(self.state.shape[1])

    def weights(self) -> Array:
        """(N,) normalised weights."""
        w = np.exp(self.log_weight - self.log_weight.max())
        return np.asarray(w / w.sum())

    def ess(self) -> float:
        """Effective sample size ``1 / Σ w²``."""
        w = self.weights()
        return float(1.0 / np.sum(w * w))


def sensor_points(state: Array, offset: tuple[float, float]) -> Array:
    """(2, N) world positions (m) of the sensor at ``offset = (f, l)`` (m, robot frame, l to
    the left) for the states ``state`` (≥3, N) whose first rows are x, y (m) and θ (rad):
    ``(x + f cos θ − l sin θ, y + f sin θ + l cos θ)``."""
    f, lat = offset
    c, s = np.cos(state[2]), np.sin(state[2])
    return np.stack([state[0] + f * c - lat * s, state[1] + f * s + lat * c])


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


def initialise(
    rng: np.random.Generator,
    model: ParticleModel,
    p0: Array,
    p1: Array,
    normal: Array,
    offset: tuple[float, float],
    velocity_body: Array,
    entered_white: bool,
) -> Particles:
    """Particles drawn from the posterior after one report under a uniform prior (see the
    module docstring).

    Parameters
    ----------
    rng
        The random generator (the only source of randomness).
    model
        Sizes and noise (``particles``, ``hit_sigma``, ``direction_tolerance``,
        ``scale_sigma`` are used).
    p0, p1, normal
        (m, 2) the map's beams in the world frame (m) and their unit normals into white.
    offset
        ``(f, l)`` of the sensor that reported (m, robot frame).
    velocity_body
        (2,) its displacement in the robot frame over the step (m): fixes which headings
        cross a beam the reported way.
    entered_white
        The colour it entered.
    """
    n = model.particles
    seg = rng.integers(0, len(p0), size=n)
    u = rng.random(n)
    across = rng.normal(0.0, model.hit_sigma, size=n)
    point = p0[seg] + u[:, None] * (p1[seg] - p0[seg]) + across[:, None] * normal[seg]
    vb = np.asarray(velocity_body, dtype=float)
    if float(np.hypot(vb[0], vb[1])) < 1e-12:
        theta = rng.uniform(-np.pi, np.pi, size=n)
    else:
        sign = 1.0 if entered_white else -1.0
        toward = np.arctan2(sign * normal[seg, 1], sign * normal[seg, 0])
        half = 0.5 * np.pi + model.direction_tolerance
        theta = toward + rng.uniform(-half, half, size=n) - np.arctan2(vb[1], vb[0])
    theta = np.remainder(theta + np.pi, 2 * np.pi) - np.pi
    f, lat = offset
    c, s = np.cos(theta), np.sin(theta)
    state = np.stack(
        [
            point[:, 0] - (f * c - lat * s),
            point[:, 1] - (f * s + lat * c),
            theta,
            1.0 + model.scale_sigma * rng.standard_normal(n),
            1.0 + model.scale_sigma * rng.standard_normal(n),
        ]
    )
    return Particles(state, np.zeros(n))


def predict(
    pf: Particles,
    rng: np.random.Generator,
    model: ParticleModel,
    d_l: float,
    d_r: float,
    dt: float,
    axle: float,
) -> None:
    """Move every particle by one odometry step (in place; see the module docstring).

    ``d_l, d_r``: odometry wheel travels (m); ``dt``: duration (s); ``axle``: nominal axle (m).
    """
    n = len(pf)
    st = pf.state
    var_l = model.wheel_variance_per_metre * abs(d_l) + model.wheel_variance_per_second * dt
    var_r = model.wheel_variance_per_metre * abs(d_r) + model.wheel_variance_per_second * dt
    wl = st[3] * d_l + np.sqrt(var_l) * rng.standard_normal(n)
    wr = st[4] * d_r + np.sqrt(var_r) * rng.standard_normal(n)
    ds = 0.5 * (wl + wr)
    dth = (wr - wl) / axle
    th_m = st[2] + 0.5 * dth
    st[0] += ds * np.cos(th_m)
    st[1] += ds * np.sin(th_m)
    st[2] += dth  # not wrapped here: every use of θ is periodic or wraps it


def weigh_crossing(
    pf: Particles,
    cmap: CellMap,
    model: ParticleModel,
    offset: tuple[float, float],
    velocity_body: Array,
    entered_white: bool,
) -> float:
    """Weight the particles by one report (in place). Returns the log of the weighted mean
    likelihood: how well the set as a whole explains the report."""
    pts = sensor_points(pf.state, offset)
    dirs = sensor_directions(pf.state, velocity_body)
    d = boundary_distance(cmap, pts, dirs, entered_white, model.direction_tolerance)
    lik = model.outlier + (1.0 - model.outlier) * np.exp(-0.5 * (d / model.hit_sigma) ** 2)
    return _weigh(pf, np.log(lik))


def weigh_colours(
    pf: Particles,
    cmap: CellMap,
    model: ParticleModel,
    offsets: Array,
    expected: NDArray[np.int8],
) -> float:
    """Weight the particles by the colour each sensor is on (in place): ``expected[j]`` is 1
    (white) or 0 (black) for the sensor at ``offsets[j]``, or −1 (unknown, skipped). Returns
    the log of the weighted mean likelihood."""
    log_lik = np.zeros(len(pf))
    miss = float(np.log(model.colour_miss))
    for j, want in enumerate(expected):
        if want < 0:
            continue
        off = (float(offsets[j, 0]), float(offsets[j, 1]))
        col = colours(cmap, sensor_points(pf.state, off))
        log_lik += np.where(col == want, 0.0, miss)
    return _weigh(pf, log_lik)


def _weigh(pf: Particles, log_lik: Array) -> float:
    w = pf.weights()
    m = float(log_lik.max())
    mean = float(np.log(np.sum(w * np.exp(log_lik - m)))) + m
    pf.log_weight = pf.log_weight + log_lik
    pf.log_weight -= pf.log_weight.max()
    return mean


def resample(pf: Particles, rng: np.random.Generator, model: ParticleModel) -> Particles:
    """Systematic resampling to a count set by the occupied pose bins (see the module
    docstring); the new particles have equal weights."""
    w = pf.weights()
    st = pf.state[:, w > 1e-3 / len(pf)]
    ix = np.clip(np.floor(st[0] / BIN_POSITION).astype(np.int64) + 64, 0, 511)
    iy = np.clip(np.floor(st[1] / BIN_POSITION).astype(np.int64) + 64, 0, 511)
    ih = np.floor((st[2] + np.pi) / BIN_HEADING).astype(np.int64) % _HEADING_BINS
    occupied = int(np.count_nonzero(np.bincount((ix * 512 + iy) * _HEADING_BINS + ih)))
    n = int(np.clip(occupied * model.per_bin, model.min_particles, model.particles))
    cum = np.cumsum(w)
    cum[-1] = 1.0
    idx = np.searchsorted(cum, (rng.random() + np.arange(n)) / n, side="left")
    return Particles(np.ascontiguousarray(pf.state[:, idx]), np.zeros(n))


@dataclass(frozen=True)
class PoseEstimate:
    """The particle set summarised: weighted mean pose ``(x, y, θ)`` (m, m, rad; circular
    mean of θ), its covariance (3, 3) (heading deviations wrapped), and the mean wheel scale
    ratios ``(k_l, k_r)``."""

    mean: Array
    covariance: Array
    scales: Array

    @property
    def position_sigma(self) -> float:
        """Square root of the largest eigenvalue of the position covariance (m)."""
        return float(np.sqrt(max(np.linalg.eigvalsh(self.covariance[:2, :2])[-1], 0.0)))

    @property
    def heading_sigma(self) -> float:
        """Standard deviation of the heading (rad)."""
        return float(np.sqrt(max(self.covariance[2, 2], 0.0)))


def estimate(pf: Particles) -> PoseEstimate:
    """Weighted mean and covariance of the particle poses."""
    w = pf.weights()
    st = pf.state
    th = float(np.arctan2(_wsum(w, np.sin(st[2])), _wsum(w, np.cos(st[2]))))
    mean = np.array([_wsum(w, st[0]), _wsum(w, st[1]), th])
    dev = (
        st[0] - mean[0],
        st[1] - mean[1],
        np.remainder(st[2] - th + np.pi, 2 * np.pi) - np.pi,
    )
    cov = np.empty((3, 3))
    for a in range(3):
        wa = w * dev[a]
        for b in range(a, 3):
            cov[a, b] = cov[b, a] = _wsum(wa, dev[b])
    return PoseEstimate(mean, cov, np.array([_wsum(w, st[3]), _wsum(w, st[4])]))


def _wsum(a: Array, b: Array) -> float:
    """``Σ a_i b_i`` without BLAS (whose threads cost more than they gain on shared cores)."""
    return float(np.einsum("i,i->", a, b))
