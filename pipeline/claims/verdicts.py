"""The verdicts of the sec. III claims, computed from the trials of :mod:`pipeline.claims.trials`.

A claim is tested on the cases that meet its premise; a case where the estimator refuses
(parallel or degenerate beams) is a refusal, counted apart and never as support; the claim
*holds* when no answered case contradicts it, *fails* when one does, and is *untested* when no
case was answered (:class:`Tally`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..estimation.compass import MAX_CONDITION
from .trials import FIX_TOL, ODOMETRY_ERROR, PROBES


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


#: One claim: its statement, what the trials show, and the tally of its cases.
Row = tuple[str, str, Tally]


def claims_table(
    compass: pd.DataFrame, no_compass: pd.DataFrame, kalman: pd.DataFrame
) -> pd.DataFrame:
    """One row per claim of sec. III, with a verdict computed from the trials.

    Parameters
    ----------
    compass
        The rows of :func:`~pipeline.claims.trials.compass_trials`.
    no_compass
        The rows of :func:`~pipeline.claims.trials.no_compass_trials`, all beam sources.
    kalman
        The table of :func:`~pipeline.claims.trials.kalman_checks`.

    Returns
    -------
    DataFrame
        ``claim``, ``we find``, ``cases`` (trials, or (trial, k) pairs, meeting the premise),
        ``refused``, ``agree``, ``counterexamples`` and ``verdict`` (see :class:`Tally`).
    """
    nc = no_compass
    plain, signed = nc[~nc["signs"]], nc[nc["signs"]]
    rows: list[Row] = [
        *_compass_claims(compass),
        _lemma2_claim(plain),
        *_unique_pose_claims(plain, signed),
        *_degenerate_claims(plain, signed),
        _truth_claim(nc),
        *_kalman_claims(kalman),
    ]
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


def _compass_claims(compass: pd.DataFrame) -> list[Row]:
    """Corollary 1 and the conditioning bound of the compass module, under odometry error."""
    rows: list[Row] = []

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
    return rows


def _lemma2_claim(plain: pd.DataFrame) -> Row:
    """Lemma 2: after two distinct non-parallel crossings at most two poses."""
    sel = plain[(plain["k"] == 2) & (plain["arrangement"] == "two lines")]
    t = tally(sel, lambda a: a["outcome"] == "family")
    return (
        "Lemma 2: without a compass two crossings leave at most two poses",
        f"k = 2, two distinct non-parallel beams: in {_of(t.counterexamples, t.answered)} "
        "trials three or more of the rotations ψ, ψ ± "
        f"{', '.join(f'{p:g}' for p in PROBES)} rad each have a position whose crossing "
        "points lie on both beams: a one-parameter family of poses",
        t,
    )


def _unique_pose_claims(plain: pd.DataFrame, signed: pd.DataFrame) -> list[Row]:
    """Corollary 2 (three general crossings) and ours for four or more crossings."""
    rows: list[Row] = []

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
    return rows


def _degenerate_claims(plain: pd.DataFrame, signed: pd.DataFrame) -> list[Row]:
    """Ours: two lines or concurrent lines never give one pose, unless with the directions."""
    rows: list[Row] = []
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
    return rows


def _truth_claim(nc: pd.DataFrame) -> Row:
    """Ours: the true pose is among the candidates of every answered case."""
    t = tally(nc, lambda a: ~a["truth_found"].astype(bool))
    return (
        "the true pose is always among the candidates",
        f"every k, with and without directions, all three beam sources (trial × k × "
        f"directions): found in {_of(t.agree, t.answered)}; refusals (one line or parallel "
        "lines) are not counted as found",
        t,
    )


def _kalman_claims(kalman: pd.DataFrame) -> list[Row]:
    """Eqs. (7), (4) and (3) against the filterpy updates (the rows of
    :func:`~pipeline.claims.trials.kalman_checks`)."""
    rows: list[Row] = []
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
    return rows
