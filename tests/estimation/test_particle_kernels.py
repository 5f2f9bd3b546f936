"""The particle filter's compiled motion and weight updates against its numpy forms, and the
bounds of the likelihoods they compute."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.estimation import particle_filter as pf

CELL = 0.03
OFFSET = np.array([0.011, -0.007])  # map frame = world frame + offset
OFFSETS = np.array([[0.072, 0.011], [0.072, -0.011]])


def cloud(seed: int, n: int = 3000) -> tuple[pf.CellMap, pf.Particles]:
    """A random floor of 14 × 12 cells and particles over it and a cell or two past it."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    white = rng.random((14, 12)) > 0.5
    state = np.stack(
        [
            rng.uniform(-0.1, 0.5, n),
            rng.uniform(-0.1, 0.45, n),
            rng.uniform(-8.0, 8.0, n),  # unwrapped, as the filter keeps it
            1.0 + 0.03 * rng.standard_normal(n),
            1.0 + 0.03 * rng.standard_normal(n),
        ]
    )
    return pf.CellMap(white, CELL, OFFSET), pf.Particles(state, rng.normal(0.0, 1.0, n))


def twin(p: pf.Particles) -> pf.Particles:
    return pf.Particles(p.state.copy(), p.log_weight.copy())


@pytest.mark.parametrize("seed", [1, 2])
def test_compiled_predict_is_the_numpy_one(seed: int) -> None:
    _, a = cloud(seed)
    b = twin(a)
    model = pf.ParticleModel()
    for d_l, d_r, dt in ((0.004, 0.0052, 0.1), (-0.003, 0.003, 0.1), (0.0, 0.0, 0.3)):
        ga = np.random.default_rng(np.random.SeedSequence(seed + 10))
        gb = np.random.default_rng(np.random.SeedSequence(seed + 10))
        pf.predict(a, ga, model, d_l, d_r, dt, 0.095, compiled=True)
        pf.predict(b, gb, model, d_l, d_r, dt, 0.095, compiled=False)
        np.testing.assert_allclose(a.state, b.state, rtol=0.0, atol=1e-14)
        assert ga.random() == gb.random()  # the same draws


@pytest.mark.parametrize("seed", [3, 4])
def test_compiled_colour_weights_are_the_numpy_ones(seed: int) -> None:
    cmap, a = cloud(seed)
    model = pf.ParticleModel(colour_miss=0.4)
    for expected in ([1, 0], [0, -1], [-1, 1], [-1, -1]):
        want = np.asarray(expected, dtype=np.int8)
        x, y = twin(a), twin(a)
        mx = pf.weigh_colours(x, cmap, model, OFFSETS, want, compiled=True)
        my = pf.weigh_colours(y, cmap, model, OFFSETS, want, compiled=False)
        np.testing.assert_allclose(x.log_weight, y.log_weight, rtol=0.0, atol=1e-12)
        assert mx == pytest.approx(my, abs=1e-12)
        # a particle is weighed down once per sensor off the expected colour, never up
        gain = x.log_weight - a.log_weight  # up to the renormalisation, the same for all
        steps = (gain - gain.max()) / np.log(model.colour_miss)
        assert steps == pytest.approx(np.round(steps), abs=1e-9)
        steps = np.round(steps)
        assert steps.min() == 0 and steps.max() <= np.count_nonzero(want >= 0)


@pytest.mark.parametrize("seed", [3, 4])
def test_the_mean_colour_likelihood_is_the_weighted_mean_of_the_factors(seed: int) -> None:
    """(D.10): the value the tracking cloud's alarm reads, ``log Σ w_i miss^{m_i}`` under the
    weights before, in both forms; a cloud on one point gets ``miss^m`` exactly."""
    cmap, a = cloud(seed)
    model = pf.ParticleModel(colour_miss=0.5)
    want = np.array([1, 0], dtype=np.int8)
    w = a.weights()
    miss = np.zeros(len(a))
    for j in range(2):
        col = pf.colours(cmap, pf.sensor_points(a.state, (OFFSETS[j, 0], OFFSETS[j, 1])))
        miss += col != want[j]
    expect = float(np.log(np.sum(w * model.colour_miss**miss)))
    for compiled in (True, False):
        got = pf.weigh_colours(twin(a), cmap, model, OFFSETS, want, compiled=compiled)
        assert got == pytest.approx(expect, abs=1e-12)
    # every particle at one pose: the mean is miss to the number of sensors wrong there
    one = pf.Particles(np.repeat(a.state[:, :1], 50, axis=1), np.zeros(50))
    for compiled in (True, False):
        got = pf.weigh_colours(twin(one), cmap, model, OFFSETS, want, compiled=compiled)
        assert got == pytest.approx(miss[0] * np.log(model.colour_miss), abs=1e-12)


@pytest.mark.parametrize("seed", [5, 6])
def test_compiled_crossing_weights_are_the_numpy_ones(seed: int) -> None:
    cmap, a = cloud(seed)
    model = pf.ParticleModel(hit_sigma=0.006, outlier=0.2, direction_tolerance=0.1)
    for velocity in ((0.004, 0.0003), (-0.002, 0.003), (0.0, 0.0)):
        for white in (True, False):
            for off in ((0.072, 0.011), (0.072, -0.011)):
                x, y = twin(a), twin(a)
                vb = np.asarray(velocity)
                mx = pf.weigh_crossing(x, cmap, model, off, vb, white, compiled=True)
                my = pf.weigh_crossing(y, cmap, model, off, vb, white, compiled=False)
                np.testing.assert_allclose(x.log_weight, y.log_weight, rtol=0.0, atol=1e-12)
                assert mx == pytest.approx(my, abs=1e-12)


def test_crossing_likelihood_is_one_on_a_beam_and_the_outlier_far_from_every_beam() -> None:
    from pipeline.estimation import particle_kernels as pk

    white = np.zeros((6, 6), dtype=bool)
    white[3:, :] = True  # one vertical beam at map x = 3 c, normal +x into white
    cmap = pf.CellMap(white, CELL, np.zeros(2))
    nx, ny = cmap.grid.shape
    # sensor at the robot's centre, robot heading +x, sensor moving forward
    xs = np.array([3 * CELL, 3 * CELL + 0.004, 1.5 * CELL, 3 * CELL, 9 * CELL])
    heading = [0.0, 0.0, 0.0, np.pi, 0.0]
    state = np.stack([xs, np.full(5, 2.5 * CELL), heading, np.ones(5), np.ones(5)])
    eps, sigma = 0.25, 0.004

    def lik(white_entered: bool, moving: bool) -> np.ndarray:
        return np.exp(
            pk.crossing_log_likelihood(
                state, cmap.vertical.ravel(), cmap.horizontal.ravel(), nx, ny, pf.PAD,
                CELL, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, moving, white_entered, 0.1, sigma, eps,
            )
        )  # fmt: skip

    got = lik(True, True)
    assert got[0] == pytest.approx(1.0)  # on the beam, crossing it into white
    assert got[1] == pytest.approx(eps + (1 - eps) * np.exp(-0.5 * (0.004 / sigma) ** 2))
    assert got[2] == pytest.approx(eps)  # 1.5 cells from the beam: none within a cell
    assert got[3] == pytest.approx(eps)  # on it, but moving into black
    assert got[4] == pytest.approx(eps)  # off the map by more than a cell
    assert lik(False, True)[3] == pytest.approx(1.0)  # moving -x: entered black
    assert lik(False, False)[0] == pytest.approx(1.0)  # standing: either way


@pytest.mark.parametrize("seed", [7, 8])
def test_compiled_estimate_and_weighing_are_the_numpy_ones(seed: int) -> None:
    _, a = cloud(seed)
    a.state[2, :100] = np.pi - 0.01  # headings across the ±π cut
    a.state[2, 100:200] = -np.pi + 0.01
    x, y = pf.estimate(a, compiled=True), pf.estimate(a, compiled=False)
    np.testing.assert_allclose(x.mean, y.mean, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(x.covariance, y.covariance, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(x.scales, y.scales, rtol=0.0, atol=1e-12)
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    lik = np.log(rng.uniform(0.01, 1.0, len(a)))
    b, c = twin(a), twin(a)
    mb = pf._weigh(b, lik, compiled=True)
    mc = pf._weigh(c, lik, compiled=False)
    assert mb == pytest.approx(mc, abs=1e-12)
    np.testing.assert_allclose(b.log_weight, c.log_weight, rtol=0.0, atol=1e-12)
    assert b.ess() == pytest.approx(c.ess(), rel=1e-12)
    assert 1.0 <= b.ess() <= len(b)
