"""The nodes: every command of the command line that writes artifacts runs through one."""

from __future__ import annotations

from typing import Any

import typer.main

from cli.main import app
from pipeline.stages.graph import Node, Shipped
from pipeline.stages.nodes import NODES, enumerate_jobs

from ..conftest import SCENARIOS

#: The commands that write no artifact (they read, list or check); ``reproduce`` runs the graph.
WRITE_NOTHING = {
    "scenario list",
    "scenario show",
    "scenario validate",
    "artifacts list",
    "artifacts verify",
    "artifacts diff",
    "check-reference",
    "reproduce",
}


def cli_commands(group: Any, prefix: str = "") -> list[str]:
    """Every leaf command of a click group by its full name (``scenario build``)."""
    names = []
    for name, cmd in group.commands.items():
        full = f"{prefix}{name}"
        if hasattr(cmd, "commands"):  # a group of commands
            names += cli_commands(cmd, full + " ")
        else:
            names.append(full)
    return names


def off_the_graph(commands: list[str], nodes: dict[str, Node]) -> list[str]:
    """The commands that may write artifacts but run through no node."""
    on = {c for node in nodes.values() for c in node.commands}
    return sorted(c for c in commands if c not in on and c not in WRITE_NOTHING)


def test_every_command_that_writes_artifacts_is_a_node() -> None:
    commands = cli_commands(typer.main.get_command(app))
    assert {"scenario build", "sweep", "replay", "claims", "report", "design"} <= set(commands)
    assert off_the_graph(commands, NODES) == []
    # and every node's command is one of the command line's
    assert {c for n in NODES.values() for c in n.commands} <= set(commands)


def test_a_new_command_off_the_graph_is_found() -> None:
    assert off_the_graph(["sweep", "scenario show", "tabulate"], NODES) == ["tabulate"]


def test_the_shipped_jobs_read_and_write_what_their_nodes_declare() -> None:
    jobs = enumerate_jobs(Shipped(SCENARIOS, 100))
    assert {j.node_name for j in jobs} == set(NODES) - {"build", "optimize"}  # run in the chain
    for job in jobs:
        node = NODES[job.node_name]
        assert {w.split("/", 1)[0] for w in job.writes} <= set(node.writes), job.describe()
        upstream = {kind for a in node.after for kind in NODES[a].writes}
        assert {r.split("/", 1)[0] for r in job.reads} <= upstream, job.describe()


#: Loads ``pipeline.stages.nodes`` (then, with an argument, runs that node's claims job) in a
#: fresh interpreter and prints the stage modules and heavy libraries loaded, as JSON.
LOADED_AFTER = """
import json, sys
from pathlib import Path
import pipeline.stages.nodes as nodes
watched = json.loads(sys.argv[1])
if len(sys.argv) > 2:
    from pipeline.artifacts import ArtifactStore
    from pipeline.stages.context import StageContext
    from pipeline.stages.graph import Job, RunEnv
    ctx = StageContext(ArtifactStore(Path(sys.argv[2])), echo=lambda m: None)
    nodes.run_node(ctx, Job("claims", "", 0.0, params={"trials": 2}), RunEnv(Path(".")))
print(json.dumps(sorted(m for m in watched if m in sys.modules)))
"""
STAGE_MODULES = [
    f"pipeline.stages.{m}"
    for m in ("build", "optimize", "simulate", "sweep", "design", "replay", "claims", "report")
]


def test_the_graph_loads_no_stage_until_a_node_runs(tmp_path: Any) -> None:
    """Naming every node needs only the stages' names: a command loads the stages it runs and
    no others (the report's figures, the replay's readers and the design's planner stay
    unloaded for ``beamtrack simulate``); running the claims node loads the claims stage."""
    import json
    import subprocess
    import sys

    from ..conftest import REPO

    watched = json.dumps([*STAGE_MODULES, "matplotlib", "numba", "scipy"])

    def loaded(*args: str) -> list[str]:
        out = subprocess.run(
            [sys.executable, "-c", LOADED_AFTER, watched, *args],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        return list(json.loads(out.splitlines()[-1]))

    assert loaded() == []
    assert "pipeline.stages.claims" in loaded(str(tmp_path / "results"))
