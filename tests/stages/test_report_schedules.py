"""The report's schedules table carries each schedule's bound, gap and route."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from pipeline.stages.report.schedules import schedules_section


def schedule(**extra: object) -> dict[str, object]:
    base = {
        "method": "heuristic",
        "modes": 3,
        "switches": 2,
        "initial_cost": 2.0,
        "cost": 1.2,
        "iterations": 5,
        "converged": True,
    }
    return base | extra


def test_gap_bound_and_route_columns() -> None:
    rows = [
        SimpleNamespace(
            name="a", schedule=schedule(route="rounding", bound=1.0, bound_accuracy=1e-3, gap=0.2)
        ),
        SimpleNamespace(name="b", schedule=schedule()),  # written before bounds existed
    ]
    table = schedules_section(rows).tables["schedules"]  # type: ignore[arg-type]
    a, b = table.iloc[0], table.iloc[1]
    assert a["route"] == "rounding" and a["bound"] == 1.0 and a["gap"] == pytest.approx(0.2)
    assert a["bound_accuracy"] == 1e-3
    assert b["route"] == "heuristic"
    assert b["bound"] is None or b["bound"] != b["bound"]  # missing: None or NaN
