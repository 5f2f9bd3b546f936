"""No-compass pose candidates: the exact counts that replace Lemma 2 and Corollary 2."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.estimation import poses_without_compass, rotation


def scene(rng: np.random.Generator, k: int):
    """Truth (p, ψ), lines through crossing points, odometry-frame displacements/velocities."""
    psi = rng.uniform(-np.pi, np.pi)
    p = rng.uniform(-1, 1, 2)
    q = rng.uniform(-2, 2, (k, 2))
    ang = rng.uniform(0, np.pi, k)
    n = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    lines = np.column_stack([n, -(n * q).sum(axis=1)])
    vel_world = rng.normal(size=(k, 2))
    signs = np.sign((n * vel_world).sum(axis=1))
    R = rotation(psi)
    return p, psi, lines, (p - q) @ R, vel_world @ R, signs


def contains(poses: np.ndarray, p: np.ndarray, psi: float, tol: float = 1e-6) -> bool:
    return any(
        np.allclose(r[:2], p, atol=tol) and abs(np.angle(np.exp(1j * (r[2] - psi)))) < tol
        for r in poses
    )


def test_two_crossings_leave_a_family_of_poses() -> None:
    rng = np.random.default_rng(1)
    _, _, lines, disp, _, _ = scene(rng, 2)
    with pytest.raises(ValueError, match="one-parameter family"):
        poses_without_compass(lines, disp)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_three_crossings_give_two_candidates_including_the_truth(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p, psi, lines, disp, _, _ = scene(rng, 3)
    poses = poses_without_compass(lines, disp)
    assert 1 <= len(poses) <= 2
    assert contains(poses, p, psi)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(4, 7))
def test_four_or_more_crossings_give_the_truth_alone(seed: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    p, psi, lines, disp, _, _ = scene(rng, k)
    poses = poses_without_compass(lines, disp)
    assert contains(poses, p, psi)
    assert len(poses) == 1


def test_generic_three_crossings_are_two_candidates_and_signs_prune() -> None:
    rng = np.random.default_rng(7)
    counts, pruned = [], []
    for _ in range(500):
        p, psi, lines, disp, vel, signs = scene(rng, 3)
        counts.append(len(poses_without_compass(lines, disp)))
        with_signs = poses_without_compass(lines, disp, vel, signs)
        assert contains(with_signs, p, psi)  # the truth is never discarded
        pruned.append(len(with_signs))
    assert np.mean(np.array(counts) == 2) > 0.99
    assert 0.2 < np.mean(np.array(pruned) == 1) < 1.0  # signs often, not always, decide


def test_degenerate_inputs_raise() -> None:
    lines = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, -1.0], [1.0, 0.0, -2.0]])
    with pytest.raises(ValueError, match="parallel"):
        poses_without_compass(lines, np.ones((3, 2)))
    lines = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, -1.0]])
    with pytest.raises(ValueError, match="no information on the rotation"):
        poses_without_compass(lines, np.zeros((3, 2)))


def test_three_beams_through_one_point() -> None:
    # The paper's Corollary 2 excludes a common point; the candidate set is still finite.
    rng = np.random.default_rng(3)
    for _ in range(100):
        psi = rng.uniform(-np.pi, np.pi)
        p = rng.uniform(-1, 1, 2)
        ang = np.sort(rng.uniform(0, np.pi, 3))
        n = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        q = rng.normal(size=(3, 1)) * np.stack([-n[:, 1], n[:, 0]], axis=1)  # on each line
        lines = np.column_stack([n, np.zeros(3)])
        poses = poses_without_compass(lines, (p - q) @ rotation(psi))
        assert contains(poses, p, psi) and len(poses) <= 2


def test_noisy_many_crossings_stay_near_the_truth() -> None:
    rng = np.random.default_rng(11)
    pos_err, ang_err = [], []
    for _ in range(200):
        p, psi, lines, disp, _, _ = scene(rng, 8)
        poses = poses_without_compass(lines, disp + rng.normal(0, 0.005, disp.shape))
        assert len(poses) >= 1
        best = poses[np.argmin(np.linalg.norm(poses[:, :2] - p, axis=1))]
        pos_err.append(np.linalg.norm(best[:2] - p))
        ang_err.append(abs(np.angle(np.exp(1j * (best[2] - psi)))))
    assert np.median(pos_err) < 0.02 and np.median(ang_err) < 0.02


def test_concurrent_beams_keep_a_pi_symmetric_twin_that_directions_remove() -> None:
    rng = np.random.default_rng(9)
    o = np.array([0.2, -0.1])
    ang = np.array([0.1, 1.2, 2.3])
    n = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    lines = np.column_stack([n, -(n @ o)])
    idx = [0, 1, 2, 0, 1]  # five crossings of three concurrent beams
    psi, p = 0.7, np.array([0.5, 0.4])
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    q = o + rng.normal(size=(5, 1)) * t[idx]
    vel = rng.normal(size=(5, 2))
    signs = np.sign((n[idx] * vel).sum(axis=1))
    R = rotation(psi)
    poses = poses_without_compass(lines[idx], (p - q) @ R)
    assert len(poses) == 2 and contains(poses, p, psi)
    twin = poses[~np.all(np.isclose(poses[:, :2], p), axis=1)][0]
    assert twin[:2] == pytest.approx(2 * o - p)  # rotation by π about the common point
    signed = poses_without_compass(lines[idx], (p - q) @ R, vel @ R, signs)
    assert len(signed) == 1 and contains(signed, p, psi)
