"""Run a scenario through the stages up to a given one, reusing stored artifacts.

The stages and what each reads are declared (:mod:`pipeline.stages.graph`); running a stage
runs the stages it reads first.
"""

from __future__ import annotations

from pathlib import Path

from ..io.scenario import load_scenario
from . import build, optimize, simulate
from .context import StageContext, StageResult
from .graph import ChainOptions, StageStep, StepCall, walk

#: The scenario stages by name (each declares the stages it reads).
STAGES: dict[str, StageStep] = {s.name: s for s in (build.STEP, optimize.STEP, simulate.STEP)}


def run_through(
    ctx: StageContext,
    path: Path,
    upto: str,
    *,
    seeds: int | None = None,
    seed: int | None = None,
) -> list[StageResult]:
    """Load ``path`` and run the stage ``upto`` after the stages it reads (build, then
    optimize, then simulate); the results in the order the stages ran.

    Earlier stages whose artifacts exist are skipped; ``ctx.force`` only applies to ``upto``.
    ``seeds`` and ``seed`` are the simulate stage's (None: the scenario's).
    """
    steps = walk(STAGES, upto)
    scenario = load_scenario(path)
    options = ChainOptions(str(path), seeds, seed)
    sub = StageContext(ctx.store, force=False, echo=ctx.echo)
    results: dict[str, StageResult] = {}
    for step in steps:
        call = StepCall(ctx if step.name == upto else sub, scenario, dict(results), options)
        results[step.name] = step.run(call)
    return list(results.values())
