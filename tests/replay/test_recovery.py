"""Recovery of a lost pose: the particle filter's geometry against brute force, its sampling,
the online alarm against the offline one, the judging of recoveries, and a replay that starts
lost and finds itself."""

from __future__ import annotations

import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import pytest

from pipeline.estimation import particle_filter as pf
from pipeline.estimation.odometry_filters import WheelTravels
from pipeline.io.robot_logs import read_log
from pipeline.plots.replay import recovery_figure
from pipeline.replay import run as replay_run
from pipeline.replay.analysis import divergence_alarms
from pipeline.replay.association import direction_ok, nearest_on_segments
from pipeline.replay.detections import Detections
from pipeline.replay.estimator import _Estimator
from pipeline.replay.estimator_records import STATUS_CODES, ReplayInputs
from pipeline.replay.estimator_spec import RECOVERY_PARTICLES, EstimatorConfig, RecoveryConfig
from pipeline.replay.groundmap import grid_from_cells
from pipeline.replay.recovery import AlarmMonitor, Search
from pipeline.replay.recovery_judging import RecoveryOutcome, judge_recoveries, kidnap_recoveries
from pipeline.replay.recovery_tables import kidnap_recoveries_table, recoveries_table
from pipeline.replay.trajectory_tables import errors_table

from .conftest import load

CELL = 0.03
OFFSET = np.array([0.011, -0.007])  # map frame = world frame + offset


def small_map(seed: int = 3) -> tuple[pf.CellMap, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    white = rng.random((14, 12)) > 0.5
    g = grid_from_cells(white, CELL)
    p0, p1 = g.shifted(OFFSET)
    return pf.CellMap(white, CELL, OFFSET), p0, p1, g.normal


def test_boundary_distance_is_the_nearest_consistent_beam_by_brute_force() -> None:
    cmap, p0, p1, normal = small_map()
    rng = np.random.default_rng(np.random.SeedSequence(7))
    n = 400
    pts = np.stack([rng.uniform(-0.05, 0.45, n), rng.uniform(-0.05, 0.4, n)])
    ang = rng.uniform(-np.pi, np.pi, n)
    dirs = np.stack([np.cos(ang), np.sin(ang)])
    dirs[:, :20] = 0.0  # a standing sensor: any beam
    for white in (True, False):
        got = pf.boundary_distance(cmap, pts, dirs, white, 0.1)
        want = np.full(n, np.inf)
        for k in range(n):
            ok = direction_ok(normal, dirs[:, k], white, 0.1)
            if ok.any():
                q = pts[:, k]
                near = nearest_on_segments(q, p0[ok], p1[ok])
                want[k] = np.hypot(*(q - near).T).min()
        # exact below one cell; beyond it only "at least a cell" is promised
        assert np.minimum(got, CELL) == pytest.approx(np.minimum(want, CELL), abs=1e-12)
        assert np.count_nonzero(want < CELL) > n / 2


def test_colours_match_the_map_and_are_outside_off_it() -> None:
    cmap, *_ = small_map()
    g = grid_from_cells(cmap.white, CELL)
    rng = np.random.default_rng(np.random.SeedSequence(8))
    pts = np.stack([rng.uniform(-0.1, 0.5, 300), rng.uniform(-0.1, 0.45, 300)])
    got = pf.colours(cmap, pts)
    want = g.colour_at((pts + OFFSET[:, None]).T)
    assert np.array_equal(got == -1, np.isnan(want))
    assert np.array_equal(got[~np.isnan(want)], want[~np.isnan(want)].astype(np.int8))


def test_initial_particles_sit_on_beams_they_can_have_crossed_and_are_reproducible() -> None:
    cmap, p0, p1, normal = small_map()
    model = pf.ParticleModel(particles=5000, hit_sigma=0.004)
    off = (0.072, 0.011)
    vb = pf.body_velocity(off, 0.006, 0.01)
    a = pf.initialise(
        np.random.default_rng(np.random.SeedSequence(5)), model, p0, p1, normal, off, vb, True
    )
    b = pf.initialise(
        np.random.default_rng(np.random.SeedSequence(5)), model, p0, p1, normal, off, vb, True
    )
    assert np.array_equal(a.state, b.state)
    d = pf.boundary_distance(
        cmap, pf.sensor_points(a.state, off), pf.sensor_directions(a.state, vb), True, 0.1
    )
    assert np.mean(d < 4 * model.hit_sigma) > 0.99  # on a beam crossed the reported way
    assert np.std(a.state[3]) == pytest.approx(model.scale_sigma, rel=0.1)


def test_estimate_resample_and_weights() -> None:
    rng = np.random.default_rng(np.random.SeedSequence(9))
    n = 4000
    st = np.stack(
        [
            rng.normal(0.5, 0.01, n),
            rng.normal(0.2, 0.02, n),
            np.pi + rng.normal(0.0, 0.05, n),  # across the ±π cut
            np.ones(n),
            np.ones(n),
        ]
    )
    lw = rng.normal(0.0, 0.3, n)
    cloud = pf.Particles(st.copy(), lw.copy())
    w = np.exp(lw - lw.max())
    w /= w.sum()
    est = pf.estimate(cloud)
    assert est.mean[:2] == pytest.approx([w @ st[0], w @ st[1]])
    assert abs(np.cos(est.mean[2]) + 1.0) < 1e-4  # the circular mean: at ±π
    assert est.covariance[0, 0] == pytest.approx(w @ (st[0] - w @ st[0]) ** 2)
    assert est.heading_sigma == pytest.approx(0.05, rel=0.1)
    model = pf.ParticleModel(particles=50000, min_particles=1000, per_bin=10)
    new = pf.resample(cloud, np.random.default_rng(np.random.SeedSequence(1)), model)
    # a cloud within a few 2 cm bins: the floor of the particle count
    assert len(new) == 1000 and np.all(new.log_weight == 0.0)
    assert pf.estimate(new).mean[:2] == pytest.approx(est.mean[:2], abs=0.003)


def test_the_current_estimate_is_the_cloud_moved_by_the_pending_odometry() -> None:
    cmap, p0, p1, normal = small_map()
    offsets = np.array([[0.072, 0.011], [0.072, -0.011]])
    model = dataclasses.replace(RECOVERY_PARTICLES, particles=2000, min_particles=500)
    cfg = RecoveryConfig(seed=3, model=model)
    colour = np.array([1, 0], dtype=np.int8)
    rng = np.random.default_rng(np.random.SeedSequence(cfg.seed))
    sr = Search(cfg, rng, cmap, p0, p1, normal, offsets, axle=0.1, colour=colour, alarm_time=0.0)
    assert sr.current() is None  # no particles before the first detection
    sr.report(0, True, pf.body_velocity((0.072, 0.011), 0.004, 0.0))
    assert sr.particles is not None
    still = sr.current()
    assert still is not None
    np.testing.assert_array_equal(still.mean, pf.estimate(sr.particles).mean)
    sr.add_motion(0.002, 0.004, 0.1)  # below the colour spacing: not applied to the particles
    moved = sr.current()
    assert moved is not None and sr.pending[0] == 0.002
    ds, dth = 0.003, 0.002 / 0.1
    mid = still.mean[2] + 0.5 * dth
    want = still.mean + np.array([ds * np.cos(mid), ds * np.sin(mid), dth])
    np.testing.assert_allclose(moved.mean, want, rtol=0.0, atol=1e-15)
    np.testing.assert_array_equal(moved.covariance, still.covariance)


def test_a_search_is_reproducible_from_its_seed_and_restarts_after_max_travel() -> None:
    cmap, p0, p1, normal = small_map()
    offsets = np.array([[0.072, 0.011], [0.072, -0.011]])

    def run(seed: int, max_travel: float = 3.0) -> Search:
        model = dataclasses.replace(RECOVERY_PARTICLES, particles=3000, min_particles=500)
        cfg = RecoveryConfig(seed=seed, model=model, max_travel=max_travel)
        colour = np.array([1, 0], dtype=np.int8)
        rng = np.random.default_rng(np.random.SeedSequence(cfg.seed))
        sr = Search(
            cfg, rng, cmap, p0, p1, normal, offsets, axle=0.095, colour=colour, alarm_time=0.0
        )
        for k in range(30):
            sr.add_motion(0.004, 0.0045, 0.1)
            if k % 3 == 0:
                j = k % 2
                colour[j] = 1 - colour[j]
                sr.report(j, bool(colour[j]), pf.body_velocity((0.072, 0.011), 0.004, 0.005))
        return sr

    a, b, c = run(4), run(4), run(5)
    assert a.particles is not None and b.particles is not None and c.particles is not None
    assert np.array_equal(a.particles.state, b.particles.state)
    assert not np.array_equal(a.particles.state[:, :100], c.particles.state[:, :100])
    short = run(4, max_travel=0.05)  # 12 cm of travel in all: it starts over
    assert short.restarts >= 1 and short.used < a.used


def test_a_larger_initial_cloud_is_brought_down_to_particles_at_its_first_resampling() -> None:
    _, p0, p1, normal = small_map()
    off = (0.072, 0.011)
    vb = pf.body_velocity(off, 0.006, 0.01)
    model = dataclasses.replace(
        RECOVERY_PARTICLES, particles=1500, min_particles=500, initial_particles=3000
    )
    rng = np.random.default_rng(np.random.SeedSequence(11))
    cloud = pf.initialise(rng, model, p0, p1, normal, off, vb, True)
    assert len(cloud) == 3000
    thinned = pf.resample(cloud, rng, model)
    assert 500 <= len(thinned) <= 1500
    # without it (0) the initial count is particles
    plain = pf.initialise(
        rng, dataclasses.replace(model, initial_particles=0), p0, p1, normal, off, vb, True
    )
    assert len(plain) == 1500


def _tracking_search(colour: np.ndarray, **cfg: float) -> Search:
    """A search on :func:`small_map` whose cloud sits at one known pose and tracks it."""
    cmap, p0, p1, normal = small_map()
    offsets = np.array([[0.072, 0.011], [0.072, -0.011]])
    model = dataclasses.replace(RECOVERY_PARTICLES, particles=500, min_particles=500)
    rc = RecoveryConfig(seed=9, model=model, track=True, **cfg)  # type: ignore[arg-type]
    rng = np.random.default_rng(np.random.SeedSequence(rc.seed))
    sr = Search(rc, rng, cmap, p0, p1, normal, offsets, axle=0.095, colour=colour, alarm_time=0.0)
    pose = np.array([0.2, 0.18, 0.3])
    state = np.tile(np.r_[pose, 1.0, 1.0][:, None], (1, 500))
    state[:2] += 1e-4 * rng.standard_normal((2, 500))
    sr.particles = pf.Particles(state, np.zeros(500))
    sr.tracking = True
    return sr


def _sensor_colours(pose: np.ndarray) -> np.ndarray:
    """The map's colour under each sensor of :func:`_tracking_search` at ``pose``."""
    cmap, *_ = small_map()
    st = np.r_[pose, 1.0, 1.0][:, None]
    return np.array(
        [pf.colours(cmap, pf.sensor_points(st, (0.072, lat)))[0] for lat in (0.011, -0.011)],
        dtype=np.int8,
    )


def test_a_tracking_cloud_on_the_wrong_colours_raises_its_own_alarm() -> None:
    right = _sensor_colours(np.array([0.2, 0.18, 0.3]))
    # the readings agree with the cloud: never lost, whatever the travel
    sr = _tracking_search(right.copy(), lost_travel=0.02, lost_colour_likelihood=0.4)
    for _ in range(10):
        sr.add_motion(1e-4, -1e-4, 0.1)  # turning on the spot still moves the sensors
    assert sr.disagreeing == 0.0 and not sr.lost
    # both sensors on the other colour: lost after 2 cm of sensor travel, not before
    sr = _tracking_search(1 - right, lost_travel=0.02, lost_colour_likelihood=0.4)
    sr.add_motion(0.011, 0.011, 0.1)  # one check (1.1 cm): not yet
    assert 0.0 < sr.disagreeing < 0.02 and not sr.lost
    sr.add_motion(0.011, 0.011, 0.1)
    assert sr.lost
    # without lost_travel the cloud never raises it (the EKF's alarm is used)
    sr = _tracking_search(1 - right)
    for _ in range(5):
        sr.add_motion(0.011, 0.011, 0.1)
    assert sr.disagreeing > 0.02 and not sr.lost


def test_colour_checks_follow_the_sensors_on_a_turn_on_the_spot() -> None:
    sr = _tracking_search(_sensor_colours(np.array([0.2, 0.18, 0.3])))
    reach = float(np.hypot(0.072, 0.011))
    turn = 0.5 * 0.012 / reach * 0.095  # wheel travels of a turn sweeping the sensors 1.2 cm
    sr.add_motion(-turn, turn, 0.1)
    assert sr.since_colour == 0.0  # a check was made (the pending motion applied)
    assert not sr.pending.any()


def test_a_lifted_robot_drops_the_cloud_and_the_search_waits_for_the_floor() -> None:
    cmap, p0, p1, normal = small_map()
    n = 8
    readings = np.full((n, 2), 600.0)
    readings[3:5] = [5.0, 12.0]  # samples 3 and 4: off the floor
    readings[6, 1] = 10.0  # one sensor alone that low: still on the floor
    inp = ReplayInputs(
        np.arange(n) * 0.1,
        WheelTravels(np.full(n - 1, 0.005), np.full(n - 1, 0.005), np.zeros(n - 1)),
        Detections(
            np.array([0.35, 0.55]), np.array([0, 0]), np.array([True, False]), np.array([4, 6])
        ),
        np.array([[0.072, 0.011], [0.072, -0.011]]),
        p0,
        p1,
        normal,
        0.095,
        np.array([0.2, 0.18, 0.3]),
        cmap,
        readings=readings,
    )
    rec = RecoveryConfig(
        seed=1,
        model=dataclasses.replace(RECOVERY_PARTICLES, particles=500, min_particles=500),
        track=True,
        lost_travel=0.02,
        off_floor_below=30.0,
    )
    est = _Estimator(EstimatorConfig(name="e", kind="beam-updates", recovery=rec), inp)
    est.tracker = _tracking_search(est.colour)
    est.sample(2)
    assert est.tracker is not None and not est.lifted and not est.alarms
    est.clock = 0.3
    est.sample(3)  # lifted: the tracking cloud's alarm, a search without particles
    assert est.lifted and est.tracker is None and est.alarms == [0.3]
    assert est.search is not None and est.search.particles is None
    est.detect(0, 0.005, 0.005)  # a colour change in the air: not a crossing
    assert est.search.particles is None and est.out.status[0] == STATUS_CODES["searching"]
    est.sample(5)
    est.sample(6)  # one sensor low is no lift
    assert not est.lifted
    est.detect(1, 0.005, 0.005)  # back on the floor: the search starts from it
    assert est.search.particles is not None and est.search.used == 1
    est.sample(4)  # lifted again: the particles are dropped, counted as a restart
    assert est.search.particles is None and est.search.restarts == 1
    # without off_floor_below the readings are not looked at
    plain = _Estimator(
        EstimatorConfig(
            name="p", kind="beam-updates", recovery=dataclasses.replace(rec, off_floor_below=0.0)
        ),
        inp,
    )
    plain.tracker = _tracking_search(plain.colour)
    plain.sample(3)
    assert not plain.lifted and plain.tracker is not None


def test_online_alarm_is_the_offline_rule() -> None:
    rng = np.random.default_rng(np.random.SeedSequence(11))
    bad = rng.random(400) < np.repeat([0.2, 0.9, 0.3, 0.8], 100)
    times = np.arange(400) * 0.5
    mon = AlarmMonitor(10, 0.7)
    online = [float(times[i]) for i in range(400) if mon.add(bool(bad[i]))]
    assert online == divergence_alarms(times, bad, 10, 0.7)
    assert len(online) >= 2


def test_recoveries_are_judged_against_the_truth() -> None:
    t = np.arange(0.0, 100.0, 0.1)
    truth = np.column_stack([0.01 * t, np.zeros_like(t), np.zeros_like(t)])
    distance = 0.01 * t
    cov = np.diag([1e-4, 1e-4, 1e-2])
    out = judge_recoveries(
        t,
        truth,
        distance,
        [21.0, 50.0, 80.0],
        [25.0, 60.0, float("nan")],
        [np.array([0.26, 0.0, 0.0]), np.array([0.9, 0.0, 0.0]), np.full(3, np.nan)],
        [cov, cov, np.full((3, 3), np.nan)],
        [12, 20, 3],
        [2000, 2000, 50000],
        [(20.0, 21.0), (45.0, 47.0)],
        0.05,
    )
    good, bad, unfinished = out
    assert good.position_error == pytest.approx(0.01) and not good.false and good.kidnap == 0
    assert good.nees == pytest.approx(1.0) and good.travelled == pytest.approx(0.04)
    assert bad.false and bad.position_error == pytest.approx(0.3) and bad.kidnap == 1
    assert not unfinished.false and np.isnan(unfinished.handback_time)
    error = np.where(t >= 25.0, 0.01, 0.5)
    per = kidnap_recoveries(
        t, distance, error, (21.5, 50.0), out, [(20.0, 21.0), (45.0, 47.0)], 0.03
    )
    assert per[0].time_to_recover == pytest.approx(4.0) and per[0].alarm_delay == pytest.approx(1.5)
    assert per[0].after_max == pytest.approx(0.01) and per[0].after_within_goal == 1.0
    assert per[1].false_before == 1 and np.isnan(per[1].time_to_recover)
    assert isinstance(good, RecoveryOutcome)


def test_a_replay_started_lost_finds_itself_from_the_crossings(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    ds, gmap = load("random_1")
    long_ds, _ = load("random_long")
    recovering = next(e for e in long_ds.estimators if e.name == "beam-updates-recovery")
    assert recovering.recovery is not None
    plain = dataclasses.replace(recovering, name="plain", recovery=None)
    ds = dataclasses.replace(ds, estimators=(plain, recovering))
    start = replay_run.initial_pose
    # the robot is not where the estimators are told it starts: 32 cm and 57° away
    monkeypatch.setattr(
        replay_run,
        "initial_pose",
        lambda truth, *, samples: start(truth, samples=samples) + np.array([0.25, -0.2, 1.0]),
    )
    # random_1's own registration fit: this tests the search, it scores nothing
    cal = replay_run.Calibration("fixed", np.array([-0.025, 0.0125]), 1)
    r = replay_run.replay(ds, read_log(ds.log), gmap, cal, per_run_diagnostic=False)
    lost, found = r.estimators
    assert lost.alarms == found.alarms and len(found.alarms) == 1
    (o,) = found.recoveries
    assert o.alarm_time == found.alarms[0] and o.handback_time > o.alarm_time
    assert o.position_error < 0.02 and o.nees < 7.81 and not o.false  # 95 % point, 3 dof
    assert o.travelled < 1.0  # the dataset's authors: about 1 m
    after = r.log.t >= o.handback_time
    assert float(np.sqrt(np.mean(found.position_error[after] ** 2))) < 0.02
    assert lost.position_error[-1] > 0.2  # without the search it stays lost
    searching = found.run.searching
    assert searching is not None and searching.any() and not searching[after].any()
    table = recoveries_table(r)
    assert table["estimator"].tolist() == ["beam-updates-recovery"]
    assert table["position_error_m"].iloc[0] == pytest.approx(o.position_error)
    assert len(kidnap_recoveries_table(r)) == 0  # random_1 has no kidnapping
    fig = recovery_figure("random_1", errors_table(r), table, 0.03, [])
    assert len(fig.axes) == 1
    plt.close(fig)
    # while it searches, the output is the cloud's pose: near the truth before the hand-back
    last = int(np.flatnonzero(searching)[-1])
    assert found.position_error[last] < 0.03 < lost.position_error[last]
    # the same search, tracking: equal up to the hand-back, then its own (and still right)
    tracking = dataclasses.replace(
        recovering,
        name="tracking",
        recovery=dataclasses.replace(recovering.recovery, track=True),
    )
    rt = replay_run.replay(
        dataclasses.replace(ds, estimators=(recovering, tracking)),
        read_log(ds.log),
        gmap,
        cal,
        per_run_diagnostic=False,
    )
    once, kept = rt.estimators
    (ot,) = kept.recoveries
    assert ot.handback_time == o.handback_time and ot.position_error == o.position_error
    before = rt.log.t < o.handback_time
    assert np.array_equal(kept.run.states[before], once.run.states[before])
    assert not np.array_equal(kept.run.states[after, :3], once.run.states[after, :3])
    assert float(np.sqrt(np.mean(kept.position_error[after] ** 2))) < 0.02
    assert kept.run.converged is not None and kept.run.converged[after].all()
