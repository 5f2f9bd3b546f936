"""``beamtrack scenario list | show | validate | build``."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from pipeline.errors import InputError
from pipeline.io.scenario import find_scenario, list_scenarios, load_scenario
from pipeline.stages import run_through
from pipeline.sweeps.spec import load_sweep

from .common import handle_errors, settings, stage_context

app = typer.Typer(help="List, inspect, validate and build scenario files.", no_args_is_help=True)


@app.command("list")
@handle_errors
def list_cmd(ctx: typer.Context) -> None:
    """List the scenarios and the sweeps. Reads scenarios/*.toml and scenarios/sweeps/*.toml;
    writes nothing."""
    directory = settings(ctx).scenarios
    files = list_scenarios(directory)
    if not files:
        raise InputError(str(directory), "<dir>", "no scenario files (*.toml) found")
    width = max(len(f.stem) for f in files)
    for f in files:
        try:
            sc = load_scenario(f)
            typer.echo(f"{sc.name:<{width}}  {sc.figure:<8}  {sc.description}")
        except InputError as exc:
            typer.echo(f"{f.stem:<{width}}  INVALID   {exc}")
    sweeps = sorted((directory / "sweeps").glob("*.toml"))
    if sweeps:
        typer.echo("\nsweeps (beamtrack sweep NAME):")
        width = max(len(f.stem) for f in sweeps)
        for f in sweeps:
            try:
                sw = load_sweep(f, directory)
                typer.echo(f"{sw.name:<{width}}  {len(sw.points):>3} points  {sw.description}")
            except InputError as exc:
                typer.echo(f"{f.stem:<{width}}  INVALID   {exc}")


@app.command("show")
@handle_errors
def show(
    ctx: typer.Context,
    name: str = typer.Argument(..., help="Scenario name (scenarios/NAME.toml) or file."),
) -> None:
    """Print the resolved scenario as JSON, defaults filled in. Reads the file; writes nothing."""
    path = find_scenario(name, settings(ctx).scenarios)
    typer.echo(json.dumps(load_scenario(path).to_dict(), indent=2))


@app.command("validate")
@handle_errors
def validate(
    files: list[Path] = typer.Argument(..., help="Scenario files to check."),
) -> None:
    """Check scenario files completely. Reads the files; writes nothing; exit 2 if any is bad."""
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
    name: str = typer.Argument(..., help="Scenario name or file."),
    force: bool = typer.Option(False, "--force", help="Rebuild even if the artifact exists."),
) -> None:
    """Validate a scenario and sample x_d. Reads the file; writes results/build/NAME/KEY/
    (scenario.json, desired.csv)."""
    path = find_scenario(name, settings(ctx).scenarios)
    res = run_through(stage_context(ctx, force), path, "build")[-1]
    typer.echo(str(res.path))
