"""Checks of the filtering claims of sec. III over random beams and random paths.

The computation behind the sec. III stage (:mod:`pipeline.stages.filtering`).

Every trial draws a beam arrangement and a smooth random path (unit speed, random turn rate) with
one :class:`numpy.random.Generator`, detects the exact crossings, and asks the estimators what the
first k crossings determine. The odometry frame is rotated from the world by a random angle ψ
(no compass) or aligned with it (compass).

Every verdict of :func:`claims_table` is computed from the trials: a claim is tested on the cases
that meet its premise; a case where the estimator refuses (parallel or degenerate beams) is a
refusal, counted apart and never as support; the claim *holds* when no answered case contradicts
it, *fails* when one does, and is *untested* when no case was answered.
"""

from __future__ import annotations

from collections.abc import Callable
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
from ..estimation.compass import MAX_CONDITION, condition_number
from ..estimation.no_compass import directions_agree, pose_fits, position_for_rotation
from ..geometry import Beam, Crossing, apply_swap, cyclic_order, detect_crossings, swap_lines
from ..geometry.swaplines import swap_pairs

BOX = 2.0  # half-width (m) of the square the beams cross and the path starts in
KS = (2, 3, 4, 5)  # numbers of crossings examined without a compass
#: Rotation offsets (rad) of the probes that exhibit the k = 2 family: ψ and ψ ± each offset. The
#: family is an interval of rotations around ψ (all of them for whole lines); near an end of a ray
#: or segment it may be short on one side, hence the smaller offsets.
PROBES = (1e-3, 1e-4, 1e-5)
#: A candidate within this pose error (m + rad) of the truth is the truth.
TRUTH_TOL = 1e-6
#: Distance (m) from its line within which a probe's crossing point counts as on it.
FIT_TOL = 1e-9
#: A compass fix within this distance (m) of the truth is correct (exact data: ~1e-13 m).
FIX_TOL = 1e-9
#: Odometry error of the noisy compass check: standard deviation per axis, per metre travelled.
ODOMETRY_ERROR = 0.01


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
    beams: tuple[Beam, ...]  # the crossed beams, with their extents
    travelled: NDArray[np.float64]  # (k,) distance (m) travelled since each crossing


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
        tuple(beams[c.beam] for c in first),
        np.array([first[-1].time - c.time for c in first]),  # unit speed: time = distance
    )


def distinct_lines(lines: NDArray[np.float64], tol: float = 1e-9) -> NDArray[np.float64]:
    """The distinct supporting lines among rows ``(a, b, c)`` (normalized, identified up to sign).

    The two swap-line rays of a landmark pair lie on one line: they count once.
    """
    arr = np.asarray(lines, dtype=float).reshape(-1, 3)
    arr = arr / np.hypot(arr[:, 0], arr[:, 1])[:, None]
    flip = (arr[:, 0] < -tol) | ((np.abs(arr[:, 0]) <= tol) & (arr[:, 1] < 0))
    arr = np.where(flip[:, None], -arr, arr)
    out: list[NDArray[np.float64]] = []
    for row in arr:
        if not any(float(np.abs(row - u).max()) <= tol for u in out):
            out.append(row)
    return np.array(out).reshape(-1, 3)


def arrangement(lines: NDArray[np.float64], tol: float = 1e-9) -> str:
    """How the supporting lines of crossed beams lie (the premises of Lemma 2 and Corollary 2).

    ``"one line"``; ``"parallel"`` (two of the distinct lines are parallel); ``"two lines"``
    (exactly two, crossing); ``"concurrent"`` (three or more through one point: the stacked
    ``(a, b, c)`` have rank 2); ``"general"`` (three or more non-parallel lines without a
    common point, Corollary 2's premise).
    """
    uniq = distinct_lines(lines, tol)
    if len(uniq) == 1:
        return "one line"
    n = uniq[:, :2]
    cross = np.abs(n[:, None, 0] * n[None, :, 1] - n[:, None, 1] * n[None, :, 0])
    if np.any(cross[np.triu_indices(len(uniq), 1)] <= tol):
        return "parallel"
    if len(uniq) == 2:
        return "two lines"
    sv = np.linalg.svd(uniq, compute_uv=False)
    return "concurrent" if sv[2] <= tol * sv[0] else "general"


def _pose_error(poses: NDArray[np.float64], p: NDArray[np.float64], psi: float) -> float:
    if poses.size == 0:
        return float("inf")
    d = np.linalg.norm(poses[:, :2] - p, axis=1) + np.abs(
        np.angle(np.exp(1j * (poses[:, 2] - psi)))
    )
    return float(d.min())


def _refusal(exc: ValueError) -> str:
    return "parallel" if "parallel" in str(exc) else "degenerate"


def _family_probes(
    data: CrossingData,
    disp_odo: NDArray[np.float64],
    vel_odo: NDArray[np.float64] | None,
    psi: float,
) -> tuple[int, bool]:
    """How many of the rotations ψ, ψ ± PROBES have a pose that fits the data (distinct poses).

    For each rotation the position comes from the compass fix on the rotated displacements
    (:func:`~pipeline.estimation.no_compass.position_for_rotation`); the pose fits when both
    crossing points lie on their lines and beams (and, with ``vel_odo``, the directions agree).
    Returns the number of fitting probes and whether the probe at the true ψ is the truth.
    Raises ``ValueError`` for parallel lines.
    """
    fits = 0
    truth = False
    for offset in (0.0, *PROBES, *(-p for p in PROBES)):
        pos = position_for_rotation(data.lines, disp_odo, psi + offset)
        pose = np.array([pos[0], pos[1], psi + offset])
        ok = pose_fits(data.beams, disp_odo, pose, tol=FIT_TOL)
        if vel_odo is not None:
            ok = ok and directions_agree(data.lines, vel_odo, data.signs, psi + offset)
        fits += int(ok)
        if offset == 0.0:
            truth = ok and float(np.linalg.norm(pos - data.position)) < TRUTH_TOL
    return fits, truth


def no_compass_trials(rng: np.random.Generator, trials: int, beam_source: str) -> pd.DataFrame:
    """One row per (trial, k, signs used): the candidate poses and whether the truth is among them.

    Columns: ``beams`` (source), ``trial``, ``k``, ``distinct`` (distinct beams crossed),
    ``arrangement`` (of their supporting lines, :func:`arrangement`), ``whole_lines`` (every
    crossed beam is a whole line), ``signs``, ``outcome`` (``"1"``, ``"2"``, … candidates;
    ``"family"`` for k = 2 when three or more probes of :func:`_family_probes` fit; or
    ``"refused"``), ``reason`` (of a refusal), ``candidates`` (−1 for a family),
    ``candidates_as_lines`` (the count when every beam is taken as its whole line, as before the
    extents were used) and ``truth_found`` (NA when refused: a refusal finds nothing).

    k = 2 is not handed to :func:`~pipeline.estimation.poses_without_compass` (which refuses
    fewer than three crossings by construction): the family of Lemma 2 is exhibited instead.
    """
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
            data = crossing_data(beams, path, crossings, k)
            disp_odo = data.disp_world @ R  # Rᵀ Δ, row-wise
            vel_odo = data.vel_world @ R
            whole = all(b.kind == "line" for b in data.beams)
            layout = arrangement(data.lines)
            for signs in (False, True):
                reason = ""
                found: bool | None
                try:
                    if k == 2:
                        fits, found = _family_probes(
                            data, disp_odo, vel_odo if signs else None, psi
                        )
                        count = -1 if fits >= 3 else fits
                        outcome = "family" if fits >= 3 else str(fits)
                        as_lines = count
                    else:
                        vel, sg = (vel_odo, data.signs) if signs else (None, None)
                        poses = poses_without_compass(data.beams, disp_odo, vel, sg)
                        count, outcome = len(poses), str(len(poses))
                        found = _pose_error(poses, data.position, psi) < TRUTH_TOL
                        as_lines = (
                            count
                            if whole
                            else len(poses_without_compass(data.lines, disp_odo, vel, sg))
                        )
                except ValueError as exc:
                    outcome, reason, count, as_lines, found = "refused", _refusal(exc), 0, 0, None
                rows.append(
                    {
                        "beams": beam_source,
                        "trial": done - 1,
                        "k": k,
                        "distinct": len({c.beam for c in crossings[:k]}),
                        "arrangement": layout,
                        "whole_lines": whole,
                        "signs": signs,
                        "outcome": outcome,
                        "reason": reason,
                        "candidates": count,
                        "candidates_as_lines": as_lines,
                        "truth_found": found,
                    }
                )
    df = pd.DataFrame(rows)
    if not df.empty:
        df["truth_found"] = df["truth_found"].astype("boolean")
    return df


def summarize_no_compass(df: pd.DataFrame, by_arrangement: bool = False) -> pd.DataFrame:
    """Per (beams, k, signs[, arrangement]): outcome fractions (of trials) and counts.

    ``refused`` counts refusals (also as ``frac_refused``); ``frac_pruned_by_extent`` is the
    fraction of trials where the beams' extents removed a candidate that their whole lines
    admit; ``truth_missed`` counts answered trials whose candidates miss the true pose.
    """
    out = []
    keys = ["beams", "k", "signs"] + (["arrangement"] if by_arrangement else [])
    for key, g in df.groupby(keys, sort=True):
        n = len(g)
        frac = g["outcome"].value_counts() / n
        row: dict[str, object] = {
            "beams": key[0],
            "crossings_k": key[1],
            "signs_used": bool(key[2]),
        }
        if by_arrangement:
            row["arrangement"] = key[3]
        answered = g[g["outcome"] != "refused"]
        out.append(
            {
                **row,
                "trials": n,
                "refused": int((g["outcome"] == "refused").sum()),
                "frac_1_pose": float(frac.get("1", 0.0)),
                "frac_2_poses": float(frac.get("2", 0.0)),
                "frac_3plus": float((g["candidates"] >= 3).mean()),
                "frac_0_poses": float(frac.get("0", 0.0)),
                "frac_family": float(frac.get("family", 0.0)),
                "frac_refused": float(frac.get("refused", 0.0)),
                "frac_pruned_by_extent": float(
                    (answered["candidates"] < answered["candidates_as_lines"]).sum() / n
                ),
                "truth_missed": int((~answered["truth_found"].astype(bool)).sum()),
            }
        )
    return pd.DataFrame(out)


def compass_trials(rng: np.random.Generator, trials: int) -> pd.DataFrame:
    """With a compass: the fix after k = 1..4 crossings, exact and with odometry error.

    Columns: ``k``, ``distinct_lines``, ``condition`` (κ of the normals), ``outcome``
    (``"fixed"``, ``"refused"``; k = 1 is ``"undetermined"``), ``reason`` (``"one line"`` for
    re-crossings of one beam, ``"near-parallel"`` for distinct beams with κ above
    :data:`~pipeline.estimation.compass.MAX_CONDITION`), ``error_m`` (exact data),
    ``noisy_error_m`` (each displacement off by a normal error of ODOMETRY_ERROR per metre
    travelled, per axis), ``gain`` (change of the fix over the largest change of a ``d_i``) and
    ``gain_bound`` (√(1 + κ²)). Refused near-parallel fixes are also computed without the bound,
    to show what they would have been (``noisy_error_m``).
    """
    noise_rng = rng.spawn(1)[0]  # the beams and paths stay those of the same seed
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
            kappa = condition_number(data.lines)
            row: dict[str, object] = {
                "k": k,
                "distinct_lines": len(distinct_lines(data.lines)),
                "condition": kappa,
                "reason": "",
                "error_m": float("nan"),
                "noisy_error_m": float("nan"),
                "gain": float("nan"),
                "gain_bound": float(np.sqrt(1.0 + kappa**2)),
            }
            if k == 1:  # a single crossing leaves a line of positions
                row["outcome"], row["reason"] = "undetermined", "one crossing"
                rows.append(row)
                continue
            try:
                fix = fix_with_compass(data.lines, data.disp_world)
                row["outcome"] = "fixed"
                row["error_m"] = float(np.linalg.norm(fix - data.position))
            except ValueError:
                row["outcome"] = "refused"
                row["reason"] = "one line" if row["distinct_lines"] == 1 else "near-parallel"
                if row["reason"] == "one line":
                    rows.append(row)
                    continue
                fix = fix_with_compass(data.lines, data.disp_world, max_condition=np.inf)
            delta = noise_rng.normal(size=(k, 2)) * (ODOMETRY_ERROR * data.travelled)[:, None]
            noisy = fix_with_compass(data.lines, data.disp_world + delta, max_condition=np.inf)
            dd = float(np.abs(intercept_offsets(data.lines, delta)).max())  # normalized lines
            row["noisy_error_m"] = float(np.linalg.norm(noisy - data.position))
            row["gain"] = float(np.linalg.norm(noisy - fix)) / dd if dd > 0 else 0.0
            rows.append(row)
    return pd.DataFrame(rows)


def summarize_compass(df: pd.DataFrame) -> pd.DataFrame:
    """Per k: fixes and refusals by cause, the worst exact error, and the noisy fixes.

    ``max_condition_distinct`` is the largest κ of crossings of at least two distinct lines: below
    10⁶ it shows that the old bound refused re-crossings only. ``max_gain_ratio`` is the largest
    ``gain / √(1 + κ²)`` of the fixes (at most 1: the bound of the compass module);
    ``refused_noisy_median_m`` is the median noisy error the refused near-parallel fixes would
    have had.
    """
    out = []
    for k, g in df.groupby("k"):
        fixed = g[g["outcome"] == "fixed"]
        distinct = g[g["distinct_lines"] >= 2]
        near = g[g["reason"] == "near-parallel"]
        n = len(g)
        out.append(
            {
                "crossings_k": int(str(k)),
                "trials": n,
                "fixed": len(fixed),
                "refused_one_line": int((g["reason"] == "one line").sum()),
                "refused_near_parallel": len(near),
                "frac_fixed": len(fixed) / n,
                "max_error_m": float(fixed["error_m"].max()) if len(fixed) else float("nan"),
                "max_condition_distinct": (
                    float(distinct["condition"].max()) if len(distinct) else float("nan")
                ),
                "noisy_median_error_m": float(fixed["noisy_error_m"].median()),
                "noisy_max_error_m": float(fixed["noisy_error_m"].max()),
                "max_gain_ratio": float((fixed["gain"] / fixed["gain_bound"]).max()),
                "refused_noisy_median_m": float(near["noisy_error_m"].median()),
            }
        )
    return pd.DataFrame(out)


#: Tolerances (m) of the Kalman checks: eq. (7) is the same formula (rounding only); at
#: R = 1e-12 the update misses the projection of eq. (4) by about R·dist/‖(a, b)‖² (the lines are
#: drawn un-normalized); a 1e10 prior leaves eq. (3) by about 1e-10 relative.
KALMAN_TOLERANCES = {"eq7": 1e-12, "eq4": 1e-6, "eq3": 1e-9}


def kalman_checks(rng: np.random.Generator, trials: int) -> pd.DataFrame:
    """Disagreement of the filterpy updates with eqs. (7), (4) and (3) over random draws.

    One row per check: ``trials``, ``skipped`` (eq. 3 draws whose two lines are within
    ``|det| < 1e-2`` of parallel), ``max_abs_difference`` (m), ``tolerance`` (m) and
    ``exceeded`` (trials above it).
    """
    gaps: dict[str, list[float]] = {"eq7": [], "eq4": [], "eq3": []}
    skipped = 0
    for _ in range(trials):
        line = np.array([*rng.normal(size=2), rng.normal()])
        q = rng.uniform(-2, 2, 2)
        sp, sr = rng.uniform(0.1, 3.0), rng.uniform(0.0, 2.0)
        x, _ = beam_update(q, sp**2 * np.eye(2), line, sp**2 * sr**2)
        gaps["eq7"].append(float(np.abs(x - eq7_update(q, line, sr**2)).max()))
        x, _ = beam_update(q, np.eye(2), line, 1e-12)
        gaps["eq4"].append(float(np.abs(x - project_onto_line(q, line)).max()))
        lines = np.column_stack([rng.normal(size=(2, 2)), np.zeros(2)])
        p2, delta = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        lines[0, 2], lines[1, 2] = -(lines[0, :2] @ (p2 - delta)), -(lines[1, :2] @ p2)
        if abs(np.linalg.det(lines[:, :2])) < 1e-2:
            skipped += 1
            continue
        x, P = beam_update(rng.uniform(-5, 5, 2), 1e10 * np.eye(2), lines[0], 1e-12)
        x, _ = beam_update(x + delta, P, lines[1], 1e-12)
        d1 = intercept_offsets(lines[:1], delta[None])[0]
        gaps["eq3"].append(float(np.abs(x - eq3_fix(lines[0], lines[1], d1)).max()))
    labels = {
        "eq7": "filterpy update = eq. (7) (P = σ_P² I, R = σ_P² σ_R²)",
        "eq4": "filterpy update, R → 0 (1e-12) = eq. (4) projection",
        "eq3": "two updates, prior 1e10 I, exact odometry = eq. (3)",
    }
    return pd.DataFrame(
        [
            {
                "check": labels[name],
                "trials": trials,
                "skipped": skipped if name == "eq3" else 0,
                "max_abs_difference": max(values, default=float("nan")),
                "tolerance": KALMAN_TOLERANCES[name],
                "exceeded": sum(v > KALMAN_TOLERANCES[name] for v in values),
            }
            for name, values in gaps.items()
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


@dataclass(frozen=True)
class Tally:
    """The cases of one claim.

    ``cases`` meet the claim's premise; of them ``refused`` got no answer from the estimator
    (counted apart, never as support) and ``counterexamples`` contradict the claim; the rest agree.
    """

    cases: int
    refused: int
    counterexamples: int

    @property
    def answered(self) -> int:
        """Cases with an answer."""
        return self.cases - self.refused

    @property
    def agree(self) -> int:
        """Answered cases consistent with the claim."""
        return self.answered - self.counterexamples

    @property
    def verdict(self) -> str:
        """``"holds"`` (no counterexample), ``"fails"`` (one or more), ``"untested"`` (none
        answered)."""
        if self.answered == 0:
            return "untested"
        return "fails" if self.counterexamples else "holds"


def tally(
    sel: pd.DataFrame,
    contradicts: Callable[[pd.DataFrame], pd.Series],
    refused: Callable[[pd.DataFrame], pd.Series] | None = None,
) -> Tally:
    """Count the cases ``sel`` of a claim.

    A case is refused when ``refused`` says so (default: ``outcome == "refused"``); among the
    answered ones, those for which ``contradicts`` is true are counterexamples.
    """
    no = refused(sel) if refused is not None else sel["outcome"] == "refused"
    answered = sel[~no]
    bad = contradicts(answered) if len(answered) else pd.Series([], dtype=bool)
    return Tally(len(sel), int(no.sum()), int(bad.sum()))


def _of(part: int, whole: int) -> str:
    return f"{part} of {whole}" if whole else "none of 0"


def claims_table(
    compass: pd.DataFrame, no_compass: pd.DataFrame, kalman: pd.DataFrame
) -> pd.DataFrame:
    """One row per claim of sec. III, with a verdict computed from the trials.

    Parameters
    ----------
    compass
        The rows of :func:`compass_trials`.
    no_compass
        The rows of :func:`no_compass_trials`, all beam sources.
    kalman
        The table of :func:`kalman_checks`.

    Returns
    -------
    DataFrame
        ``claim``, ``we find``, ``cases`` (trials, or (trial, k) pairs, meeting the premise),
        ``refused``, ``agree``, ``counterexamples`` and ``verdict`` (see :class:`Tally`).
    """
    nc = no_compass
    plain, signed = nc[~nc["signs"]], nc[nc["signs"]]
    rows: list[tuple[str, str, Tally]] = []

    # Corollary 1: two crossings of distinct (non-parallel) beams fix the position.
    c2 = compass[compass["k"] == 2]
    prem = c2[c2["distinct_lines"] == 2]
    t = tally(prem, lambda a: a["error_m"] > FIX_TOL)
    fixed = prem[prem["outcome"] == "fixed"]
    near = prem[prem["reason"] == "near-parallel"]
    recross = int((c2["reason"] == "one line").sum())
    old_bound = int((prem["condition"] > 1e6).sum())
    angle = float(np.degrees(2 * np.arctan(1 / MAX_CONDITION)))
    text = (
        f"k = 2, two distinct beams: fixed in {_of(t.agree, t.cases)} trials "
        f"(max error {fixed['error_m'].max():.1e} m), {len(near)} refused as near-parallel "
        f"(κ > {MAX_CONDITION:g}, under {angle:.2f}° apart). {_of(recross, len(c2))} trials "
        "re-crossed their first beam (one line, κ ≈ 1e16: outside the premise, refused). "
        f"Largest κ of two distinct beams: {prem['condition'].max():.3g}; "
        + (
            "so under the former bound 10⁶ every refusal was a re-crossing."
            if old_bound == 0
            else f"{old_bound} of them also exceed the former bound 10⁶."
        )
    )
    rows.append(("Cor. 1: with a compass two non-parallel crossings localize the robot", text, t))

    # The conditioning bound of the compass module, under odometry error.
    sel = compass[compass["k"] >= 2]
    t = tally(
        sel,
        lambda a: a["gain"] > a["gain_bound"] * (1 + 1e-9),
        refused=lambda a: a["gain"].isna(),
    )
    ok = sel[(sel["outcome"] == "fixed") & sel["noisy_error_m"].notna()]
    near = sel[sel["reason"] == "near-parallel"]
    text = (
        f"k = 2..4, each displacement off by {ODOMETRY_ERROR:.0%} of the distance travelled "
        f"(std per axis): largest |δp| / (√(1 + κ²)·max|δd_i|) "
        f"{(sel['gain'] / sel['gain_bound']).max():.2f}; median error "
        f"{ok['noisy_error_m'].median():.3f} m of the accepted fixes (κ ≤ {MAX_CONDITION:g})"
    )
    if len(near):
        text += (
            f", {near['noisy_error_m'].median():.2f} m of the {len(near)} refused near-parallel "
            "ones (computed anyway)"
        )
    text += "; refused: re-crossings of one line (no fix at all)"
    rows.append(
        (
            "(ours) a compass fix errs by at most √(1 + κ²) times the largest odometry error "
            "along a normal",
            text,
            t,
        )
    )

    # Lemma 2: after two distinct non-parallel crossings at most two poses.
    sel = plain[(plain["k"] == 2) & (plain["arrangement"] == "two lines")]
    t = tally(sel, lambda a: a["outcome"] == "family")
    rows.append(
        (
            "Lemma 2: without a compass two crossings leave at most two poses",
            f"k = 2, two distinct non-parallel beams: in {_of(t.counterexamples, t.answered)} "
            "trials three or more of the rotations ψ, ψ ± "
            f"{', '.join(f'{p:g}' for p in PROBES)} rad each have a position whose crossing "
            "points lie on both beams: a one-parameter family of poses",
            t,
        )
    )

    # Corollary 2: three distinct, non-parallel, non-concurrent crossings determine the pose.
    sel = plain[(plain["k"] == 3) & (plain["distinct"] == 3) & (plain["arrangement"] == "general")]
    t = tally(sel, lambda a: a["candidates"] != 1)
    sg = signed[
        (signed["k"] == 3) & (signed["distinct"] == 3) & (signed["arrangement"] == "general")
    ]
    parts = []
    for src, g in sel.groupby("beams"):
        ans = g[g["outcome"] != "refused"]
        two = int((ans["candidates"] == 2).sum())
        part = f"{src}: two poses in {_of(two, len(ans))}"
        if not bool(g["whole_lines"].all()):
            two_lines = int((ans["candidates_as_lines"] == 2).sum())
            part += f" ({two_lines} if the beams were whole lines)"
        directed = sg[(sg["beams"] == src) & (sg["outcome"] != "refused")]
        one = int((directed["candidates"] == 1).sum())
        part += f", with crossing directions one pose in {_of(one, len(directed))}"
        parts.append(part)
    rows.append(
        (
            "Cor. 2: three non-parallel, non-concurrent crossings determine the pose",
            "k = 3 distinct beams, general lines: " + "; ".join(parts),
            t,
        )
    )

    sel = plain[(plain["k"] >= 4) & (plain["arrangement"] == "general")]
    t = tally(sel, lambda a: a["candidates"] != 1)
    rows.append(
        (
            "(ours) four or more crossings of three or more general lines determine the pose",
            f"k = 4, 5 (trial × k): one pose in {_of(t.agree, t.answered)}",
            t,
        )
    )

    for name, label, why in (
        ("two lines", "crossings of only two distinct lines", "their intersection"),
        ("concurrent", "three or more concurrent lines (excluded by Cor. 2)", "the common point"),
    ):
        sel = plain[(plain["k"] >= 3) & (plain["arrangement"] == name) & plain["whole_lines"]]
        t = tally(sel, lambda a: a["candidates"] < 2)
        rays = plain[(plain["k"] >= 3) & (plain["arrangement"] == name) & ~plain["whole_lines"]]
        rays = rays[rays["outcome"] != "refused"]
        text = (
            f"k ≥ 3, whole lines (trial × k): two or more poses in {_of(t.agree, t.answered)} "
            f"(rotation by π about {why} maps every line onto itself)"
        )
        if len(rays):
            one = int((rays["candidates"] == 1).sum())
            text += (
                f"; swap-line rays: one pose in {_of(one, len(rays))} (the rotated crossing "
                "points fall off the rays)"
            )
        rows.append((f"(ours) {label}: never unique without directions", text, t))
        sel = signed[(signed["k"] >= 3) & (signed["arrangement"] == name)]
        t = tally(sel, lambda a: a["candidates"] != 1)
        rows.append(
            (
                f"(ours) {label}: unique with the crossing directions",
                f"k ≥ 3, all sources (trial × k): one pose in {_of(t.agree, t.answered)}",
                t,
            )
        )

    t = tally(nc, lambda a: ~a["truth_found"].astype(bool))
    rows.append(
        (
            "the true pose is always among the candidates",
            f"every k, with and without directions, all three beam sources (trial × k × "
            f"directions): found in {_of(t.agree, t.answered)}; refusals (one line or parallel "
            "lines) are not counted as found",
            t,
        )
    )

    kf = kalman.set_index("check")
    for check, claim, what in (
        (0, "Eq. (7): the Kalman update with P = σ_P² I, R = σ_P² σ_R²", "filterpy vs eq. (7)"),
        (1, "Eq. (7) → eq. (4) as σ_R → 0", "R = 1e-12, from the projection"),
        (2, "Two Kalman updates give eq. (3)", "uninformative prior, exact odometry"),
    ):
        r = kf.iloc[check]
        t = Tally(int(r["trials"]), int(r["skipped"]), int(r["exceeded"]))
        text = (
            f"{what}: max |difference| {r['max_abs_difference']:.1e} m "
            f"(tolerance {r['tolerance']:.0e} m)"
        )
        if t.refused:
            text += f"; {t.refused} draws with nearly parallel lines skipped"
        rows.append((claim, text, t))

    return pd.DataFrame(
        [
            {
                "claim": claim,
                "we find": text,
                "cases": t.cases,
                "refused": t.refused,
                "agree": t.agree,
                "counterexamples": t.counterexamples,
                "verdict": t.verdict,
            }
            for claim, text, t in rows
        ]
    )
