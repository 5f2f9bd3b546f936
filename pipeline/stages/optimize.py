"""Stage 2, optimize: the switching schedule of a scenario.

This stage takes the schedule given explicitly in the scenario (``[schedule]``, or the generating
sequence of a ``primitives`` trajectory), simulates it with the noiseless unicycle of eq. (1) under
the chase primitives, and evaluates the tracking cost. It writes ``schedule.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..io.scenario import Scenario, ScheduleSpec
from ..sim import tracking_metrics
from ..switching import simulate_schedule
from ..trajectories import SampledReference
from ..world import initial_state, scenario_modes, sequence_indices
from .build import STAGE as BUILD
from .context import StageContext, StageResult, done, existing
from .tables import read_table

STAGE = "optimize"


def given_schedule(scenario: Scenario, source: str) -> ScheduleSpec:
    """The schedule written in the scenario, or the generating sequence of ``primitives``."""
    if scenario.schedule is not None:
        return scenario.schedule
    if scenario.trajectory.kind == "primitives":
        return ScheduleSpec(scenario.trajectory.sequence, scenario.trajectory.times)
    raise InputError(
        source,
        "schedule",
        "missing: this trajectory kind needs a [schedule] "
        "table (sequence of landmark names and interior switching times)",
    )


def load_reference(ctx: StageContext, scenario: str, build_key: str) -> SampledReference:
    """``x_d`` as sampled by the build stage."""
    df = read_table(ctx.store.directory(BUILD, scenario, build_key) / "desired.csv")
    arr = df.to_numpy(dtype=float)
    return SampledReference(arr[:, 0], arr[:, 1:])


def evaluate_schedule(
    scenario: Scenario, schedule: ScheduleSpec, reference: SampledReference
) -> dict[str, Any]:
    """Simulate a schedule from the initial state and measure it against the reference."""
    sim = scenario.simulation
    traj = simulate_schedule(
        scenario_modes(scenario),
        sequence_indices(scenario, schedule.sequence),
        schedule.times,
        initial_state(scenario, reference),
        0.0,
        sim.duration,
        sim.dt,
    )
    m = tracking_metrics(
        traj.t, traj.x, reference.sample(traj.t), np.array(scenario.optimize.weight)
    )
    return {"cost": m.cost, "tracking_rms": m.rms, "tracking_max": m.max, "tracking_final": m.final}


def run_optimize(ctx: StageContext, scenario: Scenario, build_key: str, source: str) -> StageResult:
    """Produce the schedule artifact for ``scenario`` (skipped when it exists)."""
    schedule = given_schedule(scenario, source)
    params: dict[str, Any] = {
        "method": "given",
        "sequence": list(schedule.sequence),
        "times": list(schedule.times),
        "weight": list(scenario.optimize.weight),
    }
    inputs = {BUILD: build_key}
    key, found = existing(ctx, STAGE, scenario.name, inputs, params)
    if found:
        return found
    reference = load_reference(ctx, scenario.name, build_key)
    evaluation = evaluate_schedule(scenario, schedule, reference)
    result = {
        "method": "given",
        "sequence": list(schedule.sequence),
        "times": list(schedule.times),
        "t0": 0.0,
        "tf": scenario.simulation.duration,
        "modes": len(schedule.sequence),
        "switches": len(schedule.times),
        "initial_cost": evaluation["cost"],
        "iterations": 0,
        "converged": None,
        "history": [],
        **evaluation,
    }
    with ctx.store.open(STAGE, scenario.name, key) as w:
        w.write_json("schedule.json", result)
        path = ctx.store.commit(w, params=params, inputs=inputs)
    return done(ctx, STAGE, scenario.name, key, path)
