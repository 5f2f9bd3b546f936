"""The estimators a dataset file may run, by their ``[[estimators]] kind``: the filters of the
estimator registry (:mod:`pipeline.estimation.registry`) by their names, and the estimators
replay has of its own, one line each of :data:`REPLAY_ONLY`.

A registry filter is replayed by the formulas of its own
:class:`~pipeline.estimation.filter_definition.FilterDefinition` (:func:`definition_of`), on the
one recorded run (:class:`~pipeline.estimation.filter_definition.SingleRun`), with the
dataset's own noise model (:func:`pipeline.replay.estimator.run_estimator`). A dataset file may
name every filter of the registry that has a definition and does not re-plan (the re-planning
filters need a planner), read from the registry when the file is read: a filter added in one
module and one registry line is replayed as it is simulated. ``beam-updates-untuned`` differs
from ``beam-updates`` only by the e-puck noise, which a dataset file replaces by its own.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..estimation import registry
from ..estimation.filter_definition import FilterDefinition


@dataclass(frozen=True)
class ReplayOnly:
    """An estimator replay runs by a loop of its own.

    Attributes
    ----------
    name
        Its kind in dataset files.
    runner
        ``"module:function"``: ``function(cfg, inputs) → EstimatorRun`` (imported when first
        run: the loop's module imports the replay's).
    summary
        What it is, for the dataset files' field documentation.
    detections
        Whether it uses the detections.
    alarms
        Whether it raises divergence alarms (that a recovery search could answer).
    unknown_start
        Whether it always starts from an unknown pose.
    """

    name: str
    runner: str
    summary: str
    detections: bool = True
    alarms: bool = False
    unknown_start: bool = False

    def load(self) -> Callable[..., Any]:
        """The runner function."""
        module, function = self.runner.split(":")
        fn: Callable[..., Any] = getattr(importlib.import_module(module), function)
        return fn


#: The kind of the dataset authors' Markov localization.
MARKOV_GRID = "markov-grid"

#: Replay's own estimators by kind.
REPLAY_ONLY: dict[str, ReplayOnly] = {
    e.name: e
    for e in (
        ReplayOnly(
            MARKOV_GRID,
            "pipeline.replay.markov_replay:run_markov_grid",
            "the dataset authors' Markov localization",
            unknown_start=True,
        ),
    )
}


def replayed_filters() -> tuple[str, ...]:
    """The registry's filters a dataset file may name, in registry order, as the registry is
    now: those with a :class:`~pipeline.estimation.filter_definition.FilterDefinition` that do
    not re-plan (see the module docstring)."""
    return tuple(
        e.name
        for e in registry.ENTRIES
        if not e.batched.replans
        and isinstance(getattr(e.batched, "definition", None), FilterDefinition)
    )


def estimator_kinds() -> tuple[str, ...]:
    """Every kind a dataset file may name: the replayed filters, then replay's own."""
    return (*replayed_filters(), *REPLAY_ONLY)


def definition_of(kind: str) -> FilterDefinition:
    """The definition of the registry filter ``kind``, whose formulas replay runs on the
    recorded run (:class:`~pipeline.estimation.filter_definition.SingleRun`).

    Raises
    ------
    ValueError
        When ``kind`` is not a filter of the registry with a definition.
    """
    definition = getattr(registry.estimator(kind).batched, "definition", None)
    if not isinstance(definition, FilterDefinition):
        raise ValueError(f"estimator {kind!r} has no filter definition to replay")
    return definition


def state_size(kind: str) -> int:
    """The state size of the replayed filter ``kind`` (3: the pose; 6: with the ratios)."""
    return len(registry.estimator(kind).batched.state_names)


def uses_detections(kind: str) -> bool:
    """Whether the estimator ``kind`` uses the detections (False: dead reckoning)."""
    own = REPLAY_ONLY.get(kind)
    return own.detections if own is not None else registry.estimator(kind).batched.uses_detections


def has_alarms(kind: str) -> bool:
    """Whether the estimator ``kind`` raises divergence alarms (a filter that updates does)."""
    own = REPLAY_ONLY.get(kind)
    return own.alarms if own is not None else uses_detections(kind)


def always_unknown(kind: str) -> bool:
    """Whether the estimator ``kind`` always starts from an unknown pose (replay's own that do;
    a filter starts unknown when its dataset entry says ``unknown_start``)."""
    own = REPLAY_ONLY.get(kind)
    return own is not None and own.unknown_start


def runner(kind: str) -> Callable[..., Any] | None:
    """The loop of replay's own estimator ``kind`` (None for a registry filter, which
    :func:`pipeline.replay.estimator.run_estimator` runs)."""
    own = REPLAY_ONLY.get(kind)
    return own.load() if own is not None else None
