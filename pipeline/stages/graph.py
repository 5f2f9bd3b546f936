"""The scenario stages as a small declared graph: each stage names the stages it reads.

``build`` reads nothing, ``optimize`` reads ``build``, ``simulate`` reads ``build`` and
``optimize`` (each stage module declares its :class:`StageStep` as ``STEP``; the runner's
:data:`pipeline.stages.runner.STAGES` lists them). The report is not a node: it reads the
store, the newest artifacts of every scenario, sweep, replay and the sec. III checks.

Adding a stage is a module with its ``STAGE`` name, the function that runs it, a reader of each
file it writes and a ``STEP``, plus one line in ``STAGES``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from ..specs import Scenario
from .context import StageContext, StageResult


@dataclass(frozen=True)
class ChainOptions:
    """Options of one walk through the stages.

    Attributes
    ----------
    source
        The scenario file (for messages).
    seeds, seed
        Seeded runs and root seed of the simulate stage (None: the scenario's).
    """

    source: str
    seeds: int | None = None
    seed: int | None = None


@dataclass(frozen=True)
class StepCall:
    """What a stage is run with: the context (``force`` applies to the stage asked for only),
    the scenario, the results of the stages it reads (by name) and the walk's options."""

    ctx: StageContext
    scenario: Scenario
    upstream: Mapping[str, StageResult]
    options: ChainOptions


#: Runs one stage of a scenario.
StepFunction = Callable[[StepCall], StageResult]


@dataclass(frozen=True)
class StageStep:
    """One node of the graph: a stage, the stages whose artifacts it reads, how to run it."""

    name: str
    inputs: tuple[str, ...]
    run: StepFunction


def walk(steps: Mapping[str, StageStep], upto: str) -> list[StageStep]:
    """The steps to run for ``upto``: it and every stage it reads, directly or not, each once,
    every stage after the stages it reads (in the order of ``steps`` where that leaves a
    choice).

    Raises
    ------
    ValueError
        When ``upto`` is not a stage of ``steps``, or stages read each other in a cycle.
    """
    if upto not in steps:
        raise ValueError(f"unknown stage {upto!r}")
    needed: set[str] = set()
    pending = [upto]
    while pending:
        name = pending.pop()
        if name not in needed:
            needed.add(name)
            pending += steps[name].inputs
    order: list[StageStep] = []
    placed: set[str] = set()
    while len(order) < len(needed):
        ready = [
            s
            for name, s in steps.items()
            if name in needed and name not in placed and placed.issuperset(s.inputs)
        ]
        if not ready:
            raise ValueError(f"the stages {sorted(needed - placed)} read each other")
        order.append(ready[0])
        placed.add(ready[0].name)
    return order
