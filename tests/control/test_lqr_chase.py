"""LQR of the linearized chase model (eqs. 10-14) and the chase primitives (eqs. 14, 17)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pipeline.control import (
    ChaseParameters,
    chase_linear_model,
    chase_modes,
    finite_horizon_riccati,
    lqr_gain,
)
from pipeline.switching import simulate_schedule
from pipeline.switching.kernels import (
    cos_power_terms,
    cos_power_terms_jit,
    fade_terms,
    fade_terms_jit,
)


def test_linear_model_is_two_double_integrators() -> None:
    A, B = chase_linear_model()
    assert A.tolist() == [[0, -1, 0, 0], [0, 0, 0, 0], [0, 0, 0, -1], [0, 0, 0, 0]]
    assert B.tolist() == [[0, 0], [1, 0], [0, 0], [0, 1]]


@pytest.mark.parametrize("qd", [0.002, 0.1, 1.0, 10.0])
def test_care_gain_stabilizes_and_solves_the_riccati_equation(qd: float) -> None:
    A, B = chase_linear_model()
    Q, R = np.diag([qd, 1.0, 2.0, 0.5]), np.diag([1.0, 3.0])
    K, P = lqr_gain(A, B, Q, R)
    residual = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T) @ P + Q
    assert np.abs(residual).max() < 1e-9
    assert np.linalg.eigvals(A - B @ K).real.max() < 0


def test_finite_horizon_gain_tends_to_the_care_gain() -> None:
    A, B = chase_linear_model()
    Q, R = np.eye(4), np.eye(2)
    K_inf, _ = lqr_gain(A, B, Q, R)
    horizons = np.array([0.5, 2.0, 8.0, 30.0])
    _, P = finite_horizon_riccati(A, B, Q, R, np.zeros((4, 4)), horizon=30.0, times=horizons)
    gaps = [np.abs(np.linalg.solve(R, B.T @ p) - K_inf).max() for p in P]
    assert all(b < a for a, b in itertools.pairwise(gaps))
    assert gaps[-1] < 1e-8
    # and each P(t) satisfies the (correctly signed) Riccati equation
    s = 3.0
    _, (P1, P2) = finite_horizon_riccati(
        A, B, Q, R, np.zeros((4, 4)), horizon=s + 1e-4, times=[s - 1e-4, s + 1e-4]
    )
    dP = (P2 - P1) / 2e-4
    Pm = 0.5 * (P1 + P2)
    rhs = A.T @ Pm + Pm @ A - Pm @ B @ np.linalg.solve(R, B.T) @ Pm + Q
    assert np.abs(dP - rhs).max() < 1e-5


@pytest.mark.parametrize("cos_power", [0.0, 1.0, 2.0])
def test_jacobian_and_hessian_match_finite_differences(cos_power: float) -> None:
    modes = chase_modes(
        np.array([[0.3, -0.2], [1.0, 2.0]]),
        ChaseParameters(q=(0.3, 1.0, 2.0, 1.0), cos_power=cos_power),
    )
    rng = np.random.default_rng(int(cos_power * 10))
    eps = 1e-6
    for mode in modes:
        for _ in range(10):
            x = rng.normal(size=5)
            J = mode.jac(x)
            fd = np.array(
                [(mode.f(x + eps * e) - mode.f(x - eps * e)) / (2 * eps) for e in np.eye(5)]
            ).T
            assert np.abs(J - fd).max() < 1e-7
            H = mode.hess(x)
            fdh = np.array(
                [(mode.jac(x + eps * e) - mode.jac(x - eps * e)) / (2 * eps) for e in np.eye(5)]
            ).transpose(1, 2, 0)
            assert np.abs(H - fdh).max() < 1e-6
            assert np.allclose(H, H.transpose(0, 2, 1))
            f, J2, _H2 = mode.all(x)
            assert np.array_equal(f, mode.f(x)) and np.array_equal(J2, J)


def test_defined_at_and_near_the_landmark() -> None:
    (mode,) = chase_modes(np.array([[0.0, 0.0]]), ChaseParameters(cos_power=2.0))
    for d in (0.0, 1e-12, 1e-6, 1e-3):
        x = np.array([d, 0.0, 0.3, 0.1, -0.2])
        for out in mode.all(x):
            assert np.all(np.isfinite(out))


@pytest.mark.parametrize("cos_power", [0.0, 2.0])
def test_closed_loop_reaches_the_landmark_from_many_starts(cos_power: float) -> None:
    (mode,) = chase_modes(np.array([[0.5, -0.5]]), ChaseParameters(cos_power=cos_power))
    rng = np.random.default_rng(3)
    for _ in range(20):
        x0 = np.concatenate(
            [rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi, 1), rng.uniform(-0.3, 0.3, 2)]
        )
        traj = simulate_schedule([mode], [0], [], x0, 0.0, 40.0, 0.02)
        assert np.hypot(*(traj.x[-1, :2] - [0.5, -0.5])) < 1e-2
        assert abs(traj.x[-1, 3]) < 1e-2


def test_chase_mode_is_eq1_under_the_lqr_law() -> None:
    """The closed-loop field is eq. (1) with u = −K z(x), and its Jacobian is A + B ∂u/∂x."""
    from pipeline.control.chase import ChaseField
    from pipeline.robots import unicycle_jacobians, unicycle_rhs

    params = ChaseParameters(q=(0.2, 1.0, 1.0, 1.0), cos_power=2.0)
    field = ChaseField((0.4, -0.3), params.gain(), params.cos_power, params.fade)
    rng = np.random.default_rng(21)
    eps = 1e-6
    for _ in range(10):
        x = rng.normal(size=5)
        u = field.control(x)
        assert field.f(x) == pytest.approx(unicycle_rhs(x, u), abs=1e-14)
        A, B = unicycle_jacobians(x)
        du = np.array(
            [
                (field.control(x + eps * e) - field.control(x - eps * e)) / (2 * eps)
                for e in np.eye(5)
            ]
        ).T
        assert field.jac(x) == pytest.approx(A + B @ du, abs=1e-7)


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("k", [0.0, 1.0, 2.0, 3.5])
def test_cos_power_terms_are_the_derivatives_of_the_term(k: float, compiled: bool) -> None:
    """``(h, h', h'')`` of ``h = |cos φ|^k`` (eq. 17), the Python form and its compiled copy."""
    terms = cos_power_terms_jit if compiled else cos_power_terms
    eps = 1e-6
    for phi in np.linspace(-3.0, 3.0, 25):
        h, h1, h2 = terms(k, phi)
        assert h == pytest.approx(abs(np.cos(phi)) ** k, rel=1e-14)
        up, down = terms(k, phi + eps), terms(k, phi - eps)
        assert h1 == pytest.approx((up[0] - down[0]) / (2 * eps), rel=1e-6, abs=1e-8)
        assert h2 == pytest.approx((up[1] - down[1]) / (2 * eps), rel=1e-6, abs=1e-8)


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("fade", [1e-3, 0.5])
def test_fade_terms_are_the_derivatives_of_the_fade(fade: float, compiled: bool) -> None:
    """``(g, g', g'')`` of ``g(d) = d²/(d² + ε²)``, the Python form and its compiled copy."""
    terms = fade_terms_jit if compiled else fade_terms
    for d in np.geomspace(0.05, 5.0, 12) * fade:
        eps = 1e-5 * d
        g, g1, g2 = terms(fade, d, d * d)
        assert g == pytest.approx(d * d / (d * d + fade * fade), rel=1e-14)
        up, down = terms(fade, d + eps, (d + eps) ** 2), terms(fade, d - eps, (d - eps) ** 2)
        assert g1 == pytest.approx((up[0] - down[0]) / (2 * eps), rel=1e-6, abs=1e-9 / fade)
        assert g2 == pytest.approx((up[1] - down[1]) / (2 * eps), rel=1e-6, abs=1e-9 / fade**2)
