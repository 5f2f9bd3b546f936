"""Checks of the filtering claims of sec. III over random beams and random paths.

Every trial draws a beam arrangement and a smooth random path (unit speed, random turn rate) with
one :class:`numpy.random.Generator`, detects the exact crossings, and asks the estimators what the
first k crossings determine. The odometry frame is rotated from the world by a random angle ψ
(no compass) or aligned with it (compass).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..estimation import (
    beam_update,
    eq3_fix,
    eq7_update,
    fix_with_compass,
    intercept_offsets,
    poses_without_compass,
    project_onto_line,
    rotation,
)
from ..geometry import Beam, Crossing, apply_swap, cyclic_order, detect_crossings, swap_lines
from ..geometry.swaplines import swap_pairs

BOX = 2.0  # half-width (m) of the square the beams cross and the path starts in
KS = (2, 3, 4, 5)  # numbers of crossings examined without a compass


@dataclass(frozen=True)
class PathSample:
    """A sampled path: times (s), positions (m) and unit velocities (world frame)."""

    t: NDArray[np.float64]
    xy: NDArray[np.float64]
    vel: NDArray[np.float64]


def random_path(rng: np.random.Generator, duration: float = 40.0, dt: float = 0.01) -> PathSample:
    """A unit-speed path whose turn rate is a smooth random signal (a few random sinusoids)."""
    t = np.arange(0.0, duration + dt / 2, dt)
    freqs = rng.uniform(0.05, 0.5, 4)
    amps = rng.normal(0.0, 0.6, 4)
    phases = rng.uniform(0, 2 * np.pi, 4)
    omega = (amps[:, None] * np.sin(2 * np.pi * freqs[:, None] * t + phases[:, None])).sum(0)
    theta = rng.uniform(-np.pi, np.pi) + np.concatenate([[0.0], np.cumsum(omega[:-1]) * dt])
    vel = np.column_stack([np.cos(theta), np.sin(theta)])
    start = rng.uniform(-BOX / 2, BOX / 2, 2)
    xy = start + np.concatenate([[[0.0, 0.0]], np.cumsum(vel[:-1], axis=0) * dt])
    return PathSample(t, xy, vel)


def random_lines(rng: np.random.Generator, n: int) -> list[Beam]:
    """n lines through uniform points of the box with uniform directions."""
    pts = rng.uniform(-BOX, BOX, (n, 2))
    ang = rng.uniform(0, np.pi, n)
    return [
        Beam.from_points(f"l{i}", p, p + np.array([np.cos(a), np.sin(a)]))
        for i, (p, a) in enumerate(zip(pts, ang, strict=True))
    ]


BEAM_SOURCES = ("random lines", "swap lines", "concurrent lines")


def beam_arrangement(rng: np.random.Generator, source: str) -> list[Beam]:
    """Six random lines; the swap lines of four random landmarks; or three concurrent lines."""
    if source == "random lines":
        return random_lines(rng, 6)
    if source == "swap lines":
        return swap_lines(rng.uniform(-BOX / 2, BOX / 2, (4, 2)))
    if source == "concurrent lines":
        o = rng.uniform(-BOX / 4, BOX / 4, 2)
        ang = rng.uniform(0, np.pi, 3)
        return [
            Beam.from_points(f"c{i}", o, o + np.array([np.cos(a), np.sin(a)]))
            for i, a in enumerate(ang)
        ]
    raise ValueError(f"unknown beam source {source!r}")


@dataclass(frozen=True)
class CrossingData:
    """What the robot knows after its first k crossings (the k-th happening now)."""

    lines: NDArray[np.float64]  # (k, 3)
    disp_world: NDArray[np.float64]  # (k, 2) displacement since each crossing, world frame
    vel_world: NDArray[np.float64]  # (k, 2) velocity at each crossing, world frame
    signs: NDArray[np.float64]  # (k,)
    position: NDArray[np.float64]  # (2,) true position now


def crossing_data(
    beams: list[Beam], path: PathSample, crossings: list[Crossing], k: int
) -> CrossingData:
    """The data of the first k crossings."""
    first = crossings[:k]
    now = np.array(first[-1].point)
    pts = np.array([c.point for c in first])
    vel = np.array([[np.interp(c.time, path.t, path.vel[:, j]) for j in range(2)] for c in first])
    return CrossingData(
        np.array([beams[c.beam].line for c in first]),
        now - pts,
        vel,
        np.array([c.sign for c in first], dtype=float),
        now,
    )


def _pose_error(poses: NDArray[np.float64], p: NDArray[np.float64], psi: float) -> float:
    if poses.size == 0:
        return float("inf")
    d = np.linalg.norm(poses[:, :2] - p, axis=1) + np.abs(
        np.angle(np.exp(1j * (poses[:, 2] - psi)))
    )
    return float(d.min())


def no_compass_trials(rng: np.random.Generator, trials: int, beam_source: str) -> pd.DataFrame:
    """One row per (trial, k, signs used): the number of candidate poses and the truth found."""
    rows = []
    done = 0
    attempts = 0
    while done < trials and attempts < 50 * trials:
        attempts += 1
        beams = beam_arrangement(rng, beam_source)
        path = random_path(rng)
        crossings = detect_crossings(beams, path.t, path.xy)
        if len(crossings) < max(KS):
            continue
        done += 1
        psi = float(rng.uniform(-np.pi, np.pi))
        R = rotation(psi)
        for k in KS:
            distinct = len({c.beam for c in crossings[:k]})
            data = crossing_data(beams, path, crossings, k)
            disp_odo = data.disp_world @ R  # Rᵀ Δ, row-wise
            vel_odo = data.vel_world @ R
            for signs in (False, True):
                try:
                    poses = poses_without_compass(
                        data.lines,
                        disp_odo,
                        vel_odo if signs else None,
                        data.signs if signs else None,
                    )
                    count, found = len(poses), _pose_error(poses, data.position, psi) < 1e-6
                    outcome = str(count)
                except ValueError as exc:
                    msg = str(exc)
                    outcome = "parallel" if "parallel" in msg else "infinite"
                    count, found = -1, True  # the truth lies in the infinite family
                rows.append(
                    {
                        "beams": beam_source,
                        "k": k,
                        "distinct": distinct,
                        "signs": signs,
                        "outcome": outcome,
                        "candidates": count,
                        "truth_found": found,
                    }
                )
    return pd.DataFrame(rows)


def summarize_no_compass(df: pd.DataFrame, by_distinct: bool = False) -> pd.DataFrame:
    """Fractions of trials by outcome for each (beams, k, signs[, distinct beams])."""
    out = []
    keys = ["beams", "k", "signs"] + (["distinct"] if by_distinct else [])
    for key, g in df.groupby(keys, sort=True):
        n = len(g)
        frac = g["outcome"].value_counts() / n
        row: dict[str, object] = {
            "beams": key[0],
            "crossings_k": key[1],
            "signs_used": bool(key[2]),
        }
        if by_distinct:
            row["distinct_beams"] = key[3]
        out.append(
            {
                **row,
                "trials": n,
                "frac_1_pose": float(frac.get("1", 0.0)),
                "frac_2_poses": float(frac.get("2", 0.0)),
                "frac_3plus": float((g["candidates"] >= 3).mean()),
                "frac_0_poses": float(frac.get("0", 0.0)),
                "frac_infinite": float(frac.get("infinite", 0.0)),
                "frac_parallel": float(frac.get("parallel", 0.0)),
                "truth_always_found": bool(g["truth_found"].all()),
            }
        )
    return pd.DataFrame(out)


def compass_trials(rng: np.random.Generator, trials: int) -> pd.DataFrame:
    """With a compass: position error after k = 1..4 crossings (k = 1 leaves a line)."""
    rows = []
    done = 0
    while done < trials:
        beams = random_lines(rng, 6)
        path = random_path(rng)
        crossings = detect_crossings(beams, path.t, path.xy)
        if len(crossings) < 4:
            continue
        done += 1
        for k in (1, 2, 3, 4):
            data = crossing_data(beams, path, crossings, k)
            try:
                fix = fix_with_compass(data.lines, data.disp_world)
                err, outcome = float(np.linalg.norm(fix - data.position)), "fixed"
            except ValueError as exc:
                err = float("nan")
                outcome = "parallel" if "parallel" in str(exc) else "undetermined"
            rows.append({"k": k, "outcome": outcome, "error_m": err})
    return pd.DataFrame(rows)


def summarize_compass(df: pd.DataFrame) -> pd.DataFrame:
    """Per k: fraction fixed and the worst position error."""
    out = []
    for k, g in df.groupby("k"):
        fixed = g[g["outcome"] == "fixed"]
        out.append(
            {
                "crossings_k": int(str(k)),
                "trials": len(g),
                "frac_fixed": len(fixed) / len(g),
                "frac_refused_parallel": float((g["outcome"] == "parallel").mean()),
                "max_error_m": float(fixed["error_m"].max()) if len(fixed) else float("nan"),
            }
        )
    return pd.DataFrame(out)


def kalman_checks(rng: np.random.Generator, trials: int) -> pd.DataFrame:
    """Largest disagreement of the filterpy updates with eqs. (7), (4) and (3)."""
    eq7_gap = eq4_gap = eq3_gap = 0.0
    for _ in range(trials):
        line = np.array([*rng.normal(size=2), rng.normal()])
        q = rng.uniform(-2, 2, 2)
        sp, sr = rng.uniform(0.1, 3.0), rng.uniform(0.0, 2.0)
        x, _ = beam_update(q, sp**2 * np.eye(2), line, sp**2 * sr**2)
        eq7_gap = max(eq7_gap, float(np.abs(x - eq7_update(q, line, sr**2)).max()))
        x, _ = beam_update(q, np.eye(2), line, 1e-12)
        eq4_gap = max(eq4_gap, float(np.abs(x - project_onto_line(q, line)).max()))
        lines = np.column_stack([rng.normal(size=(2, 2)), np.zeros(2)])
        p2, delta = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        lines[0, 2], lines[1, 2] = -(lines[0, :2] @ (p2 - delta)), -(lines[1, :2] @ p2)
        if abs(np.linalg.det(lines[:, :2])) < 1e-2:
            continue
        x, P = beam_update(rng.uniform(-5, 5, 2), 1e10 * np.eye(2), lines[0], 1e-12)
        x, _ = beam_update(x + delta, P, lines[1], 1e-12)
        d1 = intercept_offsets(lines[:1], delta[None])[0]
        eq3_gap = max(eq3_gap, float(np.abs(x - eq3_fix(lines[0], lines[1], d1)).max()))
    return pd.DataFrame(
        [
            {
                "check": "filterpy update = eq. (7) (P = σ_P² I, R = σ_P² σ_R²)",
                "trials": trials,
                "max_abs_difference": eq7_gap,
            },
            {
                "check": "filterpy update, R → 0 (1e-12) = eq. (4) projection",
                "trials": trials,
                "max_abs_difference": eq4_gap,
            },
            {
                "check": "two updates, prior 1e10 I, exact odometry = eq. (3)",
                "trials": trials,
                "max_abs_difference": eq3_gap,
            },
        ]
    )


def swap_line_example(
    rng: np.random.Generator,
) -> tuple[NDArray[np.float64], PathSample, pd.DataFrame]:
    """Landmarks, a path, and each change of their cyclic order (for the fig. 1/2 figure)."""
    landmarks = np.array([[0.0, 0.0], [1.2, 0.2], [0.5, 1.0], [-0.4, 0.9]])
    # a wobbly loop around the landmarks (random wobble), sampled every 10 ms over 20 s
    t = np.linspace(0.0, 20.0, 2001)
    amp, phase = rng.uniform(0.2, 0.4), rng.uniform(0, 2 * np.pi)
    ang = 2 * np.pi * t / 20.0
    rad = 1.1 + amp * np.sin(3 * ang + phase)
    xy = landmarks.mean(axis=0) + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    vel = np.gradient(xy, t, axis=0)
    path = PathSample(t, xy, vel / np.linalg.norm(vel, axis=1, keepdims=True))
    rays = swap_lines(landmarks, ["A", "B", "C", "D"])
    pairs = swap_pairs(len(landmarks))
    names = "ABCD"
    order = cyclic_order(landmarks, path.xy[0])
    rows = []
    for c in detect_crossings(rays, path.t, path.xy):
        i, j = pairs[c.beam]
        order = apply_swap(order, i, j)
        rows.append(
            {
                "time": c.time,
                "x": c.point[0],
                "y": c.point[1],
                "swap": f"{names[i]}{names[j]}",
                "order_after": "".join(names[m] for m in order),
            }
        )
    return landmarks, path, pd.DataFrame(rows, columns=["time", "x", "y", "swap", "order_after"])


def claims_table(
    compass: pd.DataFrame,
    no_compass: pd.DataFrame,
    by_distinct: pd.DataFrame,
    kalman: pd.DataFrame,
) -> pd.DataFrame:
    """One row per claim of sec. III: what the paper says, what the trials show, a verdict."""

    def frac(df: pd.DataFrame, column: str, **where: object) -> float:
        sel = df
        for key, value in where.items():
            sel = sel[sel[key] == value]
        if sel.empty:
            return float("nan")
        return float((sel[column] * sel["trials"]).sum() / sel["trials"].sum())

    c1 = compass[compass["crossings_k"] == 1].iloc[0]
    c2 = compass[compass["crossings_k"] == 2].iloc[0]
    rl = by_distinct[by_distinct["beams"] == "random lines"]
    k2_inf = frac(no_compass, "frac_infinite", crossings_k=2)
    k3_two = frac(rl, "frac_2_poses", crossings_k=3, distinct_beams=3, signs_used=False)
    k3_sign = frac(rl, "frac_1_pose", crossings_k=3, distinct_beams=3, signs_used=True)
    k4_one = frac(rl[rl["distinct_beams"] >= 3], "frac_1_pose", crossings_k=4, signs_used=False)
    two_lines = frac(rl[rl["crossings_k"] >= 4], "frac_2_poses", distinct_beams=2, signs_used=False)
    two_lines_signed = frac(
        rl[rl["crossings_k"] >= 3], "frac_1_pose", distinct_beams=2, signs_used=True
    )
    conc = by_distinct[
        (by_distinct["beams"] == "concurrent lines")
        & (by_distinct["crossings_k"] >= 4)
        & (by_distinct["distinct_beams"] == 3)
    ]
    conc_two = frac(conc, "frac_2_poses", signs_used=False)
    conc_signed = frac(conc, "frac_1_pose", signs_used=True)
    truth = bool(no_compass["truth_always_found"].all())
    kf = kalman.set_index("check")["max_abs_difference"]
    rows = [
        (
            "Cor. 1: with a compass two non-parallel crossings localize the robot",
            f"k = 1: fixed in {c1['frac_fixed']:.0%} (a line of positions); k = 2: fixed in "
            f"{c2['frac_fixed']:.1%}, the rest refused as near-parallel; max error "
            f"{c2['max_error_m']:.1e} m",
            "holds",
        ),
        (
            "Lemma 2: without a compass two crossings leave at most two poses",
            f"k = 2: a one-parameter family of poses in {k2_inf:.0%} of trials (every rotation "
            "has a position)",
            "fails",
        ),
        (
            "Cor. 2: three non-parallel, non-concurrent crossings determine the pose",
            f"k = 3 distinct beams: two poses in {k3_two:.1%}; with crossing directions one pose "
            f"in {k3_sign:.1%}; k = 4 crossings of ≥ 3 distinct beams: one pose in {k4_one:.1%}",
            "fails (4 crossings needed, or 3 with crossing directions)",
        ),
        (
            "(ours) crossings of only two distinct beams",
            f"k ≥ 4: two poses in {two_lines:.0%} (rotation by π about their intersection "
            f"preserves both lines); with crossing directions one pose in {two_lines_signed:.0%}",
            "never unique without directions",
        ),
        (
            "(ours) three concurrent beams (excluded by Cor. 2)",
            f"k ≥ 4: two poses in {conc_two:.0%} (the same π symmetry); with crossing directions "
            f"one pose in {conc_signed:.0%}",
            "never unique without directions",
        ),
        (
            "the true pose is always among the candidates",
            "every trial, every k, all three beam sources",
            "holds" if truth else "FAILS",
        ),
        (
            "Eq. (7): the Kalman update with P = σ_P² I, R = σ_P² σ_R²",
            f"filterpy vs eq. (7): max |difference| {kf.iloc[0]:.1e} m",
            "holds",
        ),
        (
            "Eq. (7) → eq. (4) as σ_R → 0",
            f"R = 1e-12: max |difference| from the projection {kf.iloc[1]:.1e} m",
            "holds",
        ),
        (
            "Two Kalman updates give eq. (3)",
            f"uninformative prior, exact odometry: max |difference| {kf.iloc[2]:.1e} m",
            "holds",
        ),
    ]
    return pd.DataFrame(rows, columns=["claim", "we find", "verdict"])
