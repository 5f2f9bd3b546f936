"""The sec. III claim checks on small trial counts: outcomes, and verdicts computed from them."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.claims import section3 as fc
from pipeline.estimation.compass import MAX_CONDITION

# Its module-scoped fixtures are computed once: every test of the module on one worker.
pytestmark = pytest.mark.xdist_group("claims.test_section3")


@pytest.fixture(scope="module")
def raw() -> pd.DataFrame:
    seeds = np.random.SeedSequence(1).spawn(len(fc.BEAM_SOURCES))
    return pd.concat(
        [
            fc.no_compass_trials(np.random.default_rng(s), 60, src)
            for s, src in zip(seeds, fc.BEAM_SOURCES, strict=True)
        ],
        ignore_index=True,
    )


@pytest.fixture(scope="module")
def compass() -> pd.DataFrame:
    return fc.compass_trials(np.random.default_rng(5), 200)


@pytest.fixture(scope="module")
def kalman() -> pd.DataFrame:
    return fc.kalman_checks(np.random.default_rng(6), 40)


def plain(df: pd.DataFrame) -> pd.DataFrame:
    return df[~df["signs"]]


def test_two_crossings_of_two_lines_are_a_family(raw: pd.DataFrame) -> None:
    k2 = plain(raw[raw["k"] == 2])
    two = k2[k2["arrangement"] == "two lines"]
    assert len(two) > 100 and set(two["outcome"]) == {"family"}
    assert two["truth_found"].astype(bool).all()
    one = k2[k2["arrangement"] == "one line"]
    assert len(one) > 10 and set(one["outcome"]) == {"refused"}


def test_three_general_lines_give_two_poses(raw: pd.DataFrame) -> None:
    sel = plain(raw[(raw["k"] == 3) & (raw["arrangement"] == "general") & raw["whole_lines"]])
    assert len(sel) > 20 and set(sel["candidates"]) == {2}


def test_swap_line_extents_remove_twins_and_only_those(raw: pd.DataFrame) -> None:
    answered = raw[(raw["k"] >= 3) & (raw["outcome"] != "refused")]
    rays = answered[answered["beams"] == "swap lines"]
    lines = answered[answered["beams"] != "swap lines"]
    assert len(rays) > 100 and len(lines) > 100
    assert (rays["candidates"] <= rays["candidates_as_lines"]).all()
    assert (rays["candidates"] < rays["candidates_as_lines"]).mean() > 0.1
    assert (lines["candidates"] == lines["candidates_as_lines"]).all()
    general = plain(rays[(rays["k"] == 3) & (rays["arrangement"] == "general")])
    assert len(general) > 10 and set(general["candidates_as_lines"]) == {2}
    assert 0 < (general["candidates"] == 1).sum() < len(general)


def test_four_crossings_of_general_lines_are_unique(raw: pd.DataFrame) -> None:
    sel = plain(raw[(raw["k"] >= 4) & (raw["arrangement"] == "general")])
    assert len(sel) > 50 and set(sel["outcome"]) == {"1"}


@pytest.mark.parametrize("layout", ["two lines", "concurrent"])
def test_symmetric_line_arrangements_need_directions(raw: pd.DataFrame, layout: str) -> None:
    sel = raw[(raw["k"] >= 3) & (raw["arrangement"] == layout) & raw["whole_lines"]]
    without, with_signs = sel[~sel["signs"]], sel[sel["signs"]]
    assert len(without) > 20 and set(without["candidates"]) == {2}
    assert len(with_signs) > 20 and set(with_signs["candidates"]) == {1}


def test_truth_is_found_in_answered_cases_and_refusals_are_not_found(raw: pd.DataFrame) -> None:
    refused = raw["outcome"] == "refused"
    assert refused.sum() > 10 and raw.loc[refused, "truth_found"].isna().all()
    answered = raw.loc[~refused, "truth_found"]
    assert len(answered) > 1000 and answered.notna().all() and answered.astype(bool).all()


def test_compass_refusals_are_recrossings_or_near_parallel(compass: pd.DataFrame) -> None:
    k2 = compass[compass["k"] == 2]
    recross = k2[k2["reason"] == "one line"]
    assert len(recross) > 5
    assert (recross["distinct_lines"] == 1).all() and (recross["condition"] > 1e12).all()
    distinct = k2[k2["distinct_lines"] == 2]
    assert len(distinct) > 150 and (distinct["condition"] < 1e6).all()
    refused = distinct["outcome"] == "refused"
    assert (refused == (distinct["condition"] > MAX_CONDITION)).all()
    assert (distinct.loc[~refused, "error_m"] < fc.FIX_TOL).all()
    fixes = compass[compass["gain"].notna()]
    assert len(fixes) > 400 and (fixes["gain"] <= fixes["gain_bound"] * (1 + 1e-9)).all()


def test_summaries_count_refusals_apart(raw: pd.DataFrame, compass: pd.DataFrame) -> None:
    s = fc.summarize_no_compass(raw)
    fractions = [c for c in s.columns if c.startswith("frac_") and c != "frac_pruned_by_extent"]
    assert np.allclose(s[fractions].sum(axis=1), 1.0)
    assert (s["refused"] == (s["frac_refused"] * s["trials"]).round()).all()
    assert s["refused"].sum() == (raw["outcome"] == "refused").sum()
    c = fc.summarize_compass(compass)
    k2 = c[c["crossings_k"] == 2].iloc[0]
    assert k2["fixed"] + k2["refused_one_line"] + k2["refused_near_parallel"] == k2["trials"]


def test_tally_verdicts() -> None:
    df = pd.DataFrame({"outcome": ["1", "2", "refused"], "candidates": [1, 2, 0]})
    assert fc.tally(df, lambda a: a["candidates"] != 1).verdict == "fails"
    t = fc.tally(df.iloc[[0, 2]], lambda a: a["candidates"] != 1)
    assert (t.cases, t.refused, t.agree, t.counterexamples, t.verdict) == (2, 1, 1, 0, "holds")
    assert fc.tally(df.iloc[[2]], lambda a: a["candidates"] != 1).verdict == "untested"
    assert fc.tally(df.iloc[[]], lambda a: a["candidates"] != 1).verdict == "untested"


def verdicts(table: pd.DataFrame) -> dict[str, pd.Series]:
    return {row["claim"].split(":")[0]: row for _, row in table.iterrows()}


def test_claims_table_verdicts_follow_the_trials(
    raw: pd.DataFrame, compass: pd.DataFrame, kalman: pd.DataFrame
) -> None:
    table = fc.claims_table(compass, raw, kalman)
    assert list(table.columns) == [
        "claim",
        "we find",
        "cases",
        "refused",
        "agree",
        "counterexamples",
        "verdict",
    ]
    assert (table["agree"] + table["refused"] + table["counterexamples"] == table["cases"]).all()
    assert (table["cases"] > 0).all()
    assert not table["we find"].str.contains("nan").any()
    v = verdicts(table)
    assert v["Lemma 2"]["verdict"] == "fails" and v["Lemma 2"]["counterexamples"] > 100
    assert v["Cor. 2"]["verdict"] == "fails" and v["Cor. 2"]["agree"] > 0  # rays, sometimes
    assert v["Cor. 1"]["verdict"] == "holds" and v["Cor. 1"]["agree"] > 150
    truth = v["the true pose is always among the candidates"]
    assert truth["verdict"] == "holds" and truth["refused"] == (raw["outcome"] == "refused").sum()


def test_claims_table_verdicts_change_with_the_data(
    raw: pd.DataFrame, compass: pd.DataFrame, kalman: pd.DataFrame
) -> None:
    doctored = raw.copy()
    answered = doctored.index[(doctored["outcome"] != "refused") & (doctored["k"] == 4)]
    doctored.loc[answered[0], "truth_found"] = False
    doctored.loc[doctored["k"] == 3, "candidates"] = 1
    doctored.loc[doctored["k"] == 2, "outcome"] = "refused"
    bad_kalman = kalman.copy()
    bad_kalman.loc[0, "exceeded"] = 1
    bad_compass = compass.copy()
    k2 = bad_compass.index[(bad_compass["k"] == 2) & (bad_compass["outcome"] == "fixed")]
    bad_compass.loc[k2[0], "error_m"] = 1.0
    v = verdicts(fc.claims_table(bad_compass, doctored, bad_kalman))
    assert v["the true pose is always among the candidates"]["verdict"] == "fails"
    assert v["Cor. 2"]["verdict"] == "holds"
    assert v["Lemma 2"]["verdict"] == "untested"
    assert v["Lemma 2"]["refused"] == v["Lemma 2"]["cases"] > 0
    assert v["Eq. (7)"]["verdict"] == "fails"
    assert v["Cor. 1"]["verdict"] == "fails" and v["Cor. 1"]["counterexamples"] == 1


def test_arrangement_classes() -> None:
    x, y = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]
    assert fc.arrangement(np.array([x, [-1.0, 0.0, 0.0]])) == "one line"  # one line, two normals
    assert fc.arrangement(np.array([x, [1.0, 0.0, -1.0]])) == "parallel"
    assert fc.arrangement(np.array([x, y, x])) == "two lines"
    diag = [np.sqrt(0.5), np.sqrt(0.5), 0.0]
    assert fc.arrangement(np.array([x, y, diag])) == "concurrent"
    assert fc.arrangement(np.array([x, y, [*diag[:2], -1.0]])) == "general"


def test_swap_line_example_orders_are_consistent() -> None:
    lms, path, events = fc.swap_line_example(np.random.default_rng(0))
    assert len(events) == 12  # a loop around all four landmarks crosses every ray once
    from pipeline.geometry import cyclic_order

    final = "".join("ABCD"[i] for i in cyclic_order(lms, path.xy[-1]))
    assert events["order_after"].iloc[-1] == final
