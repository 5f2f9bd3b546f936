"""The reproduce schedule: the longest jobs start first."""

from __future__ import annotations

from pathlib import Path

from pipeline.io.scenario import load_scenario
from pipeline.stages.reproduce import Job, ordered_jobs, replay_job, scenario_job

from ..conftest import SCENARIOS


def test_planned_scenarios_then_replays_then_the_rest_largest_first() -> None:
    jobs = [scenario_job(f, load_scenario(f)) for f in sorted(SCENARIOS.glob("*.toml"))]
    jobs += [replay_job(f) for f in sorted((SCENARIOS / "datasets").glob("*.toml"))]
    jobs.append(Job("filtering", "", 0.0))
    order = [j.describe() for j in ordered_jobs(jobs)]
    assert order[:2] == ["planned fig6", "planned fig7"]  # the heuristic's two long plans
    replays = [d for d in order if d.startswith("replay")]
    assert replays[0] == "replay random_long"  # its particle searches
    assert order[-1] == "filtering"
    kinds = [d.split()[0] for d in order]
    assert kinds == sorted(kinds, key=("planned", "replay", "scenario", "filtering").index)


def test_a_job_names_its_file() -> None:
    assert Job("replay", str(Path("x") / "random_1.toml"), 1.0).describe() == "replay random_1"
