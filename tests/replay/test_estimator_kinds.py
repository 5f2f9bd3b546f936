"""The estimators a dataset file may name come from the estimator registry, and replay's own
from its one-line table."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.errors import InputError
from pipeline.estimation import registry
from pipeline.io.dataset_file import load_dataset
from pipeline.replay import estimator_kinds as kinds
from pipeline.replay.estimator import run_estimator
from pipeline.replay.estimator_spec import ESTIMATOR_KINDS, EstimatorConfig
from pipeline.replay.markov_replay import run_markov_grid

from ..estimation.toy_filter import ToyEKF, registered
from .conftest import DATASETS, dataset_text


def test_the_kinds_are_the_registrys_defined_filters_and_replays_own() -> None:
    """Every filter of the registry with a definition that does not re-plan, then the grid."""
    assert ESTIMATOR_KINDS == kinds.estimator_kinds()
    assert ESTIMATOR_KINDS == (
        "odometry-only",
        "beam-updates",
        "beam-updates-untuned",
        "self-calibrating",
        "markov-grid",
    )
    assert not any(registry.estimator(k).batched.replans for k in kinds.replayed_filters())
    for kind in kinds.replayed_filters():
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


def test_a_filter_added_to_the_registry_can_be_named_in_a_dataset_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The toy filter (one module, one registry line) is a dataset kind once registered, read
    from the registry when the file is read; before, the file is one line naming the field."""
    text = dataset_text(DATASETS / "random_1.toml") + (
        f'\n[[estimators]]\nname = "toy"\nkind = "{ToyEKF.name}"\n'
    )
    path = tmp_path / "random_1.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=r"estimators\[\d+\]\.kind"):
        load_dataset(path)
    with registered(monkeypatch):
        ds = load_dataset(path)
    toy = next(e for e in ds.estimators if e.name == "toy")
    assert toy.kind == ToyEKF.name and kinds.definition_of(toy.kind) is ToyEKF.definition
