"""No-compass pose candidates: the exact counts that replace Lemma 2 and Corollary 2, with the
extents of rays and segments."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.estimation import poses_without_compass, rotation
from pipeline.estimation.no_compass import (
    EXTENT_TOL,
    crossing_points,
    directions_agree,
    on_beams,
    pose_fits,
    position_for_rotation,
)
from pipeline.geometry import Beam, detect_crossings, lines_array, swap_lines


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


# ------------------------------------------------------------ beams with extents (rays, segments)


def ray_scene(rng: np.random.Generator, k: int, kinds: list[str]):
    """Truth (p, ψ); beams of the given kinds through crossing points q_i, each q_i on its beam."""
    psi = rng.uniform(-np.pi, np.pi)
    p = rng.uniform(-1, 1, 2)
    q = rng.uniform(-2, 2, (k, 2))
    ang = rng.uniform(0, 2 * np.pi, k)
    u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    beams = []
    for i, kind in enumerate(kinds):
        back, ahead = rng.uniform(0.05, 2.0), rng.uniform(0.05, 2.0)
        if kind == "ray":
            beams.append(Beam.ray(f"r{i}", q[i] - back * u[i], u[i]))
        elif kind == "segment":
            beams.append(Beam.from_points(f"s{i}", q[i] - back * u[i], q[i] + ahead * u[i], kind))
        else:
            beams.append(Beam.from_points(f"l{i}", q[i], q[i] + u[i]))
    vel_world = rng.normal(size=(k, 2))
    signs = np.sign([b.normal @ v for b, v in zip(beams, vel_world, strict=True)])
    R = rotation(psi)
    return p, psi, beams, (p - q) @ R, vel_world @ R, signs


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    kinds=st.lists(st.sampled_from(["ray", "segment", "line"]), min_size=3, max_size=6),
)
def test_extents_keep_the_truth_and_only_poses_whose_crossings_lie_on_the_beams(
    seed: int, kinds: list[str]
) -> None:
    rng = np.random.default_rng(seed)
    p, psi, beams, disp, vel, signs = ray_scene(rng, len(kinds), kinds)
    lines = lines_array(beams)
    as_lines = poses_without_compass(lines, disp)
    on = poses_without_compass(beams, disp)
    assert contains(on, p, psi)
    assert len(on) <= len(as_lines)
    for row in as_lines:  # each line candidate is kept exactly when its points are on the beams
        kept = any(np.allclose(row, r) for r in on)
        assert kept == on_beams(beams, crossing_points(disp, row))
    signed = poses_without_compass(beams, disp, vel, signs)
    assert contains(signed, p, psi) and len(signed) <= len(on)


def test_rays_from_one_point_exclude_the_pi_twin_that_lines_keep() -> None:
    # three concurrent lines keep a twin rotated by π about their common point o (see below);
    # as rays from o that twin crosses the opposite half-lines, which are not the beams
    rng = np.random.default_rng(4)
    o = np.array([0.2, -0.1])
    ang = np.array([0.3, 2.1, 4.0])
    u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    rays = [Beam.ray(f"r{i}", o, u[i]) for i in range(3)]
    idx = [0, 1, 2, 0, 1]
    q = o + rng.uniform(0.1, 1.0, (5, 1)) * u[idx]
    psi, p = -0.4, np.array([0.5, 0.4])
    disp = (p - q) @ rotation(psi)
    crossed = [rays[i] for i in idx]
    twins = poses_without_compass(lines_array(crossed), disp)
    assert len(twins) == 2 and contains(twins, p, psi)
    alone = poses_without_compass(crossed, disp)
    assert len(alone) == 1 and contains(alone, p, psi)


def test_swap_line_rays_prune_twins_on_random_landmarks() -> None:
    # four landmarks, a random path, the first three crossings of swap lines on distinct lines
    from pipeline.claims.paths import random_path

    rng = np.random.default_rng(12)
    pruned = tried = 0
    while tried < 60:
        rays = swap_lines(rng.uniform(-1, 1, (4, 2)))
        path = random_path(rng)
        cr = detect_crossings(rays, path.t, path.xy)[:3]
        crossed = [rays[c.beam] for c in cr]
        if len(cr) < 3 or np.linalg.matrix_rank(lines_array(crossed)) < 3:
            continue  # fewer than three crossings, or concurrent / repeated lines
        tried += 1
        psi = rng.uniform(-np.pi, np.pi)
        now = np.array(cr[-1].point)
        disp = (now - np.array([c.point for c in cr])) @ rotation(psi)
        as_lines = poses_without_compass(lines_array(crossed), disp)
        on = poses_without_compass(crossed, disp)
        assert len(as_lines) == 2 and contains(on, now, psi)
        pruned += len(on) < len(as_lines)
    assert 5 < pruned < 55  # the rays often, not always, exclude the twin


def test_extent_tolerance_is_in_metres_at_the_ray_origin() -> None:
    ray = Beam.ray("r", [0.0, 0.0], [1.0, 0.0])
    assert on_beams([ray], [[0.0, 0.0]])
    assert on_beams([ray], [[-0.5 * EXTENT_TOL, 0.0]])
    assert not on_beams([ray], [[-2 * EXTENT_TOL, 0.0]])
    assert on_beams([ray], [[-2e-3, 0.0]], extent_tol=5e-3)  # noisy data: widen it


def test_mixed_lines_and_beams_are_rejected() -> None:
    with pytest.raises(ValueError, match="mixture"):
        poses_without_compass([Beam.ray("r", [0, 0], [1, 0]), [0.0, 1.0, 0.0]], np.zeros((2, 2)))


def test_position_for_rotation_and_pose_fits() -> None:
    rng = np.random.default_rng(21)
    p, psi, lines, disp, vel, signs = scene(rng, 2)
    assert position_for_rotation(lines, disp, psi) == pytest.approx(p, abs=1e-12)
    for offset in (0.0, 0.3, -2.0):  # Lemma 2: every rotation has a position
        pos = position_for_rotation(lines, disp, psi + offset)
        assert pose_fits(lines, disp, [*pos, psi + offset])
    assert not pose_fits(lines, disp, [*(p + 0.01), psi])
    assert directions_agree(lines, vel, signs, psi)
    assert not directions_agree(lines, vel, -signs, psi)
    with pytest.raises(ValueError, match="parallel"):
        position_for_rotation(np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 1.0]]), disp, psi)
