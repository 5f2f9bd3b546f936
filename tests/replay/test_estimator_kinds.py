"""The estimators a dataset file may name come from the estimator registry, and replay's own
from its one-line table."""

from __future__ import annotations

import pytest

from pipeline.estimation import registry
from pipeline.replay import estimator_kinds as kinds
from pipeline.replay.estimator import run_estimator
from pipeline.replay.estimator_spec import ESTIMATOR_KINDS, EstimatorConfig
from pipeline.replay.markov_replay import run_markov_grid


def test_the_kinds_are_the_registrys_default_conditions_and_replays_own() -> None:
    assert ESTIMATOR_KINDS == (*registry.DEFAULT_CONDITIONS, "markov-grid")
    assert ESTIMATOR_KINDS == ("odometry-only", "beam-updates", "self-calibrating", "markov-grid")
    for kind in registry.DEFAULT_CONDITIONS:
        cls = registry.estimator(kind).batched
        assert kinds.state_size(kind) == len(cls.state_names)
        assert kinds.uses_detections(kind) == kinds.has_alarms(kind) == cls.uses_detections
        assert kinds.runner(kind) is None and not kinds.always_unknown(kind)
    assert (kinds.state_size("odometry-only"), kinds.state_size("self-calibrating")) == (3, 6)
    grid = kinds.MARKOV_GRID
    assert kinds.runner(grid) is run_markov_grid
    assert kinds.uses_detections(grid) and not kinds.has_alarms(grid)
    assert kinds.always_unknown(grid)


def test_replays_own_estimators_are_not_run_as_filters() -> None:
    with pytest.raises(ValueError, match=r"markov-grid estimator runs in pipeline\.replay"):
        run_estimator(EstimatorConfig("grid", "markov-grid"), None)  # type: ignore[arg-type]
