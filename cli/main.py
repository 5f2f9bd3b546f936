"""Entry point: ``beamtrack [--results DIR] [--scenarios DIR] [--threads N] [--debug] COMMAND``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from . import artifacts_cmd, design_cmd, replay_cmd, scenario_cmd, stage_cmd, sweep_cmd
from .common import CommandList, Settings

app = typer.Typer(
    name="beamtrack",
    help=(
        "Reproduce, check and extend 'Trajectory Tracking among Landmarks and Binary "
        "Sensor-Beams' (Tovar & Murphey). Stages: scenario build → optimize → simulate → "
        "report; each writes a versioned artifact under the results directory."
    ),
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    # click's plain help and error format: rich's would cost more start-up than the command
    rich_markup_mode=None,
    cls=CommandList,
)


@app.callback()
def root(
    ctx: typer.Context,
    results: Annotated[
        Path,
        typer.Option(
            "--results",
            envvar="BEAMTRACK_RESULTS",
            help="Results directory: artifacts are read from and written to it.",
        ),
    ] = Path("results"),
    scenarios: Annotated[
        Path,
        typer.Option(
            "--scenarios",
            envvar="BEAMTRACK_SCENARIOS",
            help="Directory of scenario files, for NAME arguments.",
        ),
    ] = Path("scenarios"),
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks of failures.")] = False,
    threads: Annotated[
        int | None,
        typer.Option(
            "--threads",
            min=1,
            help="Threads of each Monte Carlo run, in this process and the worker processes it "
            "starts (default: the BEAMTRACK_THREADS environment variable, else every core, one "
            "per worker process of a sweep). The results do not depend on it.",
        ),
    ] = None,
) -> None:
    """Global options."""
    if threads is not None:
        from pipeline.sim.threads import THREADS_ENV

        # the engine reads it (pipeline.sim.threads.threads), and worker processes inherit it
        os.environ[THREADS_ENV] = str(threads)
    ctx.obj = Settings(results=results, scenarios=scenarios, debug=debug)


app.add_typer(scenario_cmd.app, name="scenario")
app.add_typer(artifacts_cmd.app, name="artifacts")
stage_cmd.register(app)
sweep_cmd.register(app)
replay_cmd.register(app)
design_cmd.register(app)


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
