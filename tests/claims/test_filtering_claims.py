"""The sec. III claim checks on small trial counts: the verdicts the report prints."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.claims import filtering as fc


@pytest.fixture(scope="module")
def raw() -> pd.DataFrame:
    seeds = np.random.SeedSequence(1).spawn(len(fc.BEAM_SOURCES))
    return pd.concat(
        [
            fc.no_compass_trials(np.random.default_rng(s), 60, src)
            for s, src in zip(seeds, fc.BEAM_SOURCES, strict=True)
        ]
    )


def test_two_crossings_are_always_a_family(raw: pd.DataFrame) -> None:
    assert set(raw[raw["k"] == 2]["outcome"]) == {"infinite"}


def test_three_distinct_crossings_give_two_poses(raw: pd.DataFrame) -> None:
    sel = raw[
        (raw["k"] == 3)
        & (raw["distinct"] == 3)
        & ~raw["signs"]
        & (raw["beams"] != "concurrent lines")
    ]
    assert len(sel) > 50 and set(sel["outcome"]) == {"2"}


def test_four_crossings_of_three_general_beams_are_unique(raw: pd.DataFrame) -> None:
    sel = raw[(raw["k"] >= 4) & (raw["distinct"] >= 3) & (raw["beams"] == "random lines")]
    assert len(sel) > 50 and set(sel["outcome"]) == {"1"}


def test_symmetric_arrangements_need_directions(raw: pd.DataFrame) -> None:
    conc = raw[(raw["beams"] == "concurrent lines") & (raw["k"] >= 4) & (raw["distinct"] == 3)]
    assert set(conc[~conc["signs"]]["outcome"]) == {"2"}
    assert set(conc[conc["signs"]]["outcome"]) == {"1"}
    two = raw[(raw["k"] >= 4) & (raw["distinct"] == 2)]
    assert set(two[~two["signs"]]["outcome"]) <= {"2"}


def test_truth_always_among_candidates(raw: pd.DataFrame) -> None:
    assert raw["truth_found"].all()


def test_claims_table_verdicts() -> None:
    rng = [np.random.default_rng(s) for s in np.random.SeedSequence(2).spawn(5)]
    raw = pd.concat(
        [fc.no_compass_trials(r, 40, src) for r, src in zip(rng[2:], fc.BEAM_SOURCES, strict=True)]
    )
    table = fc.claims_table(
        fc.summarize_compass(fc.compass_trials(rng[0], 40)),
        fc.summarize_no_compass(raw),
        fc.summarize_no_compass(raw, by_distinct=True),
        fc.kalman_checks(rng[1], 40),
    )
    verdicts = dict(zip(table["claim"].str[:8], table["verdict"], strict=True))
    assert verdicts["Cor. 1: "] == "holds"
    assert verdicts["Lemma 2:"] == "fails"
    assert verdicts["Cor. 2: "].startswith("fails")
    assert not table["we find"].str.contains("nan").any()


def test_swap_line_example_orders_are_consistent() -> None:
    lms, path, events = fc.swap_line_example(np.random.default_rng(0))
    assert len(events) == 12  # a loop around all four landmarks crosses every ray once
    from pipeline.geometry import cyclic_order

    final = "".join("ABCD"[i] for i in cyclic_order(lms, path.xy[-1]))
    assert events["order_after"].iloc[-1] == final
