"""Markov localization on a grid over x, y and heading: the dataset authors' dense Bayes filter
for a robot with ground sensors over a known floor (S. Wang et al., "Localization of
inexpensive robots with low-bandwidth sensors", DARS 2016, sec. 3; their code
``code/localize_with_cpt.pyx`` and ``code/test.py`` of ``epfl-mobots/thymio-ground-localisation``).

The probability ``P[i, j, k]`` is that of heading cell ``i`` (centre ``θ_i = (i + ½) 2π / H``)
and position cell ``(j, k)`` (centre ``((j + ½) h, (k + ½) h)`` in the map frame, ``h`` the grid
resolution), eq. (W.1) of docs/method/markov-grid.md. One step is a motion update, a shift and
a Gaussian blur of each heading's layer (W.2)-(W.4), then a sensor update, a Gaussian likelihood
of each sensor's reading given the grey level under it (W.5), normalized and mixed with a
uniform weight (W.6). The estimate is the centre of the grid's most probable cell (their paper:
"the coordinates of the cell of maximum probability"), with their self-confidence, the mass
near it (W.7).

Frames: the map frame (m), x along the image's first index; a sensor at ``(f, l)`` in the robot
frame (f forward, l to the left, m). Arrays in, arrays and frozen dataclasses out; the motion and
sensor updates run in compiled loops (:mod:`pipeline.estimation.markov_kernels`, numba, imported
on the first update) that add the same terms in the same order as the scipy and numpy forms they
replaced, so the grid's numbers are those forms' to the last bit (checked on x86-64).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: The authors' normalization of a raw ground-sensor reading to the map's grey scale:
#: ``(v − 60) / 690``, 0 on black and 1 on white (``normalize_sensor`` of their ``code/test.py``).
SENSOR_BLACK = 60.0
#: See :data:`SENSOR_BLACK`.
SENSOR_SPAN = 690.0


@dataclass(frozen=True)
class MarkovModel:
    """The grid's sizes and the authors' sensor and motion noise.

    Attributes
    ----------
    headings
        Heading cells ``H`` over 2π (their paper: 18 to 72; 36 recommended, sec. 4).
    resolution
        Position cell size ``h`` (m; their paper: 1 cm, sec. 3 "Implementations").
    sigma_obs
        σ of a sensor reading around the map's grey level (0-1 scale; their paper: 0.5 for
        binary patterns, sec. 3 "Observation model").
    alpha_xy, alpha_theta
        Relative translation and rotation error of the motion model (their paper: "in the
        order of 0.1", estimated by maximum likelihood, sec. 4; ``--alpha_xy``,
        ``--alpha_theta`` defaults of ``code/test.py``).
    prob_uniform
        Weight of the uniform distribution mixed in after each sensor update (their paper:
        about 0.1 on the run with kidnappings; ``code/test.py`` default 0).
    max_prob_error
        A motion kernel stops where its density falls below this fraction of its peak
        (``--max_prob_error`` default of ``code/test.py``).
    confidence_xy, confidence_heading
        The self-confidence counts the mass within this distance (m) and heading (rad) of the
        estimate (their paper: 3 cm and 10°, sec. 3 "Self confidence").
    """

    headings: int = 36
    resolution: float = 0.01
    sigma_obs: float = 0.5
    alpha_xy: float = 0.1
    alpha_theta: float = 0.1
    prob_uniform: float = 0.0
    max_prob_error: float = 0.01
    confidence_xy: float = 0.03
    confidence_heading: float = math.radians(10.0)

    @property
    def heading_step(self) -> float:
        """Width of a heading cell (rad)."""
        return 2.0 * math.pi / self.headings


@dataclass(frozen=True)
class GridEstimate:
    """The grid's estimate.

    Attributes
    ----------
    pose
        (3,) centre of the most probable cell: x, y (m, map frame), θ (rad, in [0, 2π)).
    confidence
        Mass within the confidence window of it, (W.7).
    variance
        (3,) the marginal variances of x and y (m²) and the circular variance of θ
        (``−2 ln R``, R the mean resultant length; rad²).
    """

    pose: Array
    confidence: float
    variance: Array


def headings_of(model: MarkovModel) -> Array:
    """(H,) heading-cell centres ``θ_i = (i + ½) 2π / H`` (rad), (W.1)."""
    return np.asarray((np.arange(model.headings) + 0.5) * model.heading_step, dtype=float)


def uniform(model: MarkovModel, shape: tuple[int, int]) -> Array:
    """The unknown-start prior: (H, nx, ny) equal probabilities summing to 1."""
    full = (model.headings, *shape)
    return np.full(full, 1.0 / float(np.prod(full)))


def grey_grid(white: NDArray[np.bool_], cell: float, resolution: float) -> Array:
    """The floor's grey level (1 white, 0 black) on the position grid: each map cell of size
    ``cell`` (m) split into ``cell / resolution`` grid cells a side (a whole number).

    Raises
    ------
    ValueError
        When ``cell`` is not a whole multiple of ``resolution``.
    """
    ratio = cell / resolution
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6:
        raise ValueError(f"map cell {cell} m is not a whole number of {resolution} m grid cells")
    return np.kron(white.astype(float), np.ones((n, n)))


@dataclass(frozen=True)
class SensorTables:
    """The grey level under each sensor for every grid cell and the map's grey range.

    Attributes
    ----------
    grey
        (K, H, nx, ny) grey level under sensor ``s`` of a robot in cell ``(i, j, k)``, NaN off
        the map.
    low, high
        The least and largest grey level of the map (the off-map likelihood uses them).
    levels
        (L,) the map's distinct grey levels.
    index
        (H, nx, ny) index of the sensors' joint reading, ``Σ_s c_s (L + 1)^s`` with ``c_s``
        the level index under sensor ``s`` (``L``: off the map), so one table lookup gives the
        product of the sensors' likelihoods (the same numbers as evaluating them per cell); in
        the least unsigned integer type that holds ``(L + 1)^K − 1`` (uint8 for two sensors
        over a black-and-white map: less to read in each update).
    """

    grey: Array
    low: float
    high: float
    levels: Array
    index: NDArray[np.unsignedinteger[Any]]


def sensor_tables(grey: Array, offsets: Array, model: MarkovModel) -> SensorTables:
    """The grey level under each sensor for every grid cell, NaN off the map.

    The sensor of a robot at cell ``(j, k)`` with heading ``θ_i`` is at the cell's centre plus
    ``R(θ_i) (f, l)``; it reads the grid cell that point falls in (their ``apply_obs``).
    """
    nx, ny = grey.shape
    h = model.resolution
    th = headings_of(model)
    out = np.full((len(offsets), model.headings, nx, ny), np.nan)
    for s, (f, lat) in enumerate(np.asarray(offsets, dtype=float)):
        for i, t in enumerate(th):
            ox = math.floor(0.5 + (math.cos(t) * f - math.sin(t) * lat) / h)
            oy = math.floor(0.5 + (math.sin(t) * f + math.cos(t) * lat) / h)
            # out[s, i, j, k] = grey[j + ox, k + oy] where that is on the map
            j0, j1 = max(0, -ox), min(nx, nx - ox)
            k0, k1 = max(0, -oy), min(ny, ny - oy)
            if j0 < j1 and k0 < k1:
                out[s, i, j0:j1, k0:k1] = grey[j0 + ox : j1 + ox, k0 + oy : k1 + oy]
    levels = np.unique(grey)
    base = len(levels) + 1
    index = np.zeros(out.shape[1:], dtype=np.int64)
    for s in range(len(out)):
        on = np.isfinite(out[s])
        code = np.full(out.shape[1:], len(levels), dtype=np.int64)
        code[on] = np.searchsorted(levels, out[s][on])
        index += code * base**s
    compact = index.astype(np.min_scalar_type(base ** len(out) - 1))  # fewer bytes to read
    return SensorTables(out, float(np.min(grey)), float(np.max(grey)), levels, compact)


def normalized_reading(raw: Array) -> Array:
    """Raw ground-sensor readings on the map's grey scale, ``(v − 60) / 690``."""
    return (np.asarray(raw, dtype=float) - SENSOR_BLACK) / SENSOR_SPAN


def _gauss(x: Array, mean: float, sigma: float) -> Array:
    return np.asarray(np.exp(-0.5 * ((x - mean) / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi)))


def observe(P: Array, tables: SensorTables, readings: Array, model: MarkovModel) -> Array:
    """The sensor update (W.5)-(W.6): ``P`` times each sensor's likelihood
    ``N(z_s; g_s, σ_obs)`` of its reading ``z_s`` (grey scale) given the grey level ``g_s``
    under it; off the map the least likelihood the map allows, ``N(max g; min g, σ_obs)``;
    then normalized and mixed with ``prob_uniform`` of the uniform distribution.

    ``P`` (H, nx, ny), ``tables`` from :func:`sensor_tables`, ``readings`` (K,).
    """
    from . import markov_kernels  # compiled: numba is imported on the first update only

    least = float(_gauss(np.asarray(tables.high), tables.low, model.sigma_obs))
    joint = np.ones(1)
    for z in np.asarray(readings, dtype=float):
        per_level = np.append(_gauss(tables.levels, float(z), model.sigma_obs), least)
        joint = np.outer(per_level, joint).ravel()  # index Σ c_s (L + 1)^s, sensor 0 fastest
    src = np.ascontiguousarray(P, dtype=float)
    out = np.empty_like(src)
    markov_kernels.weigh(src, joint, np.ascontiguousarray(tables.index), out)
    total = float(out.sum())  # numpy's pairwise sum
    u = model.prob_uniform
    markov_kernels.scale_shift(out, (1.0 - u) / total, u / out.size)
    return out


def kernel(shift: float, sigma: float, max_prob_error: float) -> tuple[int, Array]:
    """A motion kernel in cells (W.3): the integer part ``n = round(shift)`` and weights at
    ``n + m`` for ``m = −r..r``, proportional to ``N(m; shift − n, σ)`` and summing to 1;
    ``r`` is the least ``m ≥ 1`` where ``N(m; 0, σ)`` falls below ``max_prob_error`` of its
    peak (the authors' truncation). Returns the first offset ``n − r`` and the weights."""
    starts, weights = kernels(np.array([shift]), sigma, max_prob_error)
    return int(starts[0]), weights[0]


def kernels(shifts: Array, sigma: float, max_prob_error: float) -> tuple[NDArray[np.int64], Array]:
    """:func:`kernel` for each of the (S,) ``shifts`` (cells) with one σ (cells): (S,) first
    offsets and (S, 2r + 1) weights, row ``s`` that of ``shifts[s]`` (each row evaluated and
    summed alone, so every row is the same number as one :func:`kernel`)."""
    shifts = np.asarray(shifts, dtype=float)
    n = np.round(shifts)
    frac = shifts - n
    r = math.floor(sigma * math.sqrt(-2.0 * math.log(max_prob_error))) + 1
    m = np.arange(-r, r + 1, dtype=float)
    w = np.exp(-0.5 * ((m - frac[:, None]) / sigma) ** 2)
    return n.astype(np.int64) - r, w / w.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class CorrelationTerms:
    """One-dimensional kernels as ordered sums (:func:`correlation_terms`): output cell ``u``
    of row ``s`` is ``Σ_t w[s, t] src[u + offset[s, t]]`` over ``t < count[s]``, added in
    order of ``t`` from zero, source cells off the grid zero. When ``symmetric[s]``, term 0 is
    the centre (offset 0; the sum starts at it) and every further term the pair of cells
    ``u ± offset[s, t]``, added before they are weighted.

    Attributes
    ----------
    offset
        (S, T) int source offsets (cells).
    weight
        (S, T) weights.
    count
        (S,) int terms in use.
    symmetric
        (S,) bool, see above.
    reach
        The largest ``|offset|`` in use (cells).
    """

    offset: NDArray[np.int64]
    weight: Array
    count: NDArray[np.int64]
    symmetric: NDArray[np.bool_]
    reach: int


def correlation_terms(starts: NDArray[np.int64], weights: Array) -> CorrelationTerms:
    """The shift-and-blur ``out[u] = Σ_m w[m] src[u − n₀ − m]`` of each row of :func:`kernels`
    (first offset ``n₀``, weights ``w``, ``m = 0..2r``) as the ordered sums of
    :class:`CorrelationTerms`, in the order ``scipy.ndimage.convolve1d`` adds the same terms
    (mode ``"constant"``, the kernel centred in ``2R + 1`` taps, ``R = max(|n₀|, |n₀ + 2r|)``),
    so that the compiled loops round as it does and the grid's numbers are those of the
    scipy form it replaced.

    scipy's ``correlate1d`` of the reversed taps sums ``src[u + j]`` over ``j = −R..R``: when
    the taps are symmetric (each pair within ``DBL_EPSILON``; here when ``n₀ = −r`` and the
    fraction of the shift is nil or nearly so: a robot standing still), the centre first and
    then the pairs ``u ± j`` for ``j = −R..−1``; otherwise the term ``j = R`` first and then
    ``j = −R..R − 1``. Tap ``j`` weighs ``w[m]`` with ``m = −n₀ − j``; the zero taps add exact
    zeros and are left out. (Its third case, antisymmetric taps, needs weights of opposite
    signs: these are all positive.)
    """
    L = weights.shape[1]
    r = (L - 1) // 2
    starts = np.asarray(starts, dtype=np.int64)
    reach = np.maximum(np.abs(starts), np.abs(starts + L - 1))
    descending = np.arange(L - 1, -1, -1)
    # j = R first when it is a tap (R = −n₀: the kernel's m = 0), then ascending j: descending m
    order = np.where(
        (reach == -starts)[:, None], np.concatenate(([0], descending[:-1])), descending
    )
    left = weights[:, r - 1 :: -1]  # w[r − l], l = 1..r (r ≥ 1)
    right = weights[:, r + 1 :]  # w[r + l]
    symmetric = (starts == -r) & np.all(np.abs(left - right) <= np.finfo(float).eps, axis=1)
    # symmetric: the centre m = r, then the pairs j = −r..−1, m = r − j = 2r..r + 1
    pairs = np.concatenate(([r], np.arange(2 * r, r, -1), np.arange(r)))
    order = np.where(symmetric[:, None], pairs, order)
    count = np.where(symmetric, r + 1, L).astype(np.int64)
    offset = -starts[:, None] - order
    used = np.arange(L) < count[:, None]
    return CorrelationTerms(
        offset,
        np.take_along_axis(weights, order, axis=1),
        count,
        symmetric,
        int(np.max(np.abs(offset[used]))),
    )


def move(P: Array, dx: float, dy: float, dtheta: float, model: MarkovModel) -> Array:
    """The motion update (W.2)-(W.4) by an odometry increment ``(dx, dy)`` (m, robot frame at
    the step's start) and ``dtheta`` (rad).

    Each heading layer ``i`` is shifted by ``R(θ_i) (dx, dy)`` (the paper's mean, eq. of sec. 3
    "Motion model") and blurred by an isotropic Gaussian of σ_xy = α_xy ‖(dx, dy)‖ + h/2; the
    heading by ``dtheta`` with σ_θ = α_θ |dθ| + Δθ/2 (half a cell each, the authors' code adds
    it "for sampling issues"). Mass moved off the map is dropped; headings wrap.

    The kernels are separable: layer ``i`` is blurred along x and then along y, and then layer
    ``o`` of the result is ``Σ_m κ_m`` times the blurred layer ``(o − n_θ − m) mod H`` (the
    heading kernel ``κ`` from offset ``n_θ``, (W.3)), by the compiled loops of
    :mod:`pipeline.estimation.markov_kernels` (the sums in the order of
    :func:`correlation_terms`). ``P`` (H, nx, ny); returns a new array.
    """
    from . import markov_kernels  # compiled: numba is imported on the first update only

    h = model.resolution
    H = model.headings
    e_xy = (model.alpha_xy * math.hypot(dx, dy) + h / 2.0) / h
    e_th = (model.alpha_theta * abs(dtheta) + model.heading_step / 2.0) / model.heading_step
    cs = [(math.cos(t), math.sin(t)) for t in headings_of(model)]
    wx = np.array([(c * dx - s * dy) / h for c, s in cs])
    wy = np.array([(s * dx + c * dy) / h for c, s in cs])
    ex = correlation_terms(*kernels(wx, e_xy, model.max_prob_error))
    ey = correlation_terms(*kernels(wy, e_xy, model.max_prob_error))
    st, kt = kernel(dtheta / model.heading_step, e_th, model.max_prob_error)
    src = np.ascontiguousarray(P, dtype=float)
    out = np.empty_like(src)
    markov_kernels.move_grid(
        src,
        ex.offset,
        ex.weight,
        ex.count,
        ex.symmetric,
        ey.offset,
        ey.weight,
        ey.count,
        ey.symmetric,
        ey.reach,
        (st + np.arange(len(kt), dtype=np.int64)) % H,
        kt,
        out,
    )
    return out


def estimate(P: Array, model: MarkovModel) -> GridEstimate:
    """The most probable cell's centre and the self-confidence (W.7): the mass of the cells
    within ``floor(confidence_xy / h)`` cells in x and y and ``floor(confidence_heading / Δθ)``
    headings of it (a square window, as the authors' ``estimate_state``), over the total."""
    H, nx, ny = P.shape
    h = model.resolution
    i, j, k = np.unravel_index(int(np.argmax(P)), P.shape)
    rxy = math.floor(model.confidence_xy / h + 1e-9)
    rth = math.floor(model.confidence_heading / model.heading_step + 1e-9)
    rows = np.arange(i - rth, i + rth + 1) % H
    window = P[rows][:, max(0, j - rxy) : j + rxy + 1, max(0, k - rxy) : k + rxy + 1]
    total = float(P.sum())
    th = headings_of(model)
    px = P.sum(axis=(0, 2)) / total
    py = P.sum(axis=(0, 1)) / total
    pt = P.sum(axis=(1, 2)) / total
    cx = (np.arange(nx) + 0.5) * h
    cy = (np.arange(ny) + 0.5) * h
    vx = float(px @ cx**2 - (px @ cx) ** 2)
    vy = float(py @ cy**2 - (py @ cy) ** 2)
    res = float(np.hypot(pt @ np.cos(th), pt @ np.sin(th)))
    vt = float(-2.0 * math.log(max(res, 1e-300)))
    return GridEstimate(
        np.array([(j + 0.5) * h, (k + 0.5) * h, float(th[i])]),
        float(window.sum()) / total,
        np.array([max(vx, 0.0), max(vy, 0.0), vt]),
    )
