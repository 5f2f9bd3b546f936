"""Sweep files: grids, lists, dotted paths, beam subsets and the errors for bad ones."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from pipeline.errors import InputError
from pipeline.estimation.registry import DEFAULT_CONDITIONS, ESTIMATORS, ordered
from pipeline.io.sweep_file import load_sweep, valid_path

from ..conftest import SCENARIOS

#: The default conditions, as sec. V runs them.
DEFAULT = ("odometry-only", "beam-updates", "self-calibrating")
#: The re-planning conditions of the registry that re-plan at crossings on the ratios their
#: estimator holds (the ablation's variants, on nominal or true ratios or re-optimizing once,
#: run in fig6-ablation only).
REPLANNING = tuple(
    e.name
    for e in ESTIMATORS.values()
    if e.batched.replans and e.batched.plan_ratios == "estimated" and not e.batched.replan_once
)
#: The shipped sweeps that declare their own conditions: the tuning sweeps (the tuned filter
#: alone), the misspecification sweep and the re-planning ablation.
OWN_CONDITIONS = {
    "fig6-tuning": ("beam-updates",),
    "fig7-tuning": ("beam-updates",),
    "fig6-misspecification": ("beam-updates", "self-calibrating"),
    "fig6-ablation": tuple(
        ordered(
            ["beam-updates", "self-calibrating"]
            + [e.name for e in ESTIMATORS.values() if e.batched.replans]
        )
    ),
}


def write(d: Path, text: str, name: str = "s.toml") -> Path:
    p = d / name
    p.write_text(text)
    return p


def test_tiny_grid_has_every_combination(tiny_world: Path) -> None:
    sw = load_sweep(tiny_world / "tiny-sweep.toml", SCENARIOS)
    assert sw.name == "tiny-sweep" and sw.mode == "grid" and sw.chunk == 5
    assert sw.axes == ("sensor.miss_probability", "beams")
    assert [p.values for p in sw.points] == [
        {"sensor.miss_probability": 0.0, "beams": 0},
        {"sensor.miss_probability": 0.0, "beams": 2},
        {"sensor.miss_probability": 0.5, "beams": 0},
        {"sensor.miss_probability": 0.5, "beams": 2},
    ]
    assert [len(p.scenario.beams) for p in sw.points] == [0, 2, 0, 2]
    assert [b.name for b in sw.points[1].scenario.beams] == ["m0", "m60"]
    assert sw.points[2].scenario.sensor.miss_probability == 0.5
    assert all(p.scenario.simulation.seeds == 12 for p in sw.points)
    # everything not overridden is the base's
    assert all(p.scenario.landmarks == sw.base.landmarks for p in sw.points)


def test_shipped_sweeps_are_valid_and_level_one_is_the_base() -> None:
    for name in ("fig6-noise", "fig7-noise"):
        sw = load_sweep(SCENARIOS / "sweeps" / f"{name}.toml", SCENARIOS)
        assert len(sw.points) == 7
        level = {p.values["noise_level"]: p.scenario for p in sw.points}
        # level 1 = the cited robot of the base, in every seed (robots = "cited")
        cited = dataclasses.replace(sw.base.noise, robots="cited", population=False)
        assert level[1.0].noise == cited
        assert level[0.0].noise.wheel_speed_sigma == 0.0
        assert level[0.0].noise.axle_scale == level[0.0].noise.left_wheel_scale == 1.0
        assert level[2.0].noise.wheel_speed_sigma == pytest.approx(
            2 * sw.base.noise.wheel_speed_sigma
        )
        assert level[2.0].noise.axle_scale - 1 == pytest.approx(2 * (sw.base.noise.axle_scale - 1))
    for name, base_count in (("fig6-beams", 3), ("fig7-beams", 4)):
        sw = load_sweep(SCENARIOS / "sweeps" / f"{name}.toml", SCENARIOS)
        counts = [len(p.scenario.beams) for p in sw.points]
        assert counts == list(range(7)) == [p.values["beams"] for p in sw.points]
        at_base = sw.points[base_count].scenario.beams
        assert {b.name: b for b in at_base} == {b.name: b for b in sw.base.beams}


def test_list_of_points_and_nested_dotted_keys(tiny_world: Path) -> None:
    p = write(
        tiny_world,
        """
base = "tinypuck.toml"
[set]
noise.wheel_speed_sigma = 0.01
[[points]]
label = "ideal sensor"
[[points]]
label = "lossy"
set = { "sensor.miss_probability" = 0.3, sensor = { debounce = 0.5 } }
""",
    )
    sw = load_sweep(p, SCENARIOS)
    assert sw.mode == "list" and sw.axes == ("point_label",)
    assert [pt.label for pt in sw.points] == ["ideal sensor", "lossy"]
    lossy = sw.points[1].scenario
    assert lossy.sensor.miss_probability == 0.3 and lossy.sensor.debounce == 0.5
    assert all(pt.scenario.noise.wheel_speed_sigma == 0.01 for pt in sw.points)


@pytest.mark.parametrize(
    ("body", "field", "words"),
    [
        (
            '[[axes]]\npath = "noise.wheel_sigma"\nvalues = [0.1]',
            "axes[0].path",
            "unknown scenario field",
        ),
        ('[[axes]]\npath = "nosuch.x"\nvalues = [0.1]', "axes[0].path", "SECTION.FIELD"),
        (
            '[set]\n"noise.wheel_speed_sigma" = -1.0',
            "set.noise.wheel_speed_sigma",
            "must not be negative",
        ),
        (
            '[[axes]]\npath = "sensor.miss_probability"\nvalues = [0.1, 1.5]',
            "axes[0].values[1]",
            "must be at most 1",
        ),
        (
            '[[axes]]\nname = "b"\nvalues = [1]\n[axes.set]\nbeams = [["m0", "nope"]]',
            "axes[0].set.beams[0]",
            "unknown beam 'nope'",
        ),
        (
            '[[axes]]\nname = "n"\nvalues = [1, 2]\n[axes.set]\n"noise.axle_scale" = [1.0]',
            "axes[0].set.noise.axle_scale",
            "expected 2 values",
        ),
        ('[[axes]]\npath = "sensor.sigma"\nvalues = []', "axes[0].values", "non-empty"),
        (
            '[[axes]]\npath = "sensor.sigma"\nvalues = [[1]]',
            "axes[0].values[0]",
            "numbers, strings",
        ),
        ("chunk = 0", "chunk", "at least 1"),
        ('colour = "red"', "colour", "unknown field"),
        ("seeds = 0", "seeds", "at least 1"),
    ],
)
def test_bad_sweeps_name_the_file_and_the_field(
    tiny_world: Path, body: str, field: str, words: str
) -> None:
    p = write(tiny_world, 'base = "tinypuck.toml"\n' + body)
    with pytest.raises(InputError) as info:
        load_sweep(p, SCENARIOS)
    err = info.value
    assert err.source == str(p) and err.field == field, str(err)
    assert words in err.message, str(err)
    assert "\n" not in str(err)


def test_base_must_exist_and_be_an_epuck(tiny_world: Path) -> None:
    p = write(tiny_world, 'base = "no-such-scenario"')
    with pytest.raises(InputError, match="base"):
        load_sweep(p, SCENARIOS)
    p = write(tiny_world, 'base = "fig3"')
    with pytest.raises(InputError, match="not an e-puck"):
        load_sweep(p, SCENARIOS)


def test_valid_paths() -> None:
    assert valid_path("noise.wheel_speed_sigma") and valid_path("beams")
    assert valid_path("simulation.seeds") and valid_path("schedule.dwell")
    assert not valid_path("noise") and not valid_path("noise.nope") and not valid_path("")


def test_conditions_are_picked_by_name_for_every_point(tiny_world: Path) -> None:
    text = (tiny_world / "tiny-sweep.toml").read_text()
    sw = load_sweep(
        write(
            tiny_world, text.replace("chunk = 5", 'chunk = 5\nconditions = ["self-calibrating"]')
        ),
        SCENARIOS,
    )
    assert all(p.scenario.estimator.conditions == ("self-calibrating",) for p in sw.points)
    assert sw.points[0].overrides["estimator.conditions"] == ["self-calibrating"]
    with pytest.raises(InputError) as bad:
        load_sweep(
            write(
                tiny_world,
                text.replace("chunk = 5", 'chunk = 5\nconditions = ["beam-updates", "ekf2"]'),
            ),
            SCENARIOS,
        )
    assert bad.value.field == "conditions" and "unknown estimator 'ekf2'" in bad.value.message
    default = load_sweep(tiny_world / "tiny-sweep.toml", SCENARIOS)
    assert default.points[0].scenario.estimator.conditions == (
        "odometry-only",
        "beam-updates",
        "self-calibrating",
    )


def open_loop(condition: str) -> str:
    """The registered estimator a re-planning condition's estimator extends: the same filter
    without re-planning (the nearest registered base class)."""
    names = {e.batched: e.name for e in ESTIMATORS.values()}
    cls = ESTIMATORS[condition].batched
    return next(names[base] for base in cls.__mro__[1:] if base in names)


def test_the_registry_pairs_each_replanning_condition_with_its_filter() -> None:
    assert DEFAULT_CONDITIONS == DEFAULT
    assert REPLANNING == ("replanning", "replanning-calibrating")
    assert [open_loop(c) for c in REPLANNING] == ["beam-updates", "self-calibrating"]
    assert all(not ESTIMATORS[open_loop(c)].batched.replans for c in REPLANNING)


def test_the_shipped_sweeps_run_the_default_or_the_paired_replanning_conditions() -> None:
    """Every shipped sweep runs the three default conditions, but those named ``*-replanning``,
    which run every re-planning condition beside its open-loop estimator (the plain filter on
    the same seeds, for the paired gain of re-planning), in registry order."""
    paired = tuple(ordered([c for r in REPLANNING for c in (open_loop(r), r)]))
    replanning = set()
    for path in sorted((SCENARIOS / "sweeps").glob("*.toml")):
        sw = load_sweep(path, SCENARIOS)
        expected = paired if sw.name.endswith("-replanning") else DEFAULT
        expected = OWN_CONDITIONS.get(sw.name, expected)
        if sw.name.endswith("-replanning"):
            replanning.add(sw.name)
        for p in sw.points:
            assert p.scenario.estimator.conditions == expected, path.name
    assert replanning == {"fig6-replanning", "fig7-replanning"}


def test_the_replanning_sweeps_scale_the_base_noise_like_the_noise_sweeps() -> None:
    for name in ("fig6-replanning", "fig7-replanning"):
        sw = load_sweep(SCENARIOS / "sweeps" / f"{name}.toml", SCENARIOS)
        noise = load_sweep(SCENARIOS / "sweeps" / f"{name.split('-')[0]}-noise.toml", SCENARIOS)
        assert sw.base.name == noise.base.name and sw.axes == ("noise_level",)
        levels = {p.values["noise_level"]: p.scenario.noise for p in sw.points}
        same = {p.values["noise_level"]: p.scenario.noise for p in noise.points}
        assert sorted(levels) == [0.0, 1.0, 2.0]
        assert all(levels[lv] == same[lv] for lv in levels), name
        assert levels[1.0] == dataclasses.replace(sw.base.noise, robots="cited", population=False)


@pytest.mark.parametrize("bad", ["", "a b", "x/y"])
def test_sweep_name_rule(tmp_path: Path, bad: str) -> None:
    p = write(tmp_path, f'name = "{bad}"\nbase = "fig6"\n')
    with pytest.raises(InputError) as info:
        load_sweep(p, SCENARIOS)
    assert info.value.field == "name"
    assert info.value.message == "use letters, digits, '-', '_' or '.' only"


def test_the_baseline_sweeps_parse() -> None:
    """The tuning, misspecification and ablation sweeps: robots from the prior in every point,
    tuning seeds disjoint from the evaluation ones."""
    from pipeline.io.scenario import load_scenario
    from pipeline.io.sweep_file import load_sweep

    for name, points in (
        ("fig6-tuning", 9),
        ("fig7-tuning", 10),
        ("fig6-misspecification", 5),
        ("fig6-ablation", 1),
    ):
        sw = load_sweep(SCENARIOS / "sweeps" / f"{name}.toml", SCENARIOS)
        assert len(sw.points) == points, name
        for p in sw.points:
            noise = p.scenario.noise
            assert noise.population and noise.left_wheel_scale == 1.0 == noise.axle_scale
            assert noise.wheel_scale_spread == 0.0146 and noise.axle_scale_spread == 0.0566
            assert p.scenario.simulation.seeds >= 30
        if name.endswith("-tuning"):
            base = load_scenario(SCENARIOS / f"{name.removesuffix('-tuning')}.toml")
            assert sw.points[0].scenario.simulation.seed != base.simulation.seed
            assert sw.points[0].scenario.estimator.heading_variance == 0.0
