"""The tables a results page (:mod:`.docs`) makes from the manifests of the artifacts a report was
made from, beside the report's own tables: the claims stage's parameters, the planning times
(and the benchmark tables of ``make bench``), the replay's goals and update times, and the
sweeps' descriptions. Each takes the store and the report's inputs (artifact → key)."""

from __future__ import annotations

import pandas as pd

from ...artifacts import ArtifactStore
from ...errors import StageError
from ..optimize import STAGE as OPTIMIZE
from ..replay import STAGE as REPLAY
from ..sweep import STAGE as SWEEP
from ..sweep import read_sweep_spec
from ..tables import read_table

#: The benchmark tables of the switching page, when ``make bench`` wrote them
#: (``results/bench/NAME.csv``).
BENCH_TABLES = ("switching_baselines", "switching_scaling")


def claims_extra(store: ArtifactStore, inputs: dict[str, str]) -> dict[str, pd.DataFrame]:
    """``claims_parameters``: trials per beam source and the root seed of the sec. III
    checks (the claims manifest's parameters)."""
    art = next((a for a in inputs if a.startswith("claims/")), None)
    if art is None:
        return {}
    stage, group = art.split("/", 1)
    prm = store.manifest(stage, group, inputs[art])["params"]
    sources = list(prm.get("sources", []))
    row = {
        "trials": prm["trials"],
        "seed": prm["seed"],
        "sources": len(sources),
        "source_names": ", ".join(map(str, sources)),
    }
    return {"claims_parameters": pd.DataFrame([row])}


def planning_extra(store: ArtifactStore, inputs: dict[str, str]) -> dict[str, pd.DataFrame]:
    """``planning``: per scenario, the optimize stage's wall time (``planning_time_s`` of its
    manifest; the time of the run that made the artifact, on whatever machine made it)."""
    rows = []
    for art, key in inputs.items():
        stage, name = art.split("/", 1)
        if stage != "simulate":
            continue
        opt_key = store.manifest(stage, name, key)["inputs"].get(OPTIMIZE)
        if opt_key is None:
            continue
        man = store.manifest(OPTIMIZE, name, opt_key)
        rows.append({"scenario": name, "planning_time_s": man.get("planning_time_s")})
    tables = {"planning": pd.DataFrame(rows)} if rows else {}
    for stem in BENCH_TABLES:
        path = store.root / "bench" / f"{stem}.csv"
        if path.is_file():
            tables[f"bench_{stem}"] = read_table(path)
    return tables


def replay_extra(store: ArtifactStore, inputs: dict[str, str]) -> dict[str, pd.DataFrame]:
    """``replay_evaluation``: per dataset, the goal (m) and the travel skipped before errors
    count (m), from the replay's dataset parameters; ``replay_step_ms``: per dataset and
    estimator, the median and 95th percentile CPU time of an update (ms, ``step_ms`` of the
    replay's manifest: the run that made the artifact, on whatever machine)."""
    rows = []
    steps = []
    for art, key in inputs.items():
        stage, name = art.split("/", 1)
        if stage != REPLAY:
            continue
        ev = store.manifest(stage, name, key)["params"]["dataset"].get("evaluation", {})
        rows.append(
            {
                "dataset": name,
                "goal_m": ev.get("goal"),
                "skip_distance_m": ev.get("skip_distance"),
            }
        )
        for est, st in store.manifest(stage, name, key).get("step_ms", {}).items():
            steps.append({"dataset": name, "estimator": est, **st})
    out = {"replay_evaluation": pd.DataFrame(rows)} if rows else {}
    if steps:
        out["replay_step_ms"] = pd.DataFrame(steps)
    return out


def sweeps_extra(store: ArtifactStore, inputs: dict[str, str]) -> dict[str, pd.DataFrame]:
    """``sweeps``: per sweep, its description, base scenario, axes (comma-separated) and seeds
    per point, from the sweep file stored in its artifact."""
    rows = []
    for art, key in inputs.items():
        stage, name = art.split("/", 1)
        if stage != SWEEP:
            continue
        try:
            spec = read_sweep_spec(store, name, key)
        except (OSError, ValueError) as exc:
            raise StageError(f"{art}/{key}: cannot read its sweep file: {exc}") from None
        rows.append(
            {
                "sweep": name,
                "description": spec.get("description", ""),
                "base": spec.get("base", ""),
                "axes": ",".join(spec.get("axes", [])),
                "seeds": spec.get("seeds"),
            }
        )
    return {"sweeps": pd.DataFrame(rows)} if rows else {}
