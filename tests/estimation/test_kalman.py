"""The Kalman view (eqs. 4-7) by filterpy, and the recursive EKF with a sensor offset."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.estimation import (
    FilterpyBeamEKF,
    beam_measurement,
    beam_update,
    ekf_beam_update,
    eq3_fix,
    eq7_update,
    fix_with_compass,
    intercept_offsets,
    odometry_predict,
    project_onto_line,
)

fl = st.floats(-3, 3, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(a=fl, b=fl, c=fl, qx=fl, qy=fl, sp=st.floats(0.01, 10), sr=st.floats(0.0, 5))
def test_filterpy_update_equals_eq7(a, b, c, qx, qy, sp, sr) -> None:  # type: ignore[no-untyped-def]
    if a * a + b * b < 1e-3:
        return
    x, _ = beam_update([qx, qy], sp**2 * np.eye(2), [a, b, c], r=sp**2 * sr**2)
    assert x == pytest.approx(eq7_update([qx, qy], [a, b, c], sr**2), abs=1e-9)


def test_small_r_tends_to_the_projection_of_eq4() -> None:
    line, q = np.array([1.0, -2.0, 0.5]), np.array([0.7, 1.3])
    proj = project_onto_line(q, line)
    assert line[:2] @ proj + line[2] == pytest.approx(0.0, abs=1e-12)
    gaps = [
        np.linalg.norm(beam_update(q, np.eye(2), line, r=r).x - proj)
        for r in (1e-1, 1e-3, 1e-6, 1e-9)
    ]
    assert all(g2 < g1 for g1, g2 in itertools.pairwise(gaps))
    assert gaps[-1] < 1e-8


def test_two_updates_with_large_prior_and_exact_odometry_give_eq3() -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        lines = np.column_stack([rng.normal(size=(2, 2)), rng.normal(size=2)])
        p2 = rng.uniform(-1, 1, 2)  # position at the second crossing
        delta = rng.uniform(-1, 1, 2)  # exact odometry from crossing 1 to crossing 2
        p1 = p2 - delta
        lines[0, 2] = -(lines[0, :2] @ p1)
        lines[1, 2] = -(lines[1, :2] @ p2)
        x, P = np.array([5.0, -5.0]), 1e10 * np.eye(2)
        x, P = beam_update(x, P, lines[0], r=1e-12)
        x = x + delta  # prediction: exact odometry, no process noise
        x, P = beam_update(x, P, lines[1], r=1e-12)
        d1 = intercept_offsets(lines[:1], delta[None])[0]
        assert x == pytest.approx(eq3_fix(lines[0], lines[1], d1), abs=1e-5)
        assert x == pytest.approx(fix_with_compass(lines, [delta, [0, 0]]), abs=1e-5)


def test_measurement_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(4)
    for _ in range(20):
        s = rng.normal(size=3)
        line = np.array([*rng.normal(size=2), 0.3])
        off = (0.03, rng.normal() * 0.01)
        H = beam_measurement(s, line, off).jacobian
        eps = 1e-6
        fd = [
            (
                beam_measurement(s + eps * e, line, off)[0]
                - beam_measurement(s - eps * e, line, off)[0]
            )
            / (2 * eps)
            for e in np.eye(3)
        ]
        assert H == pytest.approx(fd, abs=1e-8)


def test_numpy_ekf_equals_filterpy() -> None:
    rng = np.random.default_rng(8)
    s, P = np.array([0.1, -0.2, 0.3]), np.diag([0.01, 0.02, 0.05])
    fp = FilterpyBeamEKF(s, P)
    for step in range(300):
        ds, dth = rng.uniform(0, 0.01), rng.normal(0, 0.05)
        s, P = odometry_predict(s, P, ds, dth, var_ds=1e-6, var_dth=1e-5)
        fp.predict(ds, dth, var_ds=1e-6, var_dth=1e-5)
        if step % 17 == 0:
            n = rng.normal(size=2)
            n /= np.hypot(*n)  # a marking passing within a few cm of the estimate
            line = np.array([*n, -(n @ s[:2]) + rng.normal(0, 0.02)])
            s, P = ekf_beam_update(s, P, line, (0.03, -0.009), r=1e-6)
            fp.update(line, (0.03, -0.009), r=1e-6)
        assert s == pytest.approx(fp.s, abs=1e-12)
        assert P == pytest.approx(fp.P, abs=1e-12)


def test_ekf_with_sensor_offset_beats_dead_reckoning_on_a_grid_of_markings() -> None:
    """A robot circling a grid of markings: updates bound the error that odometry lets grow."""
    rng = np.random.default_rng(12)
    lines = [np.array([1.0, 0.0, -x]) for x in (-0.2, 0.0, 0.2)] + [
        np.array([0.0, 1.0, -y]) for y in (-0.2, 0.0, 0.2)
    ]
    offset = np.array([0.03, 0.0])
    truth = np.array([0.0, -0.25, 0.0])
    est, P = truth + np.array([0.02, -0.02, 0.05]), np.diag([4e-4, 4e-4, 2.5e-3])
    dead = est.copy()
    dt, v, w = 0.032, 0.05, 0.2
    errs_kf, errs_dr = [], []

    def sensor(s):  # type: ignore[no-untyped-def]
        c, sn = np.cos(s[2]), np.sin(s[2])
        return s[:2] + np.array([c * offset[0] - sn * offset[1], sn * offset[0] + c * offset[1]])

    for _ in range(6000):
        before = sensor(truth)
        ds, dth = v * dt, w * dt
        th_m = truth[2] + 0.5 * dth
        truth = truth + np.array([ds * np.cos(th_m), ds * np.sin(th_m), dth])
        # odometry: 3 % multiplicative noise on both increments and a 5 % heading-rate bias
        # (an axle a few mm off), unseen by the estimate, which models them as white noise
        ods = ds * (1 + rng.normal(0, 0.03))
        odth = dth * (1.05 + rng.normal(0, 0.03))
        est, P = odometry_predict(
            est, P, ods, odth, var_ds=(0.03 * ds) ** 2, var_dth=(0.06 * dth) ** 2
        )
        th_d = dead[2] + 0.5 * odth
        dead = dead + np.array([ods * np.cos(th_d), ods * np.sin(th_d), odth])
        after = sensor(truth)
        for ln in lines:
            if np.sign(ln[:2] @ before + ln[2]) != np.sign(ln[:2] @ after + ln[2]):
                est, P = ekf_beam_update(est, P, ln, offset, r=(0.002) ** 2)
        errs_kf.append(np.linalg.norm(est[:2] - truth[:2]))
        errs_dr.append(np.linalg.norm(dead[:2] - truth[:2]))
    print(max(errs_kf[-1000:]), np.mean(errs_kf[-1000:]), np.mean(errs_dr[-1000:]))
    # The grid's cells are 0.2 m; with updates the error stays a small fraction of a cell
    # (max 5 cm), while dead reckoning with a 5 % heading bias drifts several times further.
    assert max(errs_kf[-1000:]) < 0.05
    assert np.mean(errs_dr[-1000:]) > 3 * np.mean(errs_kf[-1000:])
