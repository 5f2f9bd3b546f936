"""The tuning check of ``beamtrack check-reference``: the scenario files carry the pose-only
baseline's tuned process noise, and each must equal its tuning sweep's choice (the declared rule
of :mod:`pipeline.sweeps.tuning`, eq. (E.8) of docs/method/consistency.md).

A tuning sweep is a shipped sweep named ``BASE-tuning`` with one axis over a field of
``[estimator]`` (the tuned value) and fixed ``[set]`` overrides of other ``[estimator]`` fields
(the rest of the tuned model): the base scenario's file must hold the chosen axis value and
the fixed ones, or the check names each field that disagrees.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ...artifacts import ArtifactStore
from ...io.scenario import find_scenario, load_scenario
from ...sweeps.tuning import TUNED_CONDITION, TUNING_SUFFIX, TuningChoice, choose_from_runs
from ..sweep import STAGE as SWEEP
from ..sweep import read_sweep_spec, read_sweep_table
from .current import newest_keys


def tuning_sweeps(store: ArtifactStore) -> dict[str, str]:
    """Sweep name → newest key of every tuning sweep in ``store``."""
    return {n: k for n, k in newest_keys(store, SWEEP).items() if n.endswith(TUNING_SUFFIX)}


def tuned_fields(spec: dict[str, Any], choice: TuningChoice) -> dict[str, float]:
    """Dotted ``estimator.*`` path → the value the base scenario must hold: the axis's path at
    the chosen value, and every ``estimator.*`` override common to all points."""
    points = spec["points"]
    axis = spec["axes"][0]
    out: dict[str, float] = {}
    for path in points[0]["overrides"]:
        if not path.startswith("estimator.") or path == "estimator.conditions":
            continue
        values = {repr(p["overrides"].get(path)) for p in points}
        if len(values) == 1:
            out[path] = float(points[0]["overrides"][path])
        elif all(p["values"].get(axis) == p["overrides"].get(path) for p in points):
            out[path] = choice.value
    return out


def sweep_choice(store: ArtifactStore, name: str, key: str) -> TuningChoice:
    """The declared rule's choice from the sweep artifact ``key`` of tuning sweep ``name``."""
    spec = read_sweep_spec(store, name, key)
    runs = read_sweep_table(store, name, key, "runs")
    return choose_from_runs(runs, spec["axes"][0], TUNED_CONDITION)


def tuning_problems(store: ArtifactStore, scenario_dir: Path) -> list[str]:
    """One line per field of a base scenario that disagrees with its tuning sweep's choice
    (none when every scenario carries its tuned values)."""
    problems = []
    for name, key in sorted(tuning_sweeps(store).items()):
        spec = read_sweep_spec(store, name, key)
        choice = sweep_choice(store, name, key)
        if math.isnan(choice.value):
            problems.append(f"{name}: no grid value satisfies the tuning rule (widen the grid)")
            continue
        path = find_scenario(spec["base"], scenario_dir)
        scenario = load_scenario(path)
        for field, want in tuned_fields(spec, choice).items():
            have = float(getattr(scenario.estimator, field.split(".", 1)[1]))
            if not math.isclose(have, want, rel_tol=1e-12, abs_tol=0.0):
                problems.append(
                    f"{path}: {field} = {have:g}, but {name} chooses {want:g} (the tuning rule)"
                )
    return problems
