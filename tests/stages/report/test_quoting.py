"""The results pages' quoting: table cells reach the prose only through filters that record
where each number came from."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from pipeline.stages.report.quoting import PageError, Quotes, Source, TableView, significant

TABLE = pd.DataFrame(
    {
        "scenario": ["fig6", "fig6", "fig7"],
        "loop": [1, 3, 3],
        "rms_m": [0.0123456, 0.00504, 0.25],
        "fraction": [0.89, 1.0, float("nan")],
    }
)


@pytest.mark.parametrize(
    ("x", "digits", "text"),
    [
        (0.0050412, 3, "0.00504"),
        (671.3, 3, "671"),
        (2.0, 3, "2"),
        (0.5, 3, "0.5"),
        (1234.4, 2, "1234"),  # the integer part is never cut
        (-0.0149, 2, "-0.015"),
        (3.2e-8, 2, "3.2e-08"),
        (0.0, 3, "0"),
    ],
)
def test_significant_digits_in_plain_notation(x: float, digits: int, text: str) -> None:
    assert significant(x, digits) == text


def test_filters_record_the_cell_they_print() -> None:
    view, q = TableView("t", TABLE), Quotes()
    cell = view.row(scenario="fig7").rms_m
    assert q.mm(cell) == "250 mm" and q.pct(view.row(scenario="fig6", loop=1).fraction) == "89 %"
    assert [x.text for x in q.items] == ["250", "89"]
    assert q.items[0].source == Source("t", (("scenario", "fig7"),), "rms_m")
    assert q.items[0].value == 0.25 and q.items[0].scale == 1000.0
    assert q.fmt(view.row(scenario="fig7").fraction) == "–"  # NaN: printed, not recorded
    assert len(q.items) == 2


def test_columns_reduce_over_the_matching_rows() -> None:
    view, q = TableView("t", TABLE), Quotes()
    later = view.column("rms_m", since=("loop", 3))
    assert later.values == [0.00504, 0.25]
    assert q.num(later.min) == "0.00504" and q.integer(later.count) == "2"
    assert q.items[0].source.reduce == "min" and ("loop>=", 3) in q.items[0].source.match
    assert math.isnan(view.column("fraction", scenario="fig7").max.v)


def test_ratio_and_count_name_their_parts() -> None:
    view, q = TableView("t", TABLE), Quotes()
    a, b = view.row(scenario="fig7").rms_m, view.row(scenario="fig6", loop=3).rms_m
    assert q.ratio(a, b, 2) == "50"
    assert q.items[-1].source.parts == (a.source, b.source)
    rows = view.rows(scenario="fig6")
    assert q.count(rows) == "2"
    assert q.items[-1].source.match == (("_row", 0), ("_row", 1))


def test_a_number_without_a_filter_and_a_missing_row_are_errors() -> None:
    view = TableView("t", TABLE)
    with pytest.raises(PageError, match="needs a filter"):
        str(view.row(scenario="fig7").rms_m)
    assert str(view.row(scenario="fig7").scenario) == "fig7"  # text is text
    with pytest.raises(PageError, match="2 rows match"):
        view.row(scenario="fig6")
    with pytest.raises(PageError, match="no column"):
        view.row(scenario="fig7").nope  # noqa: B018
    with pytest.raises(PageError, match="not a table cell"):
        Quotes().num(0.5)
    assert view.find("scenario", "fig") is not None and view.find("scenario", "x") is None
