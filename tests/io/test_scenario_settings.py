"""The bound and rounding options of ``[optimize]``: defaults (both off), and a one-line error
naming the field for each bad value."""

from __future__ import annotations

import tomllib

import pytest

from pipeline.errors import InputError
from pipeline.io.scenario import parse_scenario

from ..conftest import SMALL


def parse(optimize: dict) -> object:  # type: ignore[type-arg]
    doc = tomllib.loads(SMALL)
    doc["optimize"] = optimize
    return parse_scenario(doc, "test.toml", "test")


def test_bound_and_rounding_off_by_default() -> None:
    opt = parse({"method": "heuristic"}).optimize  # type: ignore[attr-defined]
    assert not opt.bound and not opt.rounding
    assert parse({"method": "heuristic", "bound": True}).optimize.bound  # type: ignore[attr-defined]
    assert opt.bound_step == 0.5 and opt.rounding_step == 0.5 and opt.bound_rtol == 1e-3


@pytest.mark.parametrize(
    ("table", "field", "fragment"),
    [
        ({"bound": 1}, "optimize.bound", "true or false"),
        ({"bound_step": 0.0}, "optimize.bound_step", "positive"),
        ({"bound_step": 60.0}, "optimize.bound_step", ""),
        ({"bound_rtol": -1e-3}, "optimize.bound_rtol", "positive"),
        ({"rounding_step": "fine"}, "optimize.rounding_step", "number"),
        (
            {"method": "heuristic", "bound": False, "rounding": True},
            "optimize.rounding",
            "needs bound",
        ),
    ],
)
def test_bad_bound_options(table: dict, field: str, fragment: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(InputError) as info:
        parse(table)
    assert info.value.field == field, str(info.value)
    assert fragment in info.value.message
    assert "\n" not in str(info.value)
    assert str(info.value).startswith("test.toml: ")
