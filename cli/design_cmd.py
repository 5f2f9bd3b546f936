"""``beamtrack design SCENARIO --markings K``: where to put K floor markings (beyond the paper)."""

from __future__ import annotations

import math
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from .common import (
    DEFAULT_WORKERS,
    handle_errors,
    progress_bars,
    run_command,
    settings,
    stage_context,
)
from .sweep_cmd import Executor

#: A design runs its K values in this process unless told otherwise.
SERIAL = Executor("serial")


class Kind(StrEnum):
    """The marking kinds a design may use."""

    line = "line"
    segment = "segment"


def parse_markings(text: str) -> tuple[int, ...]:
    """``"3"``, ``"1-6"`` or ``"1,2,4"`` as the K values (one-line error otherwise)."""
    from pipeline.errors import InputError

    out: list[int] = []
    try:
        for part in text.split(","):
            lo, _, hi = part.partition("-")
            a, b = int(lo), int(hi) if hi else int(lo)
            out += list(range(a, b + 1))
    except ValueError:
        raise InputError(
            "command line", "--markings", f"expected K, K1-K2 or a list, got {text!r}"
        ) from None
    if not out or min(out) < 1:
        raise InputError("command line", "--markings", "must be at least 1")
    return tuple(dict.fromkeys(out))


def parse_box(text: str, option: str) -> tuple[float, float, float, float]:
    """``"x_min,x_max,y_min,y_max"`` (m) as four numbers."""
    from pipeline.errors import InputError

    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != 4 or not all(math.isfinite(x) for x in v):
        raise InputError("command line", option, f"expected x_min,x_max,y_min,y_max; got {text!r}")
    return (v[0], v[1], v[2], v[3])


@handle_errors
def design(
    ctx: typer.Context,
    scenario: Annotated[
        str, typer.Argument(help="Scenario name or file, or a design file (designs/NAME).")
    ],
    markings: Annotated[
        str | None,
        typer.Option("--markings", "-k", help="K, a range K1-K2 or a list (default: the file's)."),
    ] = None,
    kind: Annotated[
        Kind | None, typer.Option("--kind", help="Markings as lines or segments.")
    ] = None,
    filter_name: Annotated[
        str | None,
        typer.Option(
            "--filter",
            help="Filter(s) to design for, comma-separated; default: each validated filter.",
        ),
    ] = None,
    floor: Annotated[
        str | None,
        typer.Option(
            "--floor", help="x_min,x_max,y_min,y_max (m); default: the path's box + 0.1 m."
        ),
    ] = None,
    max_length: Annotated[
        float | None, typer.Option("--max-length", help="Longest segment (m).")
    ] = None,
    keep_out: Annotated[
        list[str] | None,
        typer.Option("--keep-out", help="x_min,x_max,y_min,y_max of a box no marking enters."),
    ] = None,
    min_angle: Annotated[
        float | None, typer.Option("--min-angle", help="Degrees between any two markings.")
    ] = None,
    directions: Annotated[
        str | None, typer.Option("--directions", help="Allowed directions, degrees: 0,90.")
    ] = None,
    restarts: Annotated[int | None, typer.Option("--restarts", help="CMA-ES runs.")] = None,
    generations: Annotated[
        int | None, typer.Option("--generations", help="Generations per run.")
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Root seed of the search.")] = None,
    objective: Annotated[
        str | None,
        typer.Option(
            "--objective",
            help="linear (the linearized score), sampled (then the Monte Carlo RMS on design "
            "robots) or auto (sampled for a pose-only filter; the default).",
        ),
    ] = None,
    design_robots: Annotated[
        int | None,
        typer.Option("--design-robots", help="Design robots of the sampled objective."),
    ] = None,
    validate_seeds: Annotated[
        int | None, typer.Option("--validate-seeds", help="Robots of the validation.")
    ] = None,
    random_layouts: Annotated[
        int | None, typer.Option("--random-layouts", help="Random layouts validated beside it.")
    ] = None,
    executor: Annotated[
        Executor,
        typer.Option("--executor", help="Where the K values run.", case_sensitive=False),
    ] = SERIAL,
    workers: Annotated[int, typer.Option("--workers", min=1, help="Worker processes.")] = (
        DEFAULT_WORKERS
    ),
    force: Annotated[bool, typer.Option("--force", help="Recompute the design.")] = False,
) -> None:
    """Design where to put the markings for a scenario's planned path.

    For each filter designed for (default: the tuned pose-only beam-updates and the
    self-calibrating filter), minimizes that filter's expected RMS position error along the
    path (without sampling: the self-calibrating filter's covariance, the pose-only filter's
    error covariance under the robots' ratio errors) with CMA-ES, and validates every designed
    layout with every filter by Monte Carlo against the scenario's layout and random ones on
    robots drawn from the prior. With --objective sampled (by default for the pose-only
    filter) a second search, from the linear one's best layout, minimizes the filter's Monte
    Carlo RMS on --design-robots robots of their own (never the validation's).
    Writes results/design/NAME/KEY/ (layout-FILTER.toml to paste into a scenario, tables,
    figures);
    with several K also results/design-sweep/NAME/KEY/ (the K needed for each goal)."""
    import dataclasses

    from pipeline.design.layouts import Box
    from pipeline.design.request import DesignRequest
    from pipeline.io.design_file import check_request, find_design, load_design
    from pipeline.io.scenario import find_scenario
    from pipeline.sweeps.executors import ExecutorSpec

    cfg = settings(ctx)
    path = Path(scenario)
    is_design = scenario.startswith("designs/") or (
        path.is_file() and path.parent.name == "designs"
    )
    if is_design:
        loaded = load_design(find_design(scenario, cfg.scenarios))
        scenario_file = find_scenario(loaded.scenario, cfg.scenarios)
        req = loaded.request
    else:
        scenario_file = find_scenario(scenario, cfg.scenarios)
        if markings is None:
            from pipeline.errors import InputError

            raise InputError("command line", "--markings", "missing: how many markings to design")
        req = DesignRequest(markings=parse_markings(markings))
    changes: dict[str, object] = {}
    if markings is not None:
        changes["markings"] = parse_markings(markings)
    if kind is not None:
        changes["kind"] = kind.value
    if filter_name is not None:
        changes["filters"] = tuple(dict.fromkeys(f.strip() for f in filter_name.split(",")))
    if floor is not None:
        changes["floor"] = Box(*parse_box(floor, "--floor"))
    if max_length is not None:
        changes["max_length"] = max_length
    if keep_out:
        changes["keep_out"] = tuple(Box(*parse_box(b, "--keep-out")) for b in keep_out)
    if min_angle is not None:
        changes["min_angle_deg"] = min_angle
    if directions is not None:
        changes["directions_deg"] = tuple(float(d) for d in directions.split(","))
    search = {
        "restarts": restarts,
        "generations": generations,
        "seed": seed,
        "objective": objective,
        "robots": design_robots,
    }
    search = {k: v for k, v in search.items() if v is not None}
    if search:
        changes["search"] = dataclasses.replace(req.search, **search)  # type: ignore[arg-type]
    val = {"seeds": validate_seeds, "random_layouts": random_layouts}
    val = {k: v for k, v in val.items() if v is not None}
    if val:
        changes["validation"] = dataclasses.replace(req.validation, **val)  # type: ignore[arg-type]
    req = dataclasses.replace(req, **changes)  # type: ignore[arg-type]
    check_request(req)
    spec = (
        None if executor.value == "serial" else ExecutorSpec(kind=executor.value, workers=workers)
    )
    with progress_bars(stage_context(ctx, force)) as sctx:
        made = run_command(
            ctx, sctx, "design", executor=spec, scenario_file=str(scenario_file), request=req
        )
    for res in made:  # one design per K, then the design-sweep over them
        typer.echo(str(res.path))


def register(app: typer.Typer) -> None:
    """Add the ``design`` command to ``app``."""
    app.command("design")(design)
