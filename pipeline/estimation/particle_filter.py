"""Global localisation from anonymous beam crossings on a cell map: a particle filter.

A robot that has lost its pose (it was carried elsewhere, or its filter diverged) can find it
again from the crossings alone. The floor is a grid of black and white square cells of side
``c`` (m); every edge between two cells of different colour is a beam, anonymous, whose unit
normal points into the white cell. A ground sensor at ``(f, l)`` in the robot frame (f
forward, l to the left, m) reports when it changes colour and which colour it entered. This
module estimates the pose ``(x, y, θ)`` (m, m, rad, world frame) from those reports and the
wheel odometry, with the particles in numpy arrays. The motion and weight updates run as one
compiled pass over the particles each (:mod:`pipeline.estimation.particle_kernels`), or, with
``compiled=False``, as the whole-array numpy operations they were checked against.

**State.** Each particle is ``(x, y, θ, k_l, k_r)``: a pose and its own left and right wheel
scale ratios (true over nominal travel), drawn once around 1 and kept through resampling, so
that a systematic wheel error of a few per cent is carried by the particles that have it
right instead of by extra noise.

**Motion.** Each step's odometry wheel travels ``d_l, d_r`` (m) become ``k d + ε`` per wheel,
``ε ~ N(0, q_d |d| + q_t Δt)``, drawn per particle, then the midpoint motion model of the
filters (:func:`pipeline.estimation.self_calibrating.calibrating_predict`).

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
between a floor and ``particles`` (a simplified KLD-sampling, Fox 2003), so the filter
slims down once it has converged; a search may start with more (``initial_particles``), which
the first resampling brings down to at most ``particles``. Eqs. (D.6)-(D.7) of
docs/method/replay.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .cell_map import (
    PAD,
    CellMap,
    body_velocity,
    boundary_distance,
    colours,
    sensor_directions,
    sensor_points,
)
from .particle_estimate import PoseEstimate, estimate
from .particle_model import ParticleModel

Array = NDArray[np.float64]

#: Grid of the simplified KLD-sampling: position bin (m) and heading bin (rad).
BIN_POSITION = 0.02
BIN_HEADING = 2 * np.pi / 36
_HEADING_BINS = 36

__all__ = [
    "BIN_HEADING",
    "BIN_POSITION",
    "CellMap",
    "ParticleModel",
    "Particles",
    "PoseEstimate",
    "body_velocity",
    "boundary_distance",
    "colours",
    "estimate",
    "initialise",
    "predict",
    "resample",
    "sensor_directions",
    "sensor_points",
    "weigh_colours",
    "weigh_crossing",
]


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
    #: the effective sample size of ``log_weight``, when the last update computed it (None:
    #: :meth:`ess` computes it)
    ess_after: float | None = None

    def __len__(self) -> int:
        return int(self.state.shape[1])

    def weights(self) -> Array:
        """(N,) normalised weights."""
        w = np.exp(self.log_weight - self.log_weight.max())
        return np.asarray(w / w.sum())

    def ess(self) -> float:
        """Effective sample size ``1 / Σ w²``."""
        if self.ess_after is not None:
            return self.ess_after
        w = self.weights()
        return float(1.0 / np.sum(w * w))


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
        Sizes and noise (``particles`` or ``initial_particles``, ``hit_sigma``,
        ``direction_tolerance``, ``scale_sigma`` are used).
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
    n = max(model.particles, model.initial_particles)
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
    *,
    compiled: bool = True,
) -> None:
    """Move every particle by one odometry step (in place; see the module docstring).

    ``d_l, d_r``: odometry wheel travels (m); ``dt``: duration (s); ``axle``: nominal axle (m).
    ``compiled``: in one compiled pass (:mod:`pipeline.estimation.particle_kernels`), else with
    numpy; the same noise either way.
    """
    n = len(pf)
    st = pf.state
    var_l = model.wheel_variance_per_metre * abs(d_l) + model.wheel_variance_per_second * dt
    var_r = model.wheel_variance_per_metre * abs(d_r) + model.wheel_variance_per_second * dt
    noise_l = rng.standard_normal(n)
    noise_r = rng.standard_normal(n)
    if compiled:
        from . import particle_kernels  # compiled: numba is imported on the first update only

        particle_kernels.predict(
            st, noise_l, noise_r, d_l, d_r, float(np.sqrt(var_l)), float(np.sqrt(var_r)), axle
        )
        return
    wl = st[3] * d_l + np.sqrt(var_l) * noise_l
    wr = st[4] * d_r + np.sqrt(var_r) * noise_r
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
    *,
    compiled: bool = True,
) -> float:
    """Weight the particles by one report (in place). Returns the log of the weighted mean
    likelihood: how well the set as a whole explains the report. ``compiled``: the
    likelihoods in one compiled pass (:mod:`pipeline.estimation.particle_kernels`), else with
    numpy."""
    if compiled:
        from . import particle_kernels  # compiled: numba is imported on the first update only

        vb = np.asarray(velocity_body, dtype=float)
        speed = float(np.hypot(vb[0], vb[1]))
        moving = speed >= 1e-12
        u = vb / speed if moving else np.zeros(2)
        nx, ny = cmap.grid.shape
        return _weigh(
            pf,
            particle_kernels.crossing_log_likelihood(
                pf.state,
                cmap.vertical.ravel(),
                cmap.horizontal.ravel(),
                nx,
                ny,
                PAD,
                cmap.cell,
                float(cmap.offset[0]),
                float(cmap.offset[1]),
                float(offset[0]),
                float(offset[1]),
                float(u[0]),
                float(u[1]),
                moving,
                entered_white,
                model.direction_tolerance,
                model.hit_sigma,
                model.outlier,
            ),
        )
    pts = sensor_points(pf.state, offset)
    dirs = sensor_directions(pf.state, velocity_body)
    d = boundary_distance(cmap, pts, dirs, entered_white, model.direction_tolerance)
    lik = model.outlier + (1.0 - model.outlier) * np.exp(-0.5 * (d / model.hit_sigma) ** 2)
    return _weigh(pf, np.log(lik), compiled=False)


def weigh_colours(
    pf: Particles,
    cmap: CellMap,
    model: ParticleModel,
    offsets: Array,
    expected: NDArray[np.int8],
    *,
    compiled: bool = True,
) -> float:
    """Weight the particles by the colour each sensor is on (in place): ``expected[j]`` is 1
    (white) or 0 (black) for the sensor at ``offsets[j]``, or −1 (unknown, skipped). Returns
    the log of the weighted mean likelihood. ``compiled``: in one compiled pass
    (:mod:`pipeline.estimation.particle_kernels`), else with numpy."""
    miss = float(np.log(model.colour_miss))
    if compiled:
        from . import particle_kernels  # compiled: numba is imported on the first update only

        nx, ny = cmap.grid.shape
        return _weigh(
            pf,
            particle_kernels.colour_log_likelihood(
                pf.state,
                cmap.grid.ravel(),
                nx,
                ny,
                PAD,
                cmap.cell,
                float(cmap.offset[0]),
                float(cmap.offset[1]),
                np.ascontiguousarray(offsets, dtype=float),
                np.asarray(expected, dtype=np.int8),
                miss,
            ),
        )
    log_lik = np.zeros(len(pf))
    for j, want in enumerate(expected):
        if want < 0:
            continue
        off = (float(offsets[j, 0]), float(offsets[j, 1]))
        col = colours(cmap, sensor_points(pf.state, off))
        log_lik += np.where(col == want, 0.0, miss)
    return _weigh(pf, log_lik, compiled=False)


def _weigh(pf: Particles, log_lik: Array, *, compiled: bool = True) -> float:
    """Multiply the weights by ``exp(log_lik)`` (in place, the largest log weight shifted to
    0); the log of the mean likelihood under the weights before. ``compiled``: in one compiled
    pass, which also keeps the effective sample size (:attr:`Particles.ess_after`)."""
    if compiled:
        from . import particle_kernels  # compiled: numba is imported on the first update only

        log_weight = np.array(pf.log_weight, dtype=float)  # a fresh array, as numpy's form
        mean, ess = particle_kernels.reweigh(log_weight, np.asarray(log_lik, dtype=float))
        pf.log_weight = log_weight
        pf.ess_after = ess
        return float(mean)
    w = pf.weights()
    m = float(log_lik.max())
    mean = float(np.log(np.sum(w * np.exp(log_lik - m)))) + m
    pf.log_weight = pf.log_weight + log_lik
    pf.log_weight -= pf.log_weight.max()
    pf.ess_after = None
    return mean


def resample(pf: Particles, rng: np.random.Generator, model: ParticleModel) -> Particles:
    """Systematic resampling to a count set by the occupied pose bins (module docstring)."""
    w = pf.weights()
    st = pf.state[:, w > 1e-3 / len(pf)]
    ix = np.clip(np.floor(st[0] / BIN_POSITION).astype(np.int64) + 64, 0, 511)
    iy = np.clip(np.floor(st[1] / BIN_POSITION).astype(np.int64) + 64, 0, 511)
    ih = np.floor((st[2] + np.pi) / BIN_HEADING).astype(np.int64) % _HEADING_BINS
    occupied = len(np.unique((ix * 512 + iy) * _HEADING_BINS + ih))
    n = int(np.clip(occupied * model.per_bin, model.min_particles, model.particles))
    cum = np.cumsum(w)
    cum[-1] = 1.0
    idx = np.searchsorted(cum, (rng.random() + np.arange(n)) / n, side="left")
    return Particles(np.ascontiguousarray(pf.state[:, idx]), np.zeros(n))
