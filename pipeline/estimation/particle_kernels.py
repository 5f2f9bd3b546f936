"""Compiled loops (numba) of the particle filter's motion and weight updates, one pass over
the particles each: :func:`pipeline.estimation.particle_filter.predict`,
:func:`~pipeline.estimation.particle_filter.weigh_colours` and
:func:`~pipeline.estimation.particle_filter.weigh_crossing`.

Each computes, per particle, what the numpy form of :mod:`pipeline.estimation.cell_map` and
:mod:`pipeline.estimation.particle_filter` computes with whole-array operations, in the same
order of operations, so the two agree to the rounding of ``sin``, ``cos`` and ``exp`` (numpy's
and the C library's may differ in the last bit). The random numbers are drawn by the caller
from its generator, in the order the numpy form draws them, so both forms see the same noise.
:mod:`pipeline.estimation.particle_filter` imports this module on its first update, so
importing the filter, the replay or the command line does not import numba.

Cell lookups follow :meth:`pipeline.estimation.cell_map.CellMap.cells`: the padded tables
(``grid``, ``vertical``, ``horizontal``, (nx, ny) int8, raveled), the cell of a world point
``p`` at ``floor((p + offset) / c) + pad``, clipped to ``[1, n − 2]``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from ..numba_cache import use_numba_cache

Array = NDArray[np.float64]

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

_jit = numba.njit(cache=True, error_model="numpy")
_inline = numba.njit(cache=True, inline="always", error_model="numpy")


@_jit
def predict(
    state: Array,
    noise_l: Array,
    noise_r: Array,
    d_l: float,
    d_r: float,
    sd_l: float,
    sd_r: float,
    axle: float,
) -> None:
    """Move every particle (columns of ``state``, (5, N): x, y, θ, k_l, k_r) in place by the
    wheel travels ``k d + sd·noise`` (m; ``noise`` (N,) standard normal per wheel) and the
    midpoint rule; θ is not wrapped."""
    n = state.shape[1]
    for i in range(n):
        wl = state[3, i] * d_l + sd_l * noise_l[i]
        wr = state[4, i] * d_r + sd_r * noise_r[i]
        ds = 0.5 * (wl + wr)
        dth = (wr - wl) / axle
        th_m = state[2, i] + 0.5 * dth
        state[0, i] += ds * math.cos(th_m)
        state[1, i] += ds * math.sin(th_m)
        state[2, i] += dth


@_inline
def _cell(
    px: float, py: float, ox: float, oy: float, cell: float, nx: int, ny: int, pad: int
) -> tuple[int, float, float, bool]:
    """Flat padded index of the cell under world point ``(px, py)``, the fractions of the
    point inside it along x and y, and whether the index was clipped."""
    qx = (px + ox) / cell
    qy = (py + oy) / cell
    fi = math.floor(qx)
    fj = math.floor(qy)
    i = int(fi) + pad
    j = int(fj) + pad
    ic = min(max(i, 1), nx - 2)
    jc = min(max(j, 1), ny - 2)
    return ic * ny + jc, qx - fi, qy - fj, (ic != i) or (jc != j)


@_jit
def colour_log_likelihood(
    state: Array,
    grid: NDArray[np.int8],
    nx: int,
    ny: int,
    pad: int,
    cell: float,
    ox: float,
    oy: float,
    offsets: Array,
    expected: NDArray[np.int8],
    log_miss: float,
) -> Array:
    """(N,) the log likelihood of the colours ``expected`` (per sensor: 1 white, 0 black, −1
    skipped) for each particle: ``log_miss`` per sensor whose point (``offsets`` (k, 2), robot
    frame, m) lies on another colour or off the map. ``grid`` is the raveled padded colour
    table."""
    n = state.shape[1]
    out = np.zeros(n)
    for i in range(n):
        c = math.cos(state[2, i])
        s = math.sin(state[2, i])
        acc = 0.0
        for k in range(offsets.shape[0]):
            want = expected[k]
            if want < 0:
                continue
            f = offsets[k, 0]
            lat = offsets[k, 1]
            px = state[0, i] + f * c - lat * s
            py = state[1, i] + f * s + lat * c
            idx, _, _, _ = _cell(px, py, ox, oy, cell, nx, ny, pad)
            acc += log_miss if grid[idx] != want else 0.0
        out[i] = acc
    return out


#: Added to the squared distance of a beam the sensor cannot have crossed: larger than any
#: real one (at most a few cells squared), so that ``min`` skips it without a branch.
_EXCLUDED = 1e30


@_inline
def _nearest_on(
    table: NDArray[np.int8],
    idx: int,
    across: float,
    along: float,
    step_line: int,
    step_along: int,
    d: float,
    sign: float,
    lim: float,
    still: bool,
    best: float,
) -> float:
    """``best`` lowered to the squared distance (in cells) to the nearest beam of ``table``
    on the cell's two lines across ``across``, over the three cells along them, that the
    sensor moving with component ``d`` across them can have crossed the reported way (an
    excluded beam adds :data:`_EXCLUDED`: no branch on the table's contents)."""
    a2 = (across * across, (1.0 - across) ** 2)
    b2 = (along * along, 0.0, (1.0 - along) ** 2)
    for la in range(2):
        line = la * step_line
        for lb in range(3):
            code = table[idx + (line + (lb - 1) * step_along)]
            ok = (code != 0) & ((sign * code * d >= lim) | still)
            best = min(best, (a2[la] + b2[lb]) + (0.0 if ok else _EXCLUDED))
    return best


@_jit
def crossing_log_likelihood(
    state: Array,
    vertical: NDArray[np.int8],
    horizontal: NDArray[np.int8],
    nx: int,
    ny: int,
    pad: int,
    cell: float,
    ox: float,
    oy: float,
    f: float,
    lat: float,
    ux: float,
    uy: float,
    moving: bool,
    entered_white: bool,
    tolerance: float,
    sigma: float,
    outlier: float,
) -> Array:
    """(N,) ``log(ε + (1 − ε) exp(−d²/2σ²))`` per particle, ``d`` (m) the distance of
    :func:`pipeline.estimation.cell_map.boundary_distance` from the sensor at ``(f, lat)``
    (m, robot frame) moving along the body-frame unit vector ``(ux, uy)`` (any direction when
    not ``moving``) to the nearest beam it can have crossed into the colour it entered.
    ``vertical``, ``horizontal``: the raveled padded beam tables."""
    n = state.shape[1]
    out = np.empty(n)
    lim = -math.sin(tolerance)
    sign = 1.0 if entered_white else -1.0
    still = not moving
    for i in range(n):
        c = math.cos(state[2, i])
        s = math.sin(state[2, i])
        px = state[0, i] + f * c - lat * s
        py = state[1, i] + f * s + lat * c
        dx = c * ux - s * uy if moving else 0.0
        dy = s * ux + c * uy if moving else 0.0
        idx, fx, fy, far = _cell(px, py, ox, oy, cell, nx, ny, pad)
        best = np.inf
        best = _nearest_on(vertical, idx, fx, fy, ny, 1, dx, sign, lim, still, best)
        best = _nearest_on(horizontal, idx, fy, fx, 1, ny, dy, sign, lim, still, best)
        if far or best >= _EXCLUDED:
            best = np.inf
        d = math.sqrt(best) * cell
        out[i] = math.log(outlier + (1.0 - outlier) * math.exp(-0.5 * (d / sigma) ** 2))
    return out


@_jit
def reweigh(log_weight: Array, log_lik: Array) -> tuple[float, float]:
    """Add ``log_lik`` to ``log_weight`` (both (N,)) and shift the result so that its largest
    element is 0 (in place). Returns the log of the mean likelihood under the weights before
    (``log Σ w_i L_i``, the ``w`` normalized) and the effective sample size ``1 / Σ w_i²`` of
    the weights after."""
    n = log_weight.shape[0]
    w_max = -np.inf
    l_max = -np.inf
    for i in range(n):
        w_max = max(w_max, log_weight[i])
        l_max = max(l_max, log_lik[i])
    w_sum = 0.0
    wl_sum = 0.0
    for i in range(n):
        w = math.exp(log_weight[i] - w_max)
        w_sum += w
        wl_sum += w * math.exp(log_lik[i] - l_max)
    mean = math.log(wl_sum / w_sum) + l_max
    top = -np.inf
    for i in range(n):
        log_weight[i] += log_lik[i]
        top = max(top, log_weight[i])
    s1 = 0.0
    s2 = 0.0
    for i in range(n):
        log_weight[i] -= top
        w = math.exp(log_weight[i])
        s1 += w
        s2 += w * w
    return mean, s1 * s1 / s2


@_jit
def moments(state: Array, log_weight: Array) -> tuple[Array, Array, Array]:
    """The weighted mean pose ``(x, y, θ)`` (θ the circular mean), the (3, 3) covariance
    about it (heading deviations wrapped to ``[−π, π)``) and the mean scale ratios, of the
    particles ``state`` (5, N) with unnormalized ``log_weight`` (N,)."""
    n = state.shape[1]
    top = -np.inf
    for i in range(n):
        top = max(top, log_weight[i])
    w = np.empty(n)
    total = 0.0
    for i in range(n):
        w[i] = math.exp(log_weight[i] - top)
        total += w[i]
    sx = sy = ss = sc = sl = sr = 0.0
    for i in range(n):
        wi = w[i] / total
        w[i] = wi
        sx += wi * state[0, i]
        sy += wi * state[1, i]
        ss += wi * math.sin(state[2, i])
        sc += wi * math.cos(state[2, i])
        sl += wi * state[3, i]
        sr += wi * state[4, i]
    th = math.atan2(ss, sc)
    mean = np.array([sx, sy, th])
    cov = np.zeros((3, 3))
    two_pi = 2.0 * math.pi
    for i in range(n):
        a = state[0, i] - sx
        b = state[1, i] - sy
        c = (state[2, i] - th + math.pi) % two_pi - math.pi
        wi = w[i]
        cov[0, 0] += wi * a * a
        cov[0, 1] += wi * a * b
        cov[0, 2] += wi * a * c
        cov[1, 1] += wi * b * b
        cov[1, 2] += wi * b * c
        cov[2, 2] += wi * c * c
    cov[1, 0] = cov[0, 1]
    cov[2, 0] = cov[0, 2]
    cov[2, 1] = cov[1, 2]
    return mean, cov, np.array([sl, sr])
