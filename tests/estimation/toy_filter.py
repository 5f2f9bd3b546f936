"""A filter added the way a new one is: this module (its definition, its batched class naming
it, its single-run cross-check) and one line of the registry (the tests add it with
:func:`registered`).

``toy-extra-noise``: the pose EKF of ``beam-updates`` with a constant extra heading variance
:data:`EXTRA_HEADING_VARIANCE` (rad²) added at every prediction, whatever the motion.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, ClassVar

import pytest

from pipeline.estimation import registry
from pipeline.estimation.batched import POSE_NAMES, Array, EstimatorModel
from pipeline.estimation.filter_definition import DefinedFilter, FilterDefinition, KernelArrays
from pipeline.estimation.kernel_formulas import T, formula
from pipeline.estimation.pose_filters import FilterpyPoseFilter, pose_predict, pose_settle

#: The extra heading variance per prediction (rad²).
EXTRA_HEADING_VARIANCE = 4e-8


@formula
def toy_predict(arrays: KernelArrays, dl: T, dr: T) -> None:
    """The pose EKF's prediction, then ``P_θθ += EXTRA_HEADING_VARIANCE``."""
    pose_predict(arrays, dl, dr)
    P = arrays.P
    P[2, 2] = P[2, 2] + EXTRA_HEADING_VARIANCE


TOY = FilterDefinition("toy-extra-noise", POSE_NAMES, toy_predict, pose_settle)


class ToyEKF(DefinedFilter):
    """The batched form: the definition's formulas on every seed."""

    name: ClassVar[str] = "toy-extra-noise"
    by_default: ClassVar[bool] = False
    definition = TOY


class FilterpyToy(FilterpyPoseFilter):
    """The single-run cross-check on filterpy: its pose EKF, the extra variance added after."""

    def __init__(self, model: EstimatorModel, pose: Array, pose_covariance: Array) -> None:
        super().__init__(model, pose, pose_covariance)

    def predict(self, dl: float, dr: float) -> None:
        super().predict(dl, dr)
        self.ekf.ekf.P[2, 2] += EXTRA_HEADING_VARIANCE


#: The registry line.
ENTRY = registry.Entry(ToyEKF, FilterpyToy)


@contextmanager
def registered(monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    """The registry with :data:`ENTRY` added (removed again by ``monkeypatch``)."""
    monkeypatch.setattr(registry, "ENTRIES", (*registry.ENTRIES, ENTRY))
    monkeypatch.setitem(registry.ESTIMATORS, ENTRY.name, ENTRY)
    yield ENTRY
