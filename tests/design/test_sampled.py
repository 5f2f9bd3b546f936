"""The sampled objective: a deterministic function of the layout on design robots that are
never the validation's."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.design.layouts import Box, Layout, LayoutSpace
from pipeline.design.plan import random_layout_seed, sampled_search
from pipeline.design.sampled import SampledObjective, design_trials
from pipeline.design.search import SearchOptions, SearchResult, encode_lines
from pipeline.design.validation import validation_trials
from pipeline.io.design_file import load_design

from .conftest import scenario_layout, short_config


def _state(ss: np.random.SeedSequence) -> tuple[int, ...]:
    return tuple(int(x) for x in ss.generate_state(4))


@pytest.mark.parametrize(("design_seed", "validation_seed"), [(1, 2026), (1, 2027), (5, 5)])
def test_design_robots_are_never_validation_robots(design_seed: int, validation_seed: int) -> None:
    design = {_state(s) for s in design_trials(design_seed, 200)}
    valid = {_state(s) for s in validation_trials(validation_seed, 200)}
    assert len(design) == 200 and len(valid) == 200
    assert not design & valid
    # the validation's robots are the spawn keys (i,) of its root, as before the design had any
    assert [s.spawn_key for s in validation_trials(validation_seed, 3)] == [(0,), (1,), (2,)]
    # the random layouts come from a stream of their own
    assert _state(random_layout_seed(validation_seed)) not in design | valid


def test_the_sampled_objective_is_a_deterministic_function_of_the_layout() -> None:
    cfg = short_config(300)
    own = scenario_layout(cfg)
    two = Layout("line", own.lines[:2], own.start[:2], own.direction[:2], own.length[:2])
    a = SampledObjective(cfg, "beam-updates", robots=3, seed=1, scenario="fig6")
    first = a.scores([own, two])
    again = a.scores([two, own])
    fresh = SampledObjective(cfg, "beam-updates", robots=3, seed=1, scenario="fig6").scores([own])
    assert np.array_equal(first, again[::-1]) and fresh[0] == first[0]
    assert first[0] != first[1]  # the markings change what the filter knows
    other = SampledObjective(cfg, "beam-updates", robots=3, seed=2, scenario="fig6").scores([own])
    assert other[0] != first[0]  # other design robots
    assert a.evaluations == 4


def test_the_sampled_search_never_ends_worse_than_its_starts() -> None:
    cfg = short_config(300)
    own = scenario_layout(cfg)
    space = LayoutSpace(3, "line", Box(-0.4, 0.4, -0.4, 0.4))
    u = encode_lines(space, own.lines)
    assert u is not None
    obj = SampledObjective(cfg, "beam-updates", robots=2, seed=1, scenario="fig6")
    start = space.decode(u)
    history = pd.DataFrame({"restart": [0], "generation": [0], "best_m": [0.0], "markings": [3]})
    linear = SearchResult(start, u, 0.0, history, 5)
    options = SearchOptions(restarts=1, generations=2, objective="sampled", robots=2)
    res = sampled_search(obj, space, options, linear, own, None)
    assert res.score <= float(obj.scores([start])[0])
    assert res.evaluations > 5
    assert set(res.history["objective"]) == {"linear", "sampled"}


def test_the_objective_field_reads_and_defaults_to_auto(tmp_path: Path) -> None:
    path = tmp_path / "designs" / "one.toml"
    path.parent.mkdir()
    path.write_text('scenario = "fig6"\nmarkings = [3]\n')
    assert load_design(path).request.search.objective == "auto"
    path.write_text(
        'scenario = "fig6"\nmarkings = [3]\n[search]\nobjective = "sampled"\nrobots = 8\n'
    )
    search = load_design(path).request.search
    assert (search.objective, search.robots) == ("sampled", 8)
    assert dataclasses.asdict(search)["objective"] == "sampled"  # in the artifact's key


def test_auto_samples_for_the_pose_only_filter_alone() -> None:
    from pipeline.design.plan import uses_sampled

    auto, linear = SearchOptions(), SearchOptions(objective="linear")
    assert uses_sampled(auto, "beam-updates") and not uses_sampled(auto, "self-calibrating")
    assert not uses_sampled(linear, "beam-updates")
    assert uses_sampled(SearchOptions(objective="sampled"), "self-calibrating")
