"""``check-reference``: the statistical rule, the planning check, and its power on fig6 and fig7.

The power test runs the sec. V Monte Carlo of fig6 and fig7 (100 seeds, every default condition)
under the committed reference schedule, without the switching-time heuristic: once as the reference,
once unchanged but for a 1e-9 m shift of the initial pose (a rerun whose last bits differ), and
once with 10 % more random wheel noise on the same seeds. The first must match, the second not.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from cli.main import app
from pipeline.errors import StageError
from pipeline.estimation.registry import DEFAULT_CONDITIONS
from pipeline.io.scenario import load_scenario
from pipeline.scenario_numerics import desired_trajectory
from pipeline.sim.epuck.compiled import run_epuck_compiled as run_epuck
from pipeline.sim.epuck.config import CONDITIONS, EpuckConfig
from pipeline.sim.epuck.metrics import run_table
from pipeline.sim.epuck.resolve import epuck_config
from pipeline.specs import Scenario
from pipeline.stages.reference import (
    FLOOR,
    METRICS,
    SCHEDULES,
    as_stored,
    compare,
    compare_paired,
    compare_runs,
    compare_schedules,
    level_problem,
    paired_problems,
    planning_problem,
    summarize,
)
from pipeline.switching.simulate import time_grid
from pipeline.trajectories import SampledTrajectory

from ..conftest import REPO, SCENARIOS, TINY_SWEEP, TINYPUCK

# ------------------------------------------------------------------------------ the level rule


def test_level_rule_matches_within_z_standard_errors_and_says_its_tolerance() -> None:
    ref = (0.0500, 0.0490, 0.0510)  # se = 0.001 / 1.96 each: tolerance 4·√2·0.00051 + 1e-6
    tol = 4 * np.hypot(0.001 / 1.96, 0.001 / 1.96) + FLOOR
    assert level_problem("s / c", "m", (0.05 + 0.99 * tol, 0.049, 0.051), ref) is None
    line = level_problem("s / c", "m", (0.05 + 1.01 * tol, 0.049, 0.051), ref)
    assert line is not None
    assert line.startswith("s / c: m 0.0529")
    assert f"tolerance ±{tol:.2g} = 4·SE" in line and "\n" not in line


def test_level_rule_with_zero_width_intervals_is_the_floor() -> None:
    assert level_problem("r", "detected_median", (72.0, 72.0, 72.0), (72.0, 72.0, 72.0)) is None
    assert level_problem("r", "m", (1.0 + 0.5 * FLOOR, 1.0, 1.0), (1.0, 1.0, 1.0)) is None
    assert level_problem("r", "detected_median", (72.5, 72.5, 72.5), (72.0, 72.0, 72.0))


def test_level_rule_nan_handling() -> None:
    nan = float("nan")
    assert level_problem("r", "m", (nan, nan, nan), (nan, nan, nan)) is None
    line = level_problem("r", "m", (nan, nan, nan), (0.1, 0.09, 0.11))
    assert line == "r: m nan vs reference 0.1 (undefined)"
    line = level_problem("r", "m", (0.1, nan, nan), (0.1, 0.09, 0.11))
    assert line == "r: m 0.1 vs reference 0.1 (no interval to form a tolerance)"


def _runs(values: dict[tuple[str, str], np.ndarray], lost: bool = True) -> pd.DataFrame:
    frames = []
    for (scen, cond), v in values.items():
        frames.append(
            pd.DataFrame(
                {
                    "scenario": scen,
                    "condition": cond,
                    "seed": np.arange(v.size),
                    **{m: v * (i + 1) for i, m in enumerate(METRICS)},
                    "lost": lost,
                }
            )
        )
    return as_stored(pd.concat(frames, ignore_index=True))


def test_summarize_is_deterministic_and_holds_the_intervals() -> None:
    rng = np.random.default_rng(1)
    runs = _runs({("s", "a"): rng.normal(1.0, 0.1, 100), ("s", "b"): rng.normal(2.0, 0.1, 100)})
    s1, s2 = summarize(runs), summarize(runs.sample(frac=1.0, random_state=3))
    pd.testing.assert_frame_equal(s1, s2)  # neither the generator nor the row order matters
    for m in METRICS:
        assert (s1[f"{m}_ci95_low"] < s1[f"{m}_median"]).all()
        assert (s1[f"{m}_median"] < s1[f"{m}_ci95_high"]).all()
    assert (s1["fraction_lost"] == 1.0).all()
    assert 0.95 < s1["fraction_lost_ci95_low"].iloc[0] < 0.97  # Wilson, 100 of 100
    # the interval width is what the sampling spread predicts: se of a median ≈ 1.25 σ/√n
    se = (s1["estimate_rms_m_ci95_high"] - s1["estimate_rms_m_ci95_low"]) / 3.92
    assert ((se > 0.5 * 0.0125) & (se < 2 * 0.0125)).all()


def test_compare_reports_missing_rows_seeds_and_values() -> None:
    rng = np.random.default_rng(2)
    v = rng.normal(1.0, 0.1, 100)
    ref = summarize(_runs({("s", "a"): v, ("s", "b"): v}))
    assert compare(summarize(_runs({("s", "a"): v, ("s", "b"): v})), ref) == []
    problems = compare(summarize(_runs({("s", "a"): v[:50]})), ref)
    assert problems[0] == "s / a: 50 seeds, reference has 100"
    assert problems[-1] == "s / b: missing from the current results"
    shifted = compare(summarize(_runs({("s", "a"): v + 0.2, ("s", "b"): v})), ref)
    assert len(shifted) == len(METRICS)  # every metric of row a, nothing of row b
    assert all(p.startswith("s / a: ") and "tolerance ±" in p for p in shifted)
    lost = compare(summarize(_runs({("s", "a"): v, ("s", "b"): v}, lost=False)), ref)
    assert [p.split(" (")[0] for p in lost] == [
        "s / a: fraction_lost 0 vs reference 1",
        "s / b: fraction_lost 0 vs reference 1",
    ]


def test_compare_refuses_a_reference_without_intervals() -> None:
    v = np.linspace(0.0, 1.0, 20)
    old = summarize(_runs({("s", "a"): v})).drop(columns=["estimate_rms_m_ci95_low"])
    with pytest.raises(StageError, match="estimate_rms_m_ci95_low"):
        compare(summarize(_runs({("s", "a"): v})), old)


# ----------------------------------------------------------------------------- paired checks


def test_paired_checks_see_a_shift_and_a_spread_change_the_level_check_misses() -> None:
    rng = np.random.default_rng(4)
    x = 0.05 + 0.002 * rng.standard_normal(100)
    assert paired_problems("r", "m", x.copy(), x) == []
    shifted = paired_problems("r", "m", x + 2e-4, x)  # 0.1 σ: far inside the level tolerance
    assert len(shifted) == 1 and shifted[0].startswith("r: m per-seed change +0.0002 ")
    wider = paired_problems("r", "m", np.median(x) + 1.1 * (x - np.median(x)), x)
    assert len(wider) == 1 and wider[0].startswith("r: m spread change +")
    ref, new = summarize(_runs({("s", "a"): x})), _runs({("s", "a"): x + 2e-4})
    assert compare(summarize(new), ref) == []
    assert compare_runs(new, ref, _runs({("s", "a"): x}))


def test_paired_checks_pass_when_a_few_runs_change_their_course() -> None:
    rng = np.random.default_rng(5)
    x = 0.05 + 0.002 * rng.standard_normal(100)
    y = x.copy()
    y[rng.choice(100, 10, replace=False)] = 0.05 + 0.002 * rng.standard_normal(10)
    assert paired_problems("r", "m", y, x) == []


def test_paired_checks_nan_handling() -> None:
    x = np.linspace(0.0, 1.0, 50)
    y = x.copy()
    x[3] = y[3] = np.nan  # undefined in both: left out
    assert paired_problems("r", "m", y, x) == []
    y[7] = np.nan
    assert paired_problems("r", "m", y, x) == [
        "r: m finite in only one of the runs for 1 of 50 seeds"
    ]
    assert paired_problems("r", "m", np.full(4, np.nan), np.full(4, np.nan)) == []


def test_compare_paired_needs_the_same_seeds() -> None:
    v = np.linspace(0.0, 1.0, 30)
    ref = _runs({("s", "a"): v, ("s", "b"): v})
    cur = _runs({("s", "a"): v})
    cur["seed"] += 100
    assert compare_paired(cur, ref) == ["s / a: not the reference's seeds, no paired comparison"]


# --------------------------------------------------------------------------------- planning


def _schedule(n: int, cost: float = 0.09097814) -> dict[str, object]:
    seq = [("A", "B", "C")[i % 3] for i in range(n)]
    return {"sequence": seq, "times": [0.5 * (i + 1) for i in range(n - 1)], "cost": cost}


def test_planning_changes_are_named() -> None:
    ref = _schedule(81)
    assert planning_problem("fig7", _schedule(81), ref) is None
    more = _schedule(86)
    more["sequence"][36] = "B"  # type: ignore[index]
    line = planning_problem("fig7", more, ref)
    assert line is not None
    assert line.startswith(
        "planning changed: fig7: 86 modes vs 81 in the reference (first difference at mode 37)"
    )
    assert planning_problem("fig7", _schedule(86), ref) == (
        "planning changed: fig7: 86 modes vs 81 in the reference (first difference at mode 82); "
        "cost J 0.09097814 vs 0.09097814"
    )
    swapped = _schedule(81)
    swapped["sequence"][4] = "A"  # type: ignore[index]
    line = planning_problem("fig7", swapped, ref)
    assert line is not None and "mode 5 chases A vs B in the reference (81 modes)" in line


def test_planning_tolerances_on_times_and_cost() -> None:
    ref = _schedule(10)
    near = _schedule(10, cost=0.09097814 * (1 + 5e-9))
    near["times"] = [t + 5e-7 for t in near["times"]]  # type: ignore[attr-defined]
    assert planning_problem("s", near, ref) is None
    late = _schedule(10)
    late["times"][3] += 2e-6  # type: ignore[index]
    line = planning_problem("s", late, ref)
    assert line is not None and "switching times differ by up to 2e-06 s" in line
    assert "first at switch 4: 2.000002 s vs 2 s in the reference" in line
    dearer = _schedule(10, cost=0.09097814 * (1 + 2e-8))
    line = planning_problem("s", dearer, ref)
    assert line is not None and "relative difference 2e-08, tolerance 1e-08" in line


def test_compare_schedules_splits_changes_from_missing() -> None:
    ref = {"a": _schedule(3), "b": _schedule(4), "c": _schedule(5)}
    changes, problems = compare_schedules({"a": _schedule(3), "b": _schedule(5)}, ref)
    assert [c.split(";")[0] for c in changes] == [
        "planning changed: b: 5 modes vs 4 in the reference (first difference at mode 5)"
    ]
    assert problems == ["c: no schedule in the current results"]


# ------------------------------------------------------------------------ through the command


def test_check_reference_command(tmp_path: Path) -> None:
    (tmp_path / "tinypuck.toml").write_text(TINYPUCK)
    (tmp_path / "tiny-sweep.toml").write_text(TINY_SWEEP)
    results, refdir = tmp_path / "results", tmp_path / "reference"
    runner = CliRunner()

    def run(*args: str) -> tuple[int, str, str]:
        res = runner.invoke(app, ["--results", str(results), *args])
        return res.exit_code, res.stdout, res.stderr

    assert run("simulate", str(tmp_path / "tinypuck.toml"))[0] == 0
    assert run("sweep", str(tmp_path / "tiny-sweep.toml"), "--executor", "serial")[0] == 0
    opts = [
        f"--reference={refdir / 's.csv'}",
        f"--reference-runs={refdir / 'r.csv'}",
        f"--sweep-reference={refdir / 'w.csv'}",
        f"--schedules={refdir / 'schedules'}",
    ]
    code, _, err = run("check-reference", *opts)  # nothing to compare with yet
    assert code == 1
    assert err.startswith(f"error: {refdir / 's.csv'}: no reference file") and err.count("\n") == 1
    code, out, _ = run("check-reference", "--update", *opts)
    assert code == 0 and "and 1 schedule in" in out
    stored = json.loads((refdir / "schedules" / "tinypuck.json").read_text())
    assert stored["sequence"] == ["E", "N"] and stored["method"] == "given"
    n = len(DEFAULT_CONDITIONS)  # rows: 12 seeds, and 4 sweep points, per condition
    assert len(pd.read_csv(refdir / "r.csv")) == 12 * n
    assert len(pd.read_csv(refdir / "w.csv")) == 4 * n
    code, out, err = run("check-reference", *opts)
    assert (code, err) == (0, "") and out.count("ok:") == 3

    stored["times"][0] += 1e-3
    (refdir / "schedules" / "tinypuck.json").write_text(json.dumps(stored))
    s = pd.read_csv(refdir / "w.csv")
    s.loc[3, "detected_median"] += 5
    s.to_csv(refdir / "w.csv", index=False)
    code, _, err = run("check-reference", *opts)
    lines = err.splitlines()
    assert code == 1 and len(lines) == 2
    assert lines[0].startswith("planning changed: tinypuck: switching times differ by up to 0.001")
    assert lines[1].startswith("mismatch: tiny-sweep / ") and "tolerance ±" in lines[1]


# --------------------------------------------------------------- power on fig6 and fig7


def _epuck_runs(scenario: Scenario, cfg: EpuckConfig) -> pd.DataFrame:
    seeds = np.random.SeedSequence(scenario.simulation.seed).spawn(scenario.simulation.seeds)
    ids = np.arange(len(seeds))
    tables = [
        run_table(run_epuck(cfg, seeds, c), scenario.name, ids, cfg.lost_threshold)
        for c in CONDITIONS
    ]
    return as_stored(pd.concat(tables, ignore_index=True))


def _config(scenario: Scenario) -> EpuckConfig:
    """The scenario under its committed reference schedule (no heuristic run)."""
    schedule = json.loads((REPO / SCHEDULES / f"{scenario.name}.json").read_text())
    _, x_d = desired_trajectory(scenario)
    sim = scenario.simulation
    t = time_grid(0.0, sim.duration, sim.dt, [])
    desired = SampledTrajectory(t, x_d.sample(t))
    return epuck_config(scenario, schedule["sequence"], schedule["times"], desired)


@pytest.mark.parametrize("name", ["fig6", "fig7"])
def test_ten_percent_more_wheel_noise_is_caught_and_an_unchanged_rerun_is_not(
    name: str,
) -> None:
    """The whole scenario (fig7's dozen loops, 720 s, about 4 s with the compiled engine): on
    its first two loops alone, with the pose-only filter tuned at 1 rad²/m, 10 % more wheel
    noise moved no statistic past its tolerance."""
    t0 = time.perf_counter()
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    cfg = _config(scenario)
    reference = _epuck_runs(scenario, cfg)
    ref_summary = summarize(reference)

    shifted = dataclasses.replace(cfg, x0=cfg.x0 + np.array([1e-9, 0.0, 0.0]))
    rerun = _epuck_runs(scenario, shifted)
    assert not rerun[list(METRICS)].equals(reference[list(METRICS)])  # not bit-identical
    assert compare_runs(rerun, ref_summary, reference) == []

    noisier = dataclasses.replace(
        scenario,
        noise=dataclasses.replace(
            scenario.noise, wheel_speed_sigma=1.1 * scenario.noise.wheel_speed_sigma
        ),
    )
    changed = compare_runs(_epuck_runs(noisier, _config(noisier)), ref_summary, reference)
    print(f"\n{name}: {time.perf_counter() - t0:.1f} s; 10 % more wheel noise:")
    print("\n".join(changed))
    assert changed
