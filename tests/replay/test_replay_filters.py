"""Replay's filters are the simulation's: a recorded run is advanced by each filter's own
definition (:class:`~pipeline.estimation.filter_definition.SingleRun`), the same as the
simulation's numpy form on the same odometry and crossings; the terms only a recorded run's
noise model has are those of the matrix form; and a filter added in one module and one registry
line (:mod:`tests.estimation.toy_filter`) runs in a replay of a shipped run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.estimation import registry
from pipeline.estimation.batched import EstimatorModel
from pipeline.estimation.filter_definition import DefinedFilter, SingleRun
from pipeline.estimation.odometry_filters import line_measurement
from pipeline.estimation.pose_filters import POSE_FILTER
from pipeline.estimation.self_calibrating import SELF_CALIBRATING, initial_state
from pipeline.io.robot_logs import read_log
from pipeline.replay.estimator_kinds import definition_of
from pipeline.replay.run import replay
from pipeline.stages.replay import calibration_of

from ..estimation.toy_filter import EXTRA_HEADING_VARIANCE, ToyEKF, registered
from .conftest import load_quick, tracking_only

#: The simulation's model (no per-second wheel term, no ratio random walk).
MODEL = EstimatorModel(
    axle_length=0.053,
    wheel_variance=4e-6,
    calibrating_wheel_variance=1e-6,
    wheel_scale_sigma=0.0146,
    axle_scale_sigma=0.0566,
    heading_variance=2.5e-3,
    untuned_wheel_variance=2e-6,
)

#: The shipped filters with a definition (the registry's, without the re-planning ones).
SHIPPED = [
    e.name
    for e in registry.ENTRIES
    if issubclass(e.batched, DefinedFilter) and "definition" in vars(e.batched)
]


def test_every_shipped_filter_is_replayed_by_its_definition() -> None:
    assert SHIPPED == ["odometry-only", "beam-updates", "beam-updates-untuned", "self-calibrating"]
    for name in SHIPPED:
        assert definition_of(name) is registry.estimator(name).batched.definition  # type: ignore[attr-defined]
    with pytest.raises(ValueError, match="unknown condition"):
        definition_of("no-such-filter")


@pytest.mark.parametrize("name", SHIPPED)
def test_the_replay_form_is_the_numpy_form_on_the_same_inputs(name: str) -> None:
    """Three seeds of the numpy form (seeds as the trailing axis) and three recorded runs of the
    replay form from the same poses, through the same odometry and, for a filter that updates,
    the same crossing (each run's own measurement of it): the same bits."""
    cls = registry.estimator(name).batched
    poses = np.array([[0.10, -0.20, 0.7], [0.30, 0.05, -2.1], [-0.4, 0.25, 3.0]])
    P0 = np.diag([1e-5, 2e-5, 3e-4])
    batched = cls(MODEL, poses, P0)
    assert isinstance(batched, DefinedFilter)
    runs = [
        SingleRun.initial(cls.definition, batched.own_model(MODEL), p, P0)  # type: ignore[attr-defined]
        for p in poses
    ]
    rng = np.random.default_rng(np.random.SeedSequence(4))
    normal, c, offset, r = np.array([0.6, 0.8]), 0.05, (0.032, -0.011), 1.6e-5
    idx = np.arange(3)
    for step in range(40):
        dl, dr = rng.uniform(0.0005, 0.002, 3), rng.uniform(0.0005, 0.002, 3)
        batched.predict(dl, dr)
        for i, run in enumerate(runs):
            run.predict(float(dl[i]), float(dr[i]), 0.032)
        if batched.uses_detections and step % 10 == 9:
            hs, Hs = zip(*(line_measurement(run.x, normal, c, offset) for run in runs), strict=True)
            nu, S = batched.update(idx, np.zeros(3), np.array(hs), np.array(Hs), np.full(3, r))
            for i, run in enumerate(runs):
                assert run.update(0.0, hs[i], Hs[i], r) == (nu[i], S[i])
        for i, run in enumerate(runs):
            assert np.array_equal(run.x, batched.state[i]), (step, i)
            assert np.array_equal(run.P, batched.covariance[i]), (step, i)
            assert np.array_equal(
                run.motion, [batched.motion(idx).ds[i], batched.motion(idx).dth[i]]
            )


def _matrix_prediction(
    s: np.ndarray, P: np.ndarray, dl: float, dr: float, dt: float, m: EstimatorModel
) -> tuple[np.ndarray, np.ndarray]:
    """The prediction with a recorded run's noise as matrices: ``F P Fᵀ + G W Gᵀ + Q``, W the
    wheel variances ``q |d| + q_t Δt`` (q the pose filter's or the ratios' filter's), the
    heading random walk on Δθ and ``Q = q_k |Δs| I`` on the ratios."""
    n = s.shape[0]
    kl, kr, kb = (s[3], s[4], s[5]) if n == 6 else (1.0, 1.0, 1.0)
    L = m.axle_length
    q = m.calibrating_wheel_variance if n == 6 else m.wheel_variance
    ds, dth = 0.5 * (kl * dl + kr * dr), (kr * dr - kl * dl) / (kb * L)
    th = s[2] + 0.5 * dth
    c, sn = np.cos(th), np.sin(th)
    M = np.array([[c, -0.5 * ds * sn], [sn, 0.5 * ds * c], [0.0, 1.0]])
    F = np.eye(n)
    F[0, 2], F[1, 2] = -ds * sn, ds * c
    if n == 6:
        F[:3, 3:] = M @ np.array(
            [[0.5 * dl, 0.5 * dr, 0.0], [-dl / (kb * L), dr / (kb * L), -dth / kb]]
        )
    G = M @ np.array([[0.5 * kl, 0.5 * kr], [-kl / (kb * L), kr / (kb * L)]])
    W = np.diag([q * abs(dl), q * abs(dr)]) + m.wheel_variance_per_second * dt * np.eye(2)
    Q = np.zeros((n, n))
    Q[:3, :3] = G @ W @ G.T
    if n == 3:
        Q[:3, :3] += np.outer(M[:, 1], M[:, 1]) * m.heading_variance * 0.5 * (abs(dl) + abs(dr))
    else:
        Q[3:, 3:] = np.eye(3) * m.scale_variance * abs(ds)
    new = s.copy()
    new[:3] += [ds * c, ds * sn, dth]
    return new, F @ P @ F.T + Q


@pytest.mark.parametrize("definition", [POSE_FILTER, SELF_CALIBRATING], ids=lambda d: d.name)
def test_a_recorded_runs_noise_terms_are_those_of_the_matrix_form(definition: object) -> None:
    """The per-second wheel variance ``q_t Δt`` and the ratios' random walk ``q_k |Δs|`` (zero
    in the simulation) as the replay form adds them: the matrix form to rounding, and each term
    changes the prediction."""
    assert definition is POSE_FILTER or definition is SELF_CALIBRATING
    model = dataclasses.replace(MODEL, wheel_variance_per_second=1e-6, scale_variance=1e-6)
    s0, P0 = initial_state(model, np.array([0.2, -0.1, 0.4]), np.diag([1e-5, 2e-5, 3e-4]))
    s, P = s0[0][: definition.n], P0[: definition.n, : definition.n]
    if definition.n == 6:
        s = s * np.array([1, 1, 1, 0.98, 1.03, 1.05])
    for dl, dr, dt in [(0.0013, 0.0019, 0.032), (0.0, 0.0, 0.5), (-0.002, 0.003, 0.1)]:
        run = SingleRun(definition, model, s, P)
        run.predict(dl, dr, dt)
        expect_s, expect_P = _matrix_prediction(s, P, dl, dr, dt, model)
        assert np.allclose(run.x, expect_s, rtol=0, atol=1e-15)
        assert np.allclose(run.P, expect_P, rtol=1e-12, atol=1e-20)
        for term in ("wheel_variance_per_second", "scale_variance"):
            without = SingleRun(definition, dataclasses.replace(model, **{term: 0.0}), s, P)
            without.predict(dl, dr, dt)
            # the random walk is per metre: none on a step without travel
            changes = term == "wheel_variance_per_second" or (definition.n == 6 and dl + dr != 0)
            assert np.array_equal(without.P, run.P) != changes, term
        s, P = run.x, run.P


def test_the_toy_filter_runs_in_a_replay(monkeypatch: pytest.MonkeyPatch) -> None:
    """random_1 replayed through beam-updates and the toy filter under the same noise model:
    until the first detection the two estimates are the same and the toy's heading variance
    is beam-updates' plus :data:`EXTRA_HEADING_VARIANCE` per prediction; its larger heading
    variance then makes every accepted crossing's innovation variance larger, and the
    estimates part."""
    ds, gmap = load_quick("random_1")
    ds = tracking_only(ds)
    beam = next(e for e in ds.estimators if e.name == "beam-updates")
    toy = dataclasses.replace(beam, name="toy", kind=ToyEKF.name)
    with registered(monkeypatch):
        result = replay(
            dataclasses.replace(ds, estimators=(beam, toy)),
            read_log(ds.log),
            gmap,
            calibration_of(ds),
        )
    runs = {r.run.name: r.run for r in result.estimators}
    b, t = runs["beam-updates"], runs["toy"]
    assert t.kind == ToyEKF.name
    first = int(np.searchsorted(result.log.t, result.det_time.min(), side="left"))
    assert first > 10
    k = np.arange(first)  # samples before the first detection: k predictions each
    assert np.array_equal(t.states[:first], b.states[:first])
    assert np.allclose(
        t.variances[:first, 2] - b.variances[:first, 2], k * EXTRA_HEADING_VARIANCE, rtol=1e-9
    )
    both = (t.outcomes.status == 1) & (b.outcomes.status == 1)
    assert both.sum() > 20
    assert np.all(t.outcomes.innovation_var[both] > b.outcomes.innovation_var[both])
    assert np.all(t.variances[1:, 2] > b.variances[1:, 2])
    assert not np.allclose(t.states, b.states, rtol=0, atol=1e-6)
