"""The pure core of the replay: map beams, hysteresis detections, registration, the
estimators' prediction and beam update, association."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.estimation.batched import EstimatorModel
from pipeline.estimation.filter_definition import FilterDefinition, SingleRun
from pipeline.estimation.kalman import eq7_update
from pipeline.estimation.odometry_filters import line_measurement, sensor_point, wheel_travels
from pipeline.estimation.pose_filters import POSE_FILTER
from pipeline.estimation.self_calibrating import SELF_CALIBRATING
from pipeline.replay.association import (
    ACCEPTED,
    AMBIGUOUS,
    NO_CANDIDATE,
    Association,
    associate,
)
from pipeline.replay.dataset_spec import RegistrationSpec
from pipeline.replay.detections import detect_all, detect_changes, hysteresis_colour
from pipeline.replay.groundmap import grid_from_cells
from pipeline.replay.registration import (
    RegistrationProblem,
    agreement,
    agreement_grid,
    align_odometry,
    offset_spread,
    pooled_registration,
    register_map,
    search_grid,
    sensor_points,
)

CHECKER = np.array([[True, False], [False, True]])


def test_beams_are_the_boundaries_between_colours_with_normals_into_white() -> None:
    g = grid_from_cells(CHECKER, 0.03)
    assert len(g.p0) == 4  # a 2 x 2 checkerboard: two inner lines, each of two segments
    for a, b, n in zip(g.p0, g.p1, g.normal, strict=True):
        mid = 0.5 * (a + b)
        inside = g.colour_at(np.array([mid + 0.001 * n, mid - 0.001 * n]))
        assert inside.tolist() == [1.0, 0.0]  # white on the side the normal points to
    uniform = grid_from_cells(np.ones((3, 3), dtype=bool), 0.03)
    assert len(uniform.p0) == 0
    assert np.isnan(g.colour_at(np.array([[-0.01, 0.01]]))[0])


def test_hysteresis_ignores_noise_between_thresholds_and_times_the_midpoint() -> None:
    v = np.array([60, 60, 300, 420, 300, 420, 800, 800, 380, 200, 60], dtype=float)
    assert hysteresis_colour(v, 250, 450).tolist() == [0, 0, 0, 0, 0, 0, 1, 1, 1, 0, 0]
    t = np.arange(len(v)) * 0.1
    times, white, samples = detect_changes(t, v, 250, 450)
    assert white.tolist() == [True, False] and samples.tolist() == [6, 9]
    # entering white (decided at sample 6): the trace last passed 350 between samples 4 (300)
    # and 5 (420), 5/12 of the way; entering black between samples 8 (380) and 9 (200)
    assert times[0] == pytest.approx(0.4 + 0.1 * 50 / 120)
    assert times[1] == pytest.approx(0.8 + 0.1 * 30 / 180)
    both = detect_all(t, np.column_stack([v, v[::-1]]), low=250, high=450)
    assert np.all(np.diff(both.time) >= 0) and sorted(both.sensor.tolist()) == [0, 0, 1, 1]


def test_registration_recovers_a_known_offset_and_lag() -> None:
    rng = np.random.default_rng(np.random.SeedSequence(14))
    g = grid_from_cells(rng.random((30, 30)) > 0.5, 0.03)
    n = 600
    t = np.arange(n) * 0.1
    truth = np.column_stack(
        [0.45 + 0.25 * np.cos(0.05 * t), 0.45 + 0.25 * np.sin(0.07 * t), 0.3 * t]
    )
    offset, lag, lat = np.array([0.0125, -0.02]), 2, (0.011, -0.011)
    white = np.zeros((n, 2), dtype=bool)
    for j, lt in enumerate(lat):
        col = g.colour_at(sensor_points(truth, 0.072, lt) + offset)
        white[lag:, j] = col[: n - lag] > 0.5  # sensors see the floor `lag` samples late
    reg = register_map(
        RegistrationProblem(g, truth, white, 0.072, lat),
        RegistrationSpec(max_offset=0.03, step=0.0025, lag_min=-3, lag_max=3),
    )
    assert reg.offset == pytest.approx(offset) and reg.lag == lag
    assert reg.agreement > 0.99 and reg.agreement_unregistered < 0.7


def _synthetic_run(
    seed: int, offset: tuple[float, float], lag: int, n: int = 300
) -> RegistrationProblem:
    """A run over a random 30 x 30 cell floor whose sensors see it moved by ``offset`` and
    ``lag`` samples late."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    g = grid_from_cells(np.random.default_rng(14).random((30, 30)) > 0.5, 0.03)
    t = np.arange(n) * 0.1
    c = rng.uniform(0.3, 0.6, 2)
    truth = np.column_stack(
        [c[0] + 0.2 * np.cos(0.05 * t), c[1] + 0.2 * np.sin(0.07 * t), rng.uniform(0, 6) + 0.3 * t]
    )
    lat = (0.011, -0.011)
    white = np.zeros((n, 2), dtype=bool)
    for j, lt in enumerate(lat):
        col = g.colour_at(sensor_points(truth, 0.072, lt) + np.array(offset))
        white[lag:, j] = col[: n - lag] > 0.5
    return RegistrationProblem(g, truth, white, 0.072, lat)


def test_the_agreement_grid_is_the_agreement_at_every_offset_and_lag() -> None:
    problem = _synthetic_run(3, (0.01, 0.005), 1, n=120)
    offsets, lags = search_grid(
        RegistrationSpec(max_offset=0.01, step=0.005, lag_min=-1, lag_max=2)
    )
    grid = agreement_grid(problem, offsets, lags)
    for a, lag in enumerate(lags):
        for b, dx in enumerate(offsets):
            for c, dy in enumerate(offsets):
                want = agreement(problem, offset=np.array([dx, dy]), lag=int(lag))
                assert grid[a, b, c] == want


def test_the_pooled_registration_counts_each_run_once() -> None:
    spec = RegistrationSpec(max_offset=0.02, step=0.005, lag_min=0, lag_max=2)
    offsets, lags = search_grid(spec)
    # two short runs of a set-up moved by (1, 0.5) cm, one long run of another moved by -1 cm
    runs = [_synthetic_run(1, (0.01, 0.005), 1), _synthetic_run(2, (0.01, 0.005), 1)]
    runs.append(_synthetic_run(4, (-0.01, -0.01), 2, n=900))
    grids = [agreement_grid(p, offsets, lags) for p in runs]
    offset, lag, mean = pooled_registration(grids, offsets, lags)
    assert offset == pytest.approx([0.01, 0.005]) and lag == 1  # two runs against one
    assert mean == pytest.approx(np.mean([g[1, 6, 5] for g in grids]))
    alone, lag_alone, best = pooled_registration(grids[2:], offsets, lags)
    assert alone == pytest.approx([-0.01, -0.01]) and lag_alone == 2 and best == 1.0
    with pytest.raises(ValueError, match="no calibration runs"):
        pooled_registration([], offsets, lags)


def test_the_offset_spread_is_the_prediction_covariance_of_the_runs_own_offsets() -> None:
    offsets = np.arange(-4, 5) * 0.005
    lags = np.array([0, 1])
    own = [(0.01, 0.0), (-0.005, 0.005), (0.0, -0.01), (0.02, 0.015)]
    grids = []
    for k, (dx, dy) in enumerate(own):
        g = np.full((2, 9, 9), 0.5)
        g[1, np.searchsorted(offsets, dx - 1e-9), np.searchsorted(offsets, dy - 1e-9)] = 0.9
        g[0, 8 - k, k] = 0.95  # a better cell at another lag: not the pooled lag's
        grids.append(g)
    want = np.cov(np.array(own), rowvar=False) * (1 + 1 / 4)
    assert offset_spread(grids, offsets, lags, 1) == pytest.approx(want)
    assert np.all(offset_spread(grids[:1], offsets, lags, 1) == 0.0)


def _predicted(
    definition: FilterDefinition,
    s: np.ndarray,
    P: np.ndarray,
    dl: float,
    dr: float,
    dt: float,
    model: EstimatorModel,
) -> tuple[np.ndarray, np.ndarray]:
    """One prediction of a recorded run by ``definition`` (the replay's form), on copies."""
    run = SingleRun(definition, model, s, P)
    run.predict(dl, dr, dt)
    return run.x, run.P


def test_wheel_travels_invert_the_midpoint_prediction() -> None:
    model = EstimatorModel(axle_length=0.095, wheel_variance=0.0)
    s, P = np.array([0.1, -0.2, 0.4]), np.zeros((3, 3))
    poses = [s]
    steps = [(0.01, 0.012), (-0.005, 0.004), (0.02, 0.02)]
    for dl, dr in steps:
        s, P = _predicted(POSE_FILTER, s, P, dl, dr, 0.1, model)
        poses.append(s)
    d_l, d_r, _ = wheel_travels(np.array(poses), 0.095)
    assert np.column_stack([d_l, d_r]) == pytest.approx(np.array(steps), abs=1e-12)
    moved = align_odometry(np.array(poses), np.array([1.0, 2.0, 0.0]))
    assert moved[0] == pytest.approx([1.0, 2.0, 0.0])
    assert np.hypot(*(moved[-1, :2] - moved[0, :2])) == pytest.approx(
        np.hypot(*(poses[-1][:2] - poses[0][:2]))
    )


def test_calibrating_prediction_jacobian_matches_finite_differences() -> None:
    s = np.array([0.3, 0.2, 0.7, 0.98, 1.03, 1.05])
    noisy = EstimatorModel(0.095, 1e-4, 1e-4, wheel_variance_per_second=1e-6, scale_variance=1e-6)
    quiet = EstimatorModel(0.095, 0.0)
    dl, dr = 0.012, 0.02

    def moved(state: np.ndarray) -> np.ndarray:
        return _predicted(SELF_CALIBRATING, state, np.zeros((6, 6)), dl, dr, 0.1, quiet)[0]

    new, Pn = _predicted(SELF_CALIBRATING, s, np.eye(6) * 1e-12, dl, dr, 0.1, noisy)
    F = np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-7
        F[:, j] = (moved(s + e) - moved(s - e)) / 2e-7
    P0 = np.diag([1e-4, 2e-4, 1e-3, 4e-4, 5e-4, 2e-3])
    _, P1 = _predicted(SELF_CALIBRATING, s, P0, dl, dr, 0.1, quiet)
    assert P1 == pytest.approx(F @ P0 @ F.T, rel=1e-6, abs=1e-14)
    # the true motion of the scaled wheels
    ds, dth = 0.5 * (0.98 * dl + 1.03 * dr), (1.03 * dr - 0.98 * dl) / (1.05 * 0.095)
    assert new[2] - s[2] == pytest.approx(dth) and np.hypot(*(new[:2] - s[:2])) == pytest.approx(ds)
    assert np.all(np.linalg.eigvalsh(Pn) > 0)


def _line_updated(
    s: np.ndarray, P: np.ndarray, nrm: np.ndarray, c: float, off: tuple[float, float], r: float
) -> tuple[np.ndarray, float]:
    """The pose filter's update of a recorded run by a crossing of the line ``nrm · p = c``:
    the state after it and the innovation."""
    run = SingleRun(POSE_FILTER, EstimatorModel(0.095, 0.0), s, P)
    h, H = line_measurement(s, nrm, c, off)
    nu, _ = run.update(0.0, h, H, r)
    return run.x, nu


def test_centre_sensor_update_is_eq7_and_offset_sensor_lands_on_the_line() -> None:
    q = np.array([0.2, 0.1, 0.5])
    sp2, sr2 = 4e-4, 0.25
    P = np.diag([sp2, sp2, 1e-9])
    nrm = np.array([0.6, 0.8])
    c = 0.3
    after, nu = _line_updated(q, P, nrm, c, (0.0, 0.0), sp2 * sr2)
    # eq. (7) with the line a x + b y + c' = 0, c' = −c
    expect = eq7_update(q[:2], np.array([nrm[0], nrm[1], -c]), sr2)
    assert after[:2] == pytest.approx(expect, abs=1e-12)
    assert nu == pytest.approx(c - nrm @ q[:2])
    off = (0.072, 0.011)
    s = np.array([0.2, 0.1, 0.5])
    P = np.diag([1e-4, 1e-4, 1e-4])
    tight, _ = _line_updated(s, P, nrm, c, off, 1e-12)
    p, _ = sensor_point(tight, off)
    assert nrm @ p == pytest.approx(c, abs=1e-6)  # the sensor point is on the line (to 2nd order)
    assert tight[2] != pytest.approx(s[2])  # and the heading moved too


def test_association_respects_the_colour_entered_and_the_gate() -> None:
    g = grid_from_cells(np.array([[False], [True], [False]]), 0.03)  # lines x = 0.03 and 0.06
    p0, p1, nrm = g.p0, g.p1, g.normal
    cov = np.eye(2) * 0.003**2
    moving_east = np.array([0.003, 0.0])

    def at(
        x: float,
        entered_white: bool,
        *,
        c: np.ndarray = cov,
        v: np.ndarray = moving_east,
        ambiguity: float = 0.0,
    ) -> Association:
        return associate(
            np.array([x, 0.015]),
            c,
            v,
            entered_white,
            p0,
            p1,
            nrm,
            gate=9.21,
            ambiguity=ambiguity,
            tolerance=0.1,
        )

    # entering white moving east: only x = 0.03 (normal +x) fits, even nearer x = 0.06
    a = at(0.05, True)
    assert a.status == NO_CANDIDATE  # 2 cm from x = 0.03: outside the gate
    a = at(0.035, True)
    assert a.status == ACCEPTED and p0[a.segment][0] == pytest.approx(0.03)
    a = at(0.058, False)
    assert a.status == ACCEPTED and p0[a.segment][0] == pytest.approx(0.06)
    a = at(0.045, True, c=np.eye(2) * 0.02**2, v=np.zeros(2), ambiguity=2.0)
    assert a.status == AMBIGUOUS


def test_the_offset_uncertainty_widens_only_what_a_run_reports_of_its_position() -> None:
    from pipeline.replay.estimator_records import DetectionOutcomes, EstimatorRun
    from pipeline.replay.recovery import RecoveryEvent
    from pipeline.replay.run import with_offset_uncertainty

    rng = np.random.default_rng(np.random.SeedSequence(23))
    states = rng.normal(size=(5, 3))
    variances = rng.uniform(1e-5, 1e-4, size=(5, 3))
    handed = np.diag([1e-5, 2e-5, 1e-3])
    events = (
        RecoveryEvent(1.0, 2.0, states[2], handed, 10, 0.5, 2000),
        RecoveryEvent(3.0, float("nan"), np.full(3, np.nan), np.full((3, 3), np.nan), 4, 0.1, 0),
    )
    run = EstimatorRun("a", "beam-updates", states, variances, DetectionOutcomes.unused(0))
    run = dataclasses.replace(run, recoveries=events)
    cov = np.array([[4e-5, 1e-5], [1e-5, 9e-5]])
    out = with_offset_uncertainty(run, cov)
    assert np.array_equal(out.states, states)
    assert out.variances[:, :2] == pytest.approx(variances[:, :2] + [4e-5, 9e-5])
    assert np.array_equal(out.variances[:, 2], variances[:, 2])
    assert out.recoveries[0].covariance[:2, :2] == pytest.approx(handed[:2, :2] + cov)
    assert out.recoveries[0].covariance[2, 2] == handed[2, 2]
    assert np.all(out.recoveries[0].covariance[2, :2] == 0.0)
    assert np.all(np.isnan(out.recoveries[1].covariance))
    assert np.array_equal(run.variances, variances)  # the run given is left as it was
