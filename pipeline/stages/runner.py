"""Run a scenario through the stages up to a given one, reusing stored artifacts."""

from __future__ import annotations

from pathlib import Path

from ..io.scenario import load_scenario
from .build import run_build
from .context import StageContext, StageResult
from .optimize import run_optimize
from .simulate import run_simulate

ORDER = ("build", "optimize", "simulate")


def run_through(
    ctx: StageContext,
    path: Path,
    upto: str,
    seeds: int | None = None,
    seed: int | None = None,
) -> list[StageResult]:
    """Load ``path`` and run build, then optimize, then simulate, stopping after ``upto``.

    Earlier stages whose artifacts exist are skipped; ``ctx.force`` only applies to ``upto``.
    """
    if upto not in ORDER:
        raise ValueError(f"unknown stage {upto!r}")
    scenario = load_scenario(path)
    stop = ORDER.index(upto)
    sub = StageContext(ctx.store, force=False, echo=ctx.echo)
    results: list[StageResult] = []
    b = run_build(ctx if stop == 0 else sub, scenario)
    results.append(b)
    if stop >= 1:
        o = run_optimize(ctx if stop == 1 else sub, scenario, b.key, str(path))
        results.append(o)
        if stop >= 2:
            s = run_simulate(ctx, scenario, b.key, o.key, seeds, seed)
            results.append(s)
    return results
