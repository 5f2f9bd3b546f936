"""The exact trust-region subproblem solver, including indefinite and hard cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.switching import solve_trust_region
from pipeline.switching.faces import newton_decrement
from pipeline.switching.trust_region import matvec, pairwise_sum, vector_norm


def check_optimality(g, H, radius, step) -> None:  # type: ignore[no-untyped-def]
    p, lam = step.p, step.lam
    assert np.linalg.norm(p) <= radius * (1 + 1e-8)
    assert lam >= -1e-12
    assert np.linalg.eigvalsh(H + lam * np.eye(len(g))).min() >= -1e-8 * max(1, abs(lam))
    assert np.abs((H + lam * np.eye(len(g))) @ p + g).max() < 1e-7 * max(1.0, np.abs(g).max())
    if lam > 1e-10:
        assert np.linalg.norm(p) == pytest.approx(radius, rel=1e-8)


def test_interior_newton_step() -> None:
    H, g = np.diag([2.0, 4.0]), np.array([1.0, 1.0])
    s = solve_trust_region(g, H, 10.0)
    assert s.p == pytest.approx([-0.5, -0.25]) and s.lam == 0.0 and not s.on_boundary


def test_boundary_and_indefinite() -> None:
    s = solve_trust_region(np.array([8.0]), np.array([[60.0]]), 0.1)
    assert s.p == pytest.approx([-0.1]) and s.lam == pytest.approx(20.0)
    s = solve_trust_region(np.array([1.0, 0.5]), np.diag([-1.0, 2.0]), 1.0)
    check_optimality(np.array([1.0, 0.5]), np.diag([-1.0, 2.0]), 1.0, s)


def test_hard_case() -> None:
    g, H = np.array([0.0, 1.0]), np.diag([-2.0, 1.0])
    s = solve_trust_region(g, H, 2.0)
    assert s.lam == pytest.approx(2.0)
    assert abs(s.p[1]) == pytest.approx(1 / 3)
    assert np.linalg.norm(s.p) == pytest.approx(2.0)
    check_optimality(g, H, 2.0, s)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 8), radius=st.floats(1e-3, 10.0))
def test_random_problems_satisfy_the_optimality_conditions(
    seed: int, n: int, radius: float
) -> None:
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    H = M + M.T
    g = rng.normal(size=n)
    s = solve_trust_region(g, H, radius)
    check_optimality(g, H, radius, s)
    cauchy = -radius * g / np.linalg.norm(g)  # the model decrease beats steepest descent
    assert s.predicted >= -(g @ cauchy + 0.5 * cauchy @ H @ cauchy) - 1e-9


def test_a_tiny_gradient_with_negative_curvature_gives_a_finite_step() -> None:
    H = np.diag([-1.0, 2.0])
    for g in (np.array([1e-20, 0.0]), np.array([1e-18, 1e-19])):
        sub = solve_trust_region(g, H, 0.5)
        assert np.all(np.isfinite(sub.p))
        assert np.linalg.norm(sub.p) == pytest.approx(0.5, rel=1e-6)
        assert sub.predicted > 0


def test_vector_norm_is_numpys_norm_to_the_bit() -> None:
    rng = np.random.default_rng(np.random.SeedSequence(11))
    for n in (0, 1, 2, 7, 8, 9, 33, 300):
        v = rng.standard_normal(2 * n) * 10.0 ** rng.integers(-150, 150)
        for w in (v, v[::2], v[1::2].copy()):  # contiguous, strided, a copy
            assert vector_norm(w) == float(np.linalg.norm(w))


def test_pairwise_sum_is_numpys_sum_to_the_bit() -> None:
    """Below 8 terms, up to the 128 of one block, and trees of blocks (numpy splits beyond)."""
    rng = np.random.default_rng(np.random.SeedSequence(12))
    for n in (0, 1, 7, 8, 9, 127, 128, 129, 136, 255, 300, 1031):
        v = rng.standard_normal(2 * n) * 10.0 ** rng.uniform(-8, 8, 2 * n)
        for w in (v, v[::2]):
            assert pairwise_sum(w) == w.sum()


def test_compiled_face_quantities_are_numpys_to_the_bit() -> None:
    """The Newton decrement (numpy's Cholesky factor and solve) and the subproblem (numpy's
    eigendecomposition) on faces past the sizes where other factorization orders round
    differently."""
    rng = np.random.default_rng(np.random.SeedSequence(13))
    for n in (1, 2, 4, 9, 40, 150):
        M = rng.normal(size=(n, n))
        H = M @ M.T + 0.1 * np.eye(n)
        g = rng.normal(size=n)
        y = np.linalg.solve(np.linalg.cholesky(H), g)
        assert newton_decrement(g, H) == 0.5 * float(y @ y)
        assert newton_decrement(g, M + M.T - 10.0 * np.eye(n)) == np.inf
        evals, Q = np.linalg.eigh(H)
        s = solve_trust_region(g, H, 1e3)  # interior: the Newton step in the eigenbasis
        assert not s.on_boundary
        assert np.array_equal(s.p, Q @ -((Q.T @ g) / evals))


def test_matvec_is_numpys_matmul_to_the_bit() -> None:
    """numpy computes a product with one row as a dot product (``ddot``), others by ``dgemv``,
    which sums in another order: a face of two free modes, a one-dimensional eigenspace."""
    rng = np.random.default_rng(np.random.SeedSequence(14))
    for rows, n in ((1, 300), (1, 2), (3, 300), (40, 40)):
        A = rng.standard_normal((n, rows)).T  # a transposed (column-order) view, as Z.T
        x = rng.standard_normal(n)
        for B in (A, np.ascontiguousarray(A)):  # the layout decides dgemv's order, too
            assert np.array_equal(matvec(B, x), B @ x)
