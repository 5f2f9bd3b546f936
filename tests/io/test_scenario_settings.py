"""The bound, rounding and cut-radius options of ``[optimize]``: defaults (all off), and a
one-line error naming the field for each bad value."""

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


def test_cut_radius_off_by_default_and_reaches_the_heuristic() -> None:
    from pipeline.planning import heuristic_options

    opt = parse({"method": "heuristic"}).optimize  # type: ignore[attr-defined]
    assert not opt.cut_radius and not heuristic_options(opt).cut_radius
    opt = parse({"method": "heuristic", "cut_radius": True}).optimize  # type: ignore[attr-defined]
    assert opt.cut_radius and heuristic_options(opt).cut_radius
    with pytest.raises(InputError, match=r"optimize\.cut_radius"):
        parse({"cut_radius": "yes"})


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


def parse_noise(noise: dict, estimator: dict | None = None) -> object:  # type: ignore[type-arg]
    doc = tomllib.loads(SMALL)
    doc["robot"] = {"model": "epuck"}
    doc["noise"] = noise
    if estimator is not None:
        doc["estimator"] = estimator
    return parse_scenario(doc, "test.toml", "test")


def test_robots_default_to_the_prior_for_an_epuck() -> None:
    noise = parse_noise({}).noise  # type: ignore[attr-defined]
    assert noise.robots == "prior" and noise.population


@pytest.mark.parametrize(
    ("noise", "robots", "population"),
    [
        ({"robots": "cited"}, "cited", False),
        ({"robots": "population"}, "population", True),
        ({"robots": "prior"}, "prior", True),
        ({"population": True}, "population", True),  # the older spelling
        ({"population": False}, "cited", False),
    ],
)
def test_robots_and_the_older_population_key(noise: dict, robots: str, population: bool) -> None:  # type: ignore[type-arg]
    spec = parse_noise(noise).noise  # type: ignore[attr-defined]
    assert (spec.robots, spec.population) == (robots, population)


@pytest.mark.parametrize(
    ("noise", "estimator", "field", "fragment"),
    [
        ({"robots": "posterior"}, None, "noise.robots", "must be one of prior, cited, population"),
        ({"robots": 1}, None, "noise.robots", "string"),
        ({"population": "yes"}, None, "noise.population", "true or false"),
        ({"robots": "prior", "population": True}, None, "noise.population", "not both"),
        ({"robots": "cited", "population": False}, None, "noise.population", "not both"),
        ({}, {"axle_scale_sigma": 0.4}, "estimator.axle_scale_sigma", "below 1/3"),
    ],
)
def test_bad_robots(noise: dict, estimator: dict | None, field: str, fragment: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(InputError) as info:
        parse_noise(noise, estimator)
    assert info.value.field == field, str(info.value)
    assert fragment in info.value.message
    assert "\n" not in str(info.value)


def test_goals_defaults_and_values() -> None:
    doc = tomllib.loads(SMALL)
    goals = parse_scenario(doc, "test.toml", "test").goals
    assert (goals.within, goals.fraction) == (0.05, 0.9)
    doc["goals"] = {"within": 0.03, "fraction": 0.95}
    goals = parse_scenario(doc, "test.toml", "test").goals
    assert (goals.within, goals.fraction) == (0.03, 0.95)


@pytest.mark.parametrize(
    ("goals", "field", "fragment"),
    [
        ({"within": 0.0}, "goals.within", "positive"),
        ({"fraction": 1.5}, "goals.fraction", "at most 1"),
        ({"fraction": "most"}, "goals.fraction", "number"),
        ({"share": 0.9}, "goals.share", ""),
    ],
)
def test_bad_goals(goals: dict, field: str, fragment: str) -> None:  # type: ignore[type-arg]
    doc = tomllib.loads(SMALL)
    doc["goals"] = goals
    with pytest.raises(InputError) as info:
        parse_scenario(doc, "test.toml", "test")
    assert info.value.field == field, str(info.value)
    assert fragment in info.value.message
    assert "\n" not in str(info.value)
