"""Pose candidates from beam crossings without a compass (paper sec. III-B, done exactly).

Without a compass the odometry is known only in its own frame, rotated by an unknown ``ψ`` from
the world frame. With the current position ``p`` and ``Δ_i`` the odometry-frame displacement since
crossing ``i``, the crossing point ``p − R(ψ)Δ_i`` lies on line ``i``:

    n_iᵀ p − cos ψ (a_i Δx_i + b_i Δy_i) − sin ψ (b_i Δx_i − a_i Δy_i) = −c_i,

k equations linear in ``(p_x, p_y, cos ψ, sin ψ)`` with ``cos²ψ + sin²ψ = 1``. Eliminating ``p`` by
least squares leaves the residual ``e(ψ) = ‖g − cos ψ h₁ − sin ψ h₂‖²`` (a trigonometric
polynomial of degree 2), whose minima are found exactly from the roots of a quartic.

What follows (checked numerically in the tests and the filtering stage):

* k = 2 non-parallel crossings: ``e ≡ 0``; every rotation has a position: a one-parameter family
  of poses, not "at most two" as the paper's Lemma 2 says.
* k = 3: the residual is one-dimensional, ``e = (γ₀ − γ₁ cos ψ − γ₂ sin ψ)²``: generically two
  poses (one double pose in the tangent case), not one as Corollary 2 says.
* k ≥ 4 (generic): one pose.
* The crossing directions (signs) often exclude one of the two k = 3 candidates.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .lines import normalize_lines, rotation

#: Relative tolerance on residuals below which a pose is consistent with the data.
DEFAULT_TOL = 1e-7
#: Candidates whose rotations differ by less than this (rad) are one pose.
MERGE_ANGLE = 1e-6


def _linear_system(
    lines: NDArray[np.float64], disp: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    a, b, c = lines[:, 0], lines[:, 1], lines[:, 2]
    mp = lines[:, :2]
    mc = -(a * disp[:, 0] + b * disp[:, 1])
    ms = -(b * disp[:, 0] - a * disp[:, 1])
    return mp, mc, ms, -c


def residual_polynomial(
    lines: ArrayLike, displacements: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(g, h1, h2, Q1)``: the residual ``ρ(ψ) = g − cos ψ h1 − sin ψ h2`` after eliminating the
    position (``Q1`` spans the normals' column space)."""
    arr = normalize_lines(lines)
    disp = np.asarray(displacements, dtype=float).reshape(-1, 2)
    mp, mc, ms, r = _linear_system(arr, disp)
    q1, _ = np.linalg.qr(mp)

    def perp(v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(v - q1 @ (q1.T @ v))

    return perp(r), perp(mc), perp(ms), q1


def _trig_coefficients(
    g: NDArray[np.float64], h1: NDArray[np.float64], h2: NDArray[np.float64]
) -> tuple[float, float, float, float]:
    """``(α1, β1, α2, β2)`` with e(ψ) = α0 + α1 cos ψ + β1 sin ψ + α2 cos 2ψ + β2 sin 2ψ."""
    return (
        float(-2 * g @ h1),
        float(-2 * g @ h2),
        float(0.5 * (h1 @ h1 - h2 @ h2)),
        float(h1 @ h2),
    )


def _local_minima(
    g: NDArray[np.float64], h1: NDArray[np.float64], h2: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The local minima of e(ψ) = ‖g − cos ψ h1 − sin ψ h2‖² in (−π, π].

    ``e'(ψ)·2z²`` with ``z = exp(iψ)`` is a quartic in z; its unit-modulus roots are the
    stationary points, kept when ``e'' ≥ 0``.
    """
    a1, b1, a2, b2 = _trig_coefficients(g, h1, h2)
    coeffs = np.array([2 * b2 + 2j * a2, b1 + 1j * a1, 0.0, b1 - 1j * a1, 2 * b2 - 2j * a2])
    scale = float(np.abs(coeffs).max())
    if scale == 0.0:
        return np.zeros(0)
    coeffs = np.where(np.abs(coeffs) < 1e-14 * scale, 0.0, coeffs)
    nz = np.flatnonzero(coeffs != 0)
    roots = np.roots(coeffs[nz[0] :])
    psi = np.angle(roots[np.abs(np.abs(roots) - 1.0) < 1e-3])
    curv = (
        -a1 * np.cos(psi) - b1 * np.sin(psi) - 4 * a2 * np.cos(2 * psi) - 4 * b2 * np.sin(2 * psi)
    )
    return np.asarray(psi[curv >= -1e-9 * scale])


def _refine(
    psi: float, g: NDArray[np.float64], h1: NDArray[np.float64], h2: NDArray[np.float64]
) -> float:
    """Gauss-Newton on ρ(ψ), a few steps (converges quadratically at a zero residual)."""
    for _ in range(60):
        c, s = np.cos(psi), np.sin(psi)
        rho = g - c * h1 - s * h2
        jac = s * h1 - c * h2
        jj = float(jac @ jac)
        if jj == 0.0:
            break
        step = -float(jac @ rho) / jj
        psi += step
        if abs(step) < 1e-15:
            break
    return float(np.arctan2(np.sin(psi), np.cos(psi)))


def poses_without_compass(
    lines: ArrayLike,
    displacements: ArrayLike,
    velocities: ArrayLike | None = None,
    signs: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
) -> NDArray[np.float64]:
    """Every pose consistent with k crossings when the robot has no compass.

    Parameters
    ----------
    lines
        Shape (k, 3), rows ``(a, b, c)`` of the crossed beams, in crossing order.
    displacements
        Shape (k, 2): odometry-frame displacement (m) from crossing i to now.
    velocities
        Shape (k, 2), optional: odometry-frame velocity at crossing i (any positive scale).
    signs
        Shape (k,), optional: +1 when ``a·x + b·y + c`` went from negative to positive at crossing
        i, −1 otherwise. With ``velocities``, candidates that would cross a beam the wrong way
        are discarded.
    tol
        Relative tolerance on the residual (in units of the data's size) within which a pose is
        consistent; with noisy data the best poses within it are returned.

    Returns
    -------
    ndarray (m, 3)
        Rows ``(x, y, ψ)``: current position in the world (m) and rotation of the odometry frame
        in the world (rad, in (−π, π]), sorted by ψ, duplicates merged. ``m = 0`` when the signs
        exclude every candidate.

    Raises
    ------
    ValueError
        When the data determine infinitely many poses: fewer than three crossings, all beams
        parallel, or displacements that carry no rotation information (e.g. all zero).
    """
    arr = normalize_lines(lines)
    disp = np.asarray(displacements, dtype=float).reshape(-1, 2)
    k = arr.shape[0]
    if disp.shape[0] != k:
        raise ValueError("lines and displacements must have the same length")
    if k < 3:
        raise ValueError(
            f"{k} crossing(s) determine a one-parameter family of poses: every rotation of the "
            "odometry frame has a position; at least 3 crossings are needed"
        )
    mp, mc, ms, r = _linear_system(arr, disp)
    if np.linalg.matrix_rank(mp, tol=1e-9) < 2:
        raise ValueError("all beams are parallel: the position along them is undetermined")
    g, h1, h2, _ = residual_polynomial(arr, disp)
    size = float(np.linalg.norm(r) + np.linalg.norm(mc) + np.linalg.norm(ms)) + 1e-300
    hn = float(np.hypot(np.linalg.norm(h1), np.linalg.norm(h2)))
    if hn <= 1e-9 * size:
        raise ValueError(
            "the displacements carry no information on the rotation (e.g. all zero): "
            "infinitely many poses"
        )
    angles = _local_minima(g, h1, h2)
    if angles.size == 0:
        raise ValueError("degenerate data: the residual does not depend on the rotation")
    refined = np.array([_refine(float(p), g, h1, h2) for p in angles])

    def err(psi: float) -> float:
        rho = g - np.cos(psi) * h1 - np.sin(psi) * h2
        return float(rho @ rho)

    values = np.array([err(p) for p in refined])
    best = float(values.min())
    threshold = best + (tol * size) ** 2
    cands = sorted(float(p) for p, v in zip(refined, values, strict=True) if v <= threshold)
    merged: list[float] = []
    for p in cands:
        if not merged or abs(np.angle(np.exp(1j * (p - merged[-1])))) > MERGE_ANGLE:
            merged.append(p)
    if len(merged) > 1 and abs(np.angle(np.exp(1j * (merged[0] - merged[-1])))) <= MERGE_ANGLE:
        merged.pop()

    out = []
    for psi in merged:
        rhs = r - mc * np.cos(psi) - ms * np.sin(psi)
        pos, *_ = np.linalg.lstsq(mp, rhs, rcond=None)
        out.append((float(pos[0]), float(pos[1]), float(psi)))
    poses = np.array(out, dtype=float).reshape(-1, 3)

    if velocities is not None and signs is not None:
        vel = np.asarray(velocities, dtype=float).reshape(-1, 2)
        sg = np.sign(np.asarray(signs, dtype=float).reshape(-1))
        keep = []
        for row in poses:
            world_v = vel @ rotation(row[2]).T
            predicted = np.sign(arr[:, 0] * world_v[:, 0] + arr[:, 1] * world_v[:, 1])
            keep.append(bool(np.all(predicted == sg)))
        poses = poses[np.array(keep, dtype=bool)] if keep else poses
    return poses[np.argsort(poses[:, 2])] if poses.size else poses
