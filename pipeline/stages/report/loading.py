"""What the report reads from the store: the artifacts it is made from (by their keys), and per
scenario the newest simulate artifact's tables with the build and optimize artifacts it was
made from. Nothing is recomputed here."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from ...artifacts import ArtifactStore
from ...errors import StageError
from ..build import STAGE as BUILD
from ..build import read_desired, read_scenario_record
from ..claims import GROUP as CLAIMS_GROUP
from ..claims import STAGE as CLAIMS
from ..context import StageContext
from ..engines import is_monte_carlo
from ..names import DESIGN_SWEEP
from ..optimize import STAGE as OPTIMIZE
from ..optimize import read_path_table, read_schedule
from ..replay import STAGE as REPLAY
from ..simulate import STAGE as SIMULATE
from ..simulate import read_simulation_table
from ..sweep import STAGE as SWEEP


def newest(store: ArtifactStore, stage: str, name: str) -> str:
    """The key of the newest ``stage`` artifact of ``name`` (a scenario or a sweep).

    Raises
    ------
    StageError
        When there is none, naming the command that makes it (``beamtrack STAGE NAME``).
    """
    key = store.latest(stage, name)
    if key is None:
        raise StageError(f"no {stage} artifact for {name}: run 'beamtrack {stage} {name}'")
    return key


@dataclass(frozen=True)
class SimulateArtifact:
    """One simulate artifact (``simulate/SCENARIO/KEY``), its tables read through
    :func:`~pipeline.stages.simulate.read_simulation_table`."""

    store: ArtifactStore
    scenario: str
    key: str

    def table(self, stem: str) -> pd.DataFrame:
        """The table ``stem`` (no ``.csv``); StageError when this artifact has none."""
        return required(self.optional_table(stem), f"{SIMULATE}/{self.scenario}/{stem}")

    def optional_table(self, stem: str) -> pd.DataFrame | None:
        """The table ``stem`` (no ``.csv``), None when this artifact has none."""
        return read_simulation_table(self.store, self.scenario, self.key, stem)


@dataclass(frozen=True)
class ScenarioResults:
    """The stored results of one scenario, as read from its artifacts."""

    name: str
    scenario: dict[str, Any]
    schedule: dict[str, Any]
    runs: pd.DataFrame
    trajectory: pd.DataFrame | None
    crossings: pd.DataFrame | None
    keys: dict[str, str]
    desired: pd.DataFrame
    initial_path: pd.DataFrame | None
    final_path: pd.DataFrame
    simulation: SimulateArtifact
    engine: str

    @property
    def monte_carlo(self) -> bool:
        """Simulated by a Monte Carlo engine (runs and summary over seeds: the e-puck)."""
        return is_monte_carlo(self.engine)

    def table(self, stem: str) -> pd.DataFrame:
        """The simulate artifact's table ``stem`` (no ``.csv``); StageError when it is missing."""
        return self.simulation.table(stem)

    def optional_table(self, stem: str) -> pd.DataFrame | None:
        """The simulate artifact's table ``stem`` (no ``.csv``), None when it was not written."""
        return self.simulation.optional_table(stem)


def load_results(ctx: StageContext, name: str) -> ScenarioResults:
    """Read the newest simulate artifact of ``name`` and its inputs."""
    store = ctx.store
    sim_key = newest(store, SIMULATE, name)
    manifest = store.manifest(SIMULATE, name, sim_key)
    build_key = manifest["inputs"][BUILD]
    opt_key = manifest["inputs"][OPTIMIZE]
    try:
        scenario = read_scenario_record(store, name, build_key)
        schedule = read_schedule(store, name, opt_key)
    except (OSError, ValueError) as exc:
        raise StageError(f"{name}: cannot read its artifacts: {exc}") from None
    simulation = SimulateArtifact(store, name, sim_key)
    return ScenarioResults(
        name,
        scenario,
        schedule,
        simulation.table("runs"),
        simulation.optional_table("trajectory"),
        simulation.optional_table("crossings"),
        {BUILD: build_key, OPTIMIZE: opt_key, SIMULATE: sim_key},
        read_desired(store, name, build_key),
        read_path_table(store, name, opt_key, "initial"),
        required(read_path_table(store, name, opt_key, "final"), f"{OPTIMIZE}/{name}/final"),
        simulation,
        str(manifest["params"].get("engine", "")),
    )


def required(table: pd.DataFrame | None, what: str) -> pd.DataFrame:
    """``table`` read by a stage's reader, or a StageError naming ``what`` when it was not
    written."""
    if table is None:
        raise StageError(f"{what}: not in its artifact")
    return table


def newest_keys(ctx: StageContext, stage: str) -> dict[str, str]:
    """``STAGE/NAME`` → the newest ``stage`` artifact's key, for every name with one."""
    found = ((n, ctx.store.latest(stage, n)) for n in ctx.store.names(stage))
    return {f"{stage}/{n}": k for n, k in found if k is not None}


def replay_keys(ctx: StageContext) -> dict[str, str]:
    """``replay/NAME`` → the newest replay artifact's key, for every replayed dataset."""
    return newest_keys(ctx, REPLAY)


def report_inputs(
    ctx: StageContext, names: list[str], sweeps: list[str] | None = None
) -> dict[str, str]:
    """The artifacts the report over ``names`` and ``sweeps`` is made from, by their keys: the
    newest simulate artifact of every scenario and sweep, and the newest claims, replay and
    design-sweep artifacts when there are any (read from the store alone, so that an up-to-date
    report is found without reading a table or drawing a figure, and a new design or replay
    makes it again)."""
    store = ctx.store
    inputs: dict[str, str] = {}
    for name in names:
        inputs[f"{SIMULATE}/{name}"] = newest(store, SIMULATE, name)
    claims = store.latest(CLAIMS, CLAIMS_GROUP)
    if claims is not None:
        inputs[f"{CLAIMS}/{CLAIMS_GROUP}"] = claims
    for name in sorted(sweeps or []):
        inputs[f"{SWEEP}/{name}"] = newest(store, SWEEP, name)
    inputs.update(replay_keys(ctx))
    inputs.update(newest_keys(ctx, DESIGN_SWEEP))
    return inputs
