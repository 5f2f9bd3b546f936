"""``beamtrack artifacts list | verify``."""

from __future__ import annotations

import typer

from .common import CommandList, handle_errors, settings

app = typer.Typer(
    help="Inspect and verify stored artifacts.",
    no_args_is_help=True,
    rich_markup_mode=None,
    cls=CommandList,
)


@app.command("list")
@handle_errors
def list_cmd(ctx: typer.Context) -> None:
    """List every artifact. Reads the results directory; writes nothing."""
    from pipeline.artifacts import ArtifactStore

    store = ArtifactStore(settings(ctx).results)
    arts = store.iter_artifacts()
    if not arts:
        typer.echo(f"no artifacts in {store.root}")
        return
    for a in arts:
        latest = store.latest(a.stage, a.scenario) == a.key
        state = "complete" if a.complete else "INCOMPLETE"
        finished = (a.manifest or {}).get("finished", "-")
        mark = " (latest)" if latest else ""
        typer.echo(f"{a.stage:<9} {a.scenario:<16} {a.key[:16]}  {state:<10} {finished}{mark}")


@app.command("verify")
@handle_errors
def verify(ctx: typer.Context) -> None:
    """Re-hash every artifact file against its manifest. Reads the results directory; writes
    nothing; exit 1 on any mismatch."""
    from pipeline.artifacts import ArtifactStore

    store = ArtifactStore(settings(ctx).results)
    problems = store.verify()
    n = len(store.iter_artifacts())
    for p in problems:
        typer.echo(f"mismatch: {p}", err=True)
    if problems:
        typer.echo(f"{len(problems)} problem(s) in {n} artifact(s)", err=True)
        raise typer.Exit(1)
    typer.echo(f"ok: {n} artifact(s) verified")
