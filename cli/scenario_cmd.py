"""``beamtrack scenario list | show | validate | build``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from pipeline.errors import InputError

from .common import (
    CommandList,
    ScenarioArg,
    echo_listing,
    handle_errors,
    run_command,
    scenario_path,
    settings,
    stage_context,
)

app = typer.Typer(
    help="List, inspect, validate and build scenario files.",
    no_args_is_help=True,
    rich_markup_mode=None,
    cls=CommandList,
)


def _scenario_row(file: Path) -> tuple[str, str, str]:
    from pipeline.io.scenario import load_scenario

    sc = load_scenario(file)
    return sc.name, sc.figure, sc.description


def _sweep_row(file: Path, directory: Path) -> tuple[str, str, str]:
    from pipeline.io.sweep_file import load_sweep

    sw = load_sweep(file, directory)
    return sw.name, f"{len(sw.points):>3} points", sw.description


@app.command("list")
@handle_errors
def list_cmd(ctx: typer.Context) -> None:
    """List the scenarios and the sweeps. Reads scenarios/*.toml and scenarios/sweeps/*.toml;
    writes nothing."""
    from pipeline.io.scenario import list_scenarios
    from pipeline.io.sweep_file import list_sweeps

    directory = settings(ctx).scenarios
    files = list_scenarios(directory)
    if not files:
        raise InputError(str(directory), "<dir>", "no scenario files (*.toml) found")
    echo_listing(files, _scenario_row, 8)
    sweeps = list_sweeps(directory)
    if sweeps:
        typer.echo("\nsweeps (beamtrack sweep NAME):")
        echo_listing(sweeps, lambda f: _sweep_row(f, directory), 8)


@app.command("show")
@handle_errors
def show(
    ctx: typer.Context,
    name: Annotated[str, typer.Argument(help="Scenario name (scenarios/NAME.toml) or file.")],
) -> None:
    """Print the resolved scenario as JSON, defaults filled in. Reads the file; writes nothing."""
    from pipeline.io.scenario import load_scenario

    typer.echo(json.dumps(load_scenario(scenario_path(ctx, name)).to_dict(), indent=2))


@app.command("validate")
@handle_errors
def validate(
    files: Annotated[list[Path], typer.Argument(help="Scenario files to check.")],
) -> None:
    """Check scenario files completely. Reads the files; writes nothing; exit 2 if any is bad."""
    from pipeline.io.scenario import load_scenario

    bad = 0
    for f in files:
        try:
            load_scenario(f)
            typer.echo(f"ok: {f}")
        except InputError as exc:
            typer.echo(f"error: {exc}", err=True)
            bad += 1
    if bad:
        raise typer.Exit(2)


@app.command("build")
@handle_errors
def build(
    ctx: typer.Context,
    name: ScenarioArg,
    force: Annotated[
        bool, typer.Option("--force", help="Rebuild even if the artifact exists.")
    ] = False,
) -> None:
    """Validate a scenario and sample x_d. Reads the file; writes results/build/NAME/KEY/
    (scenario.json, desired.csv)."""
    res = run_command(ctx, stage_context(ctx, force), "build", scenario_path(ctx, name))
    typer.echo(str(res[-1].path))
