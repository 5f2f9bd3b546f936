"""The sec. III trials: compass fixes, no-compass pose candidates and the Kalman checks.

Each function draws its trials from one :class:`numpy.random.Generator` (beams and paths of
:mod:`pipeline.claims.paths`) and returns one row per case; the ``summarize_*`` functions
aggregate them. A case where the estimator refuses (parallel or degenerate beams) is recorded as
a refusal, never as an answer.
"""

from __future__ import annotations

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
from ..estimation.compass import condition_number
from ..estimation.no_compass import directions_agree, pose_fits, position_for_rotation
from ..geometry import detect_crossings
from .paths import (
    CrossingData,
    arrangement,
    beam_arrangement,
    crossing_data,
    distinct_lines,
    random_lines,
    random_path,
)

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


def summarize_no_compass(df: pd.DataFrame, *, by_arrangement: bool = False) -> pd.DataFrame:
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
        beams = random_lines(rng, n=6)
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
        x = beam_update(q, sp**2 * np.eye(2), line, r=sp**2 * sr**2).x
        gaps["eq7"].append(float(np.abs(x - eq7_update(q, line, sr**2)).max()))
        x = beam_update(q, np.eye(2), line, r=1e-12).x
        gaps["eq4"].append(float(np.abs(x - project_onto_line(q, line)).max()))
        lines = np.column_stack([rng.normal(size=(2, 2)), np.zeros(2)])
        p2, delta = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        lines[0, 2], lines[1, 2] = -(lines[0, :2] @ (p2 - delta)), -(lines[1, :2] @ p2)
        if abs(np.linalg.det(lines[:, :2])) < 1e-2:
            skipped += 1
            continue
        x, P = beam_update(rng.uniform(-5, 5, 2), 1e10 * np.eye(2), lines[0], r=1e-12)
        x = beam_update(x + delta, P, lines[1], r=1e-12).x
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
