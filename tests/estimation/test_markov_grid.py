"""The Markov grid: motion update against the closed form and against its scipy form, sensor
update against Bayes' rule and its numpy form, normalization and mass conservation, and
convergence on a synthetic run."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from pipeline.estimation import markov_grid as mg

SMALL = mg.MarkovModel(headings=4, resolution=0.01)


def _peak(model: mg.MarkovModel, shape: tuple[int, int], i: int, j: int, k: int) -> np.ndarray:
    P = np.zeros((model.headings, *shape))
    P[i, j, k] = 1.0
    return P


def test_a_single_peak_moves_and_blurs_as_the_closed_form() -> None:
    model = mg.MarkovModel(headings=8, resolution=0.01)
    P = _peak(model, (30, 30), 0, 10, 10)
    dx, dy = 0.052, 0.0  # m, robot frame
    out = mg.move(P, dx, dy, 0.0, model)
    th = mg.headings_of(model)[0]  # 22.5°
    wx = (math.cos(th) * dx) / model.resolution
    wy = (math.sin(th) * dx) / model.resolution
    sigma = (model.alpha_xy * dx + model.resolution / 2) / model.resolution
    sigma_th = 0.5  # half a heading cell, in cells
    # heading: the kernel N(m; 0, 1/2) over m = -r..r, normalized
    r = math.floor(sigma_th * math.sqrt(-2 * math.log(model.max_prob_error))) + 1
    m = np.arange(-r, r + 1)
    wt = np.exp(-0.5 * (m / sigma_th) ** 2)
    wt /= wt.sum()
    for mi, w in zip(m, wt, strict=True):
        layer = out[mi % model.headings]
        assert math.isclose(layer.sum(), w, rel_tol=1e-9)
        jj, kk = np.meshgrid(np.arange(30), np.arange(30), indexing="ij")
        mx = float((layer * jj).sum() / layer.sum())
        my = float((layer * kk).sum() / layer.sum())
        vx = float((layer * (jj - mx) ** 2).sum() / layer.sum())
        assert abs(mx - (10 + wx)) < 1e-3  # a sampled, truncated Gaussian
        assert abs(my - (10 + wy)) < 1e-3
        # the sampled Gaussian's variance is near σ² (a discretized kernel)
        assert abs(vx - sigma**2) < 0.05 * sigma**2 + 0.02


def test_the_heading_shift_wraps() -> None:
    model = SMALL
    P = _peak(model, (20, 20), 3, 10, 10)
    out = mg.move(P, 0.0, 0.0, model.heading_step, model)
    assert np.argmax(out.sum(axis=(1, 2))) == 0


def test_the_sensor_update_is_bayes_rule_on_a_tiny_map() -> None:
    model = mg.MarkovModel(headings=2, resolution=0.01, sigma_obs=0.3)
    grey = np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    offsets = np.array([[0.0, 0.0]])  # the sensor at the robot's centre
    tables = mg.sensor_tables(grey, offsets, model)
    rng = np.random.default_rng(1)
    prior = rng.random((2, 3, 3))
    prior /= prior.sum()
    z = 0.8
    post = mg.observe(prior, tables, np.array([z]), model)
    like = np.exp(-0.5 * ((z - grey) / 0.3) ** 2)
    expected = prior * like[None]
    expected /= expected.sum()
    np.testing.assert_allclose(post, expected, rtol=1e-12)


def test_off_the_map_reads_the_least_likelihood_and_uniform_is_mixed() -> None:
    model = mg.MarkovModel(headings=1, resolution=0.01, sigma_obs=0.5, prob_uniform=0.2)
    grey = np.array([[0.0, 1.0]])
    tables = mg.sensor_tables(grey, np.array([[0.0, -0.01]]), model)  # θ = π: one cell along +y
    assert np.isnan(tables.grey[0, 0, 0, 1]) and tables.grey[0, 0, 0, 0] == 1.0
    prior = np.full((1, 1, 2), 0.5)
    post = mg.observe(prior, tables, np.array([1.0]), model)
    least = math.exp(-0.5 * (1 / 0.5) ** 2)
    a, b = 1.0, least  # cell 0 reads white (matches), cell 1 off the map
    np.testing.assert_allclose(post[0, 0], 0.8 * np.array([a, b]) / (a + b) + 0.1)
    assert math.isclose(post.sum(), 1.0)


@settings(max_examples=25, deadline=None)
@given(
    dx=st.floats(-0.03, 0.03),
    dy=st.floats(-0.03, 0.03),
    dth=st.floats(-1.0, 1.0),
    seed=st.integers(0, 10_000),
)
def test_motion_conserves_mass_away_from_the_edges(
    dx: float, dy: float, dth: float, seed: int
) -> None:
    model = SMALL
    P = np.zeros((4, 40, 40))
    rng = np.random.default_rng(seed)
    P[:, 15:25, 15:25] = rng.random((4, 10, 10))
    P /= P.sum()
    out = mg.move(P, dx, dy, dth, model)
    assert math.isclose(out.sum(), 1.0, rel_tol=1e-9)
    assert np.all(out >= 0)


def test_an_estimate_is_the_peak_cell_with_its_confidence() -> None:
    model = mg.MarkovModel(headings=36)
    P = np.full((36, 20, 20), 1e-6)
    P[5, 7, 9] = 1.0
    e = mg.estimate(P, model)
    np.testing.assert_allclose(e.pose, [0.075, 0.095, 5.5 * model.heading_step])
    window = 3 * 7 * 7 * 1e-6 - 1e-6 + 1.0
    assert math.isclose(e.confidence, window / P.sum())


def test_the_grid_localizes_a_synthetic_robot_from_an_unknown_start() -> None:
    model = mg.MarkovModel(headings=12, sigma_obs=0.3)
    rng = np.random.default_rng(3)
    white = rng.random((10, 10)) > 0.5
    grey = mg.grey_grid(white, 0.03, 0.01)
    offsets = np.array([[0.072, 0.011], [0.072, -0.011]])
    tables = mg.sensor_tables(grey, offsets, model)
    P = mg.uniform(model, grey.shape)
    x, y, th = 0.06, 0.10, mg.headings_of(model)[1]
    step = 0.01
    for _ in range(15):
        x, y = x + step * math.cos(th), y + step * math.sin(th)
        P = mg.move(P, step, 0.0, 0.0, model)
        z = []
        for f, lat in offsets:
            sx = x + math.cos(th) * f - math.sin(th) * lat
            sy = y + math.sin(th) * f + math.cos(th) * lat
            z.append(grey[int(sx / 0.01), int(sy / 0.01)])
        P = mg.observe(P, tables, np.array(z), model)
    e = mg.estimate(P, model)
    assert math.hypot(e.pose[0] - x, e.pose[1] - y) < 0.02
    assert abs(e.pose[2] - th) < 1e-9


def test_two_sensors_multiply_their_likelihoods() -> None:
    model = mg.MarkovModel(headings=4, resolution=0.01, sigma_obs=0.4)
    rng = np.random.default_rng(5)
    grey = np.round(rng.random((6, 6)), 1)  # grey levels, not only black and white
    offsets = np.array([[0.02, 0.01], [0.02, -0.01]])
    tables = mg.sensor_tables(grey, offsets, model)
    prior = rng.random((4, 6, 6))
    prior /= prior.sum()
    z = np.array([0.3, 0.9])
    least = math.exp(-0.5 * ((grey.max() - grey.min()) / 0.4) ** 2)
    like = np.ones_like(prior)
    for s in range(2):
        g = tables.grey[s]
        like *= np.where(
            np.isfinite(g), np.exp(-0.5 * ((z[s] - np.nan_to_num(g)) / 0.4) ** 2), least
        )
    expected = prior * like / (prior * like).sum()
    np.testing.assert_allclose(mg.observe(prior, tables, z, model), expected, rtol=1e-12)


# The scipy and numpy forms the compiled loops replaced, as reference: one convolve1d per
# heading and axis, the heading blur by shifted slices, the sensor update by fancy indexing.


def _kernel_reference(shift: float, sigma: float, max_prob_error: float) -> tuple[int, np.ndarray]:
    n = int(np.round(shift))
    r = math.floor(sigma * math.sqrt(-2.0 * math.log(max_prob_error))) + 1
    m = np.arange(-r, r + 1, dtype=float)
    w = np.exp(-0.5 * ((m - (shift - n)) / sigma) ** 2)
    return n - r, w / w.sum()


def _shift_add_reference(src: np.ndarray, start: int, w: np.ndarray, axis: int) -> np.ndarray:
    reach = max(abs(start), abs(start + len(w) - 1))
    full = np.zeros(2 * reach + 1)
    full[start + reach : start + reach + len(w)] = w
    return np.asarray(ndimage.convolve1d(src, full, axis=axis, mode="constant", cval=0.0))


def move_reference(
    P: np.ndarray, dx: float, dy: float, dtheta: float, model: mg.MarkovModel
) -> np.ndarray:
    h, H = model.resolution, model.headings
    e_xy = (model.alpha_xy * math.hypot(dx, dy) + h / 2.0) / h
    e_th = (model.alpha_theta * abs(dtheta) + model.heading_step / 2.0) / model.heading_step
    moved = np.empty_like(P)
    for i, t in enumerate(mg.headings_of(model)):
        wx = (math.cos(t) * dx - math.sin(t) * dy) / h
        wy = (math.sin(t) * dx + math.cos(t) * dy) / h
        sx, kx = _kernel_reference(wx, e_xy, model.max_prob_error)
        sy, ky = _kernel_reference(wy, e_xy, model.max_prob_error)
        moved[i] = _shift_add_reference(_shift_add_reference(P[i], sx, kx, 0), sy, ky, 1)
    st_, kt = _kernel_reference(dtheta / model.heading_step, e_th, model.max_prob_error)
    out = np.zeros_like(P)
    for m, wm in enumerate(kt):
        sh = (st_ + m) % H
        out[sh:] += wm * moved[: H - sh]
        if sh:
            out[:sh] += wm * moved[H - sh :]
    return out


def observe_reference(
    P: np.ndarray, tables: mg.SensorTables, readings: np.ndarray, model: mg.MarkovModel
) -> np.ndarray:
    least = float(mg._gauss(np.asarray(tables.high), tables.low, model.sigma_obs))
    joint = np.ones(1)
    for z in readings:
        per_level = np.append(mg._gauss(tables.levels, float(z), model.sigma_obs), least)
        joint = np.outer(per_level, joint).ravel()
    out = P * joint[tables.index]
    u = model.prob_uniform
    return np.asarray(out * ((1.0 - u) / float(out.sum())) + u / out.size)


@settings(max_examples=60, deadline=None)
@given(
    headings=st.sampled_from([1, 2, 3, 4, 8, 36]),
    nx=st.integers(1, 30),
    ny=st.integers(1, 30),
    dx=st.floats(-0.15, 0.15) | st.just(0.0),
    dy=st.floats(-0.15, 0.15) | st.just(0.0),
    dth=st.floats(-7.0, 7.0) | st.just(0.0),
    alpha=st.floats(0.0, 0.5),
    seed=st.integers(0, 10_000),
)
def test_the_motion_update_is_its_scipy_form(
    headings: int, nx: int, ny: int, dx: float, dy: float, dth: float, alpha: float, seed: int
) -> None:
    """Random grids and increments: shifts off the map (their mass dropped), still robots (the
    symmetric kernels), turns of several heading cells either way and past 2π (the wrap)."""
    model = mg.MarkovModel(headings=headings, alpha_xy=alpha, alpha_theta=alpha)
    P = np.random.default_rng(seed).random((headings, nx, ny))
    expected = move_reference(P, dx, dy, dth, model)
    np.testing.assert_allclose(mg.move(P, dx, dy, dth, model), expected, rtol=1e-12, atol=0)


def test_a_peak_at_the_edge_loses_the_mass_moved_off_the_map() -> None:
    model = mg.MarkovModel(headings=4)
    P = _peak(model, (12, 12), 1, 11, 6)  # θ = 135°: +x of the robot is (−1, 1)/√2 on the map
    out = mg.move(P, -0.05, 0.0, 0.0, model)  # backwards: towards +x of the map, off it
    np.testing.assert_allclose(out, move_reference(P, -0.05, 0.0, 0.0, model), rtol=1e-12)
    assert 0.0 < out.sum() < 0.1
    gone = mg.move(P, -0.3, 0.0, 0.0, model)  # 30 cm: every term of every row off the map
    assert not gone.any() and not move_reference(P, -0.3, 0.0, 0.0, model).any()


def test_a_still_robot_only_blurs() -> None:
    """No motion: every kernel is centred and symmetric (scipy's symmetric sums)."""
    model = mg.MarkovModel(headings=8)
    P = np.random.default_rng(2).random((8, 9, 13))
    terms = mg.correlation_terms(*mg.kernels(np.zeros(8), 0.5, model.max_prob_error))
    assert terms.symmetric.all() and (terms.count == 3).all()  # r = 2: the centre and 2 pairs
    np.testing.assert_allclose(
        mg.move(P, 0.0, 0.0, 0.0, model), move_reference(P, 0.0, 0.0, 0.0, model), rtol=1e-12
    )


@settings(max_examples=40, deadline=None)
@given(
    headings=st.sampled_from([1, 4, 36]),
    nx=st.integers(1, 20),
    ny=st.integers(1, 20),
    sensors=st.integers(1, 3),
    prob_uniform=st.sampled_from([0.0, 0.1, 0.5]),
    seed=st.integers(0, 10_000),
)
def test_the_sensor_update_is_its_numpy_form(
    headings: int, nx: int, ny: int, sensors: int, prob_uniform: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    model = mg.MarkovModel(headings=headings, sigma_obs=0.4, prob_uniform=prob_uniform)
    grey = np.round(rng.random((nx, ny)), 1)
    tables = mg.sensor_tables(grey, rng.uniform(-0.04, 0.04, (sensors, 2)), model)
    P = rng.random((headings, nx, ny))
    z = rng.random(sensors)
    np.testing.assert_allclose(
        mg.observe(P, tables, z, model), observe_reference(P, tables, z, model), rtol=1e-12
    )
