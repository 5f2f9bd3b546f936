"""The estimators of the e-puck experiments by name: the conditions scenarios and sweeps pick.

Each entry pairs a batched estimator (:class:`~pipeline.estimation.batched.BatchEstimator`)
with its single-run form (:class:`~pipeline.estimation.batched.SingleEstimator`, the independent
cross-check); the condition's name is the batched class's ``name``. To add an estimator, write
one module with its :class:`~pipeline.estimation.filter_definition.FilterDefinition`, a
:class:`~pipeline.estimation.filter_definition.DefinedFilter` naming it (the batched form, and
through it the compiled kernel: :mod:`pipeline.estimation.kernels`) and the single-run form, and
add one line to :data:`ENTRIES`: the scenario parser, the engines, the Monte Carlo driver, the
sweeps, the tables, the dataset files (:mod:`pipeline.replay.estimator_kinds`) and the
implementation-agreement test pick it up from here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .batched import Array, BatchEstimator, EstimatorModel, SingleEstimator
from .pose_filters import (
    BeamEKF,
    DeadReckoning,
    FilterpyPoseFilter,
    UntunedBeamEKF,
    filterpy_untuned,
)
from .replanning_estimators import (
    ReoptimizedCalibratingEKF,
    ReplanningBeamEKF,
    ReplanningCalibratingEKF,
    ReplanningCalibratingNominalEKF,
    ReplanningCalibratingTrueEKF,
    ReplanningTrueBeamEKF,
)
from .self_calibrating import FilterpySelfCalibrating, SelfCalibratingEKF

#: Why the re-planning estimators have no compiled form: the re-plan (a switching-time
#: optimization at each crossing) runs in Python between the filter's steps.
REPLANS_IN_PYTHON = "re-plans its schedule in Python at crossings"


@dataclass(frozen=True)
class Entry:
    """A registered estimator: the batched class and its single-run form.

    Attributes
    ----------
    batched, filterpy
        The batched class (many seeds, numpy) and its single-run form (filterpy).
    numpy_only
        Why the estimator has no compiled kernel, when it is meant to run on the numpy
        implementation only ("" when it has a kernel, or should have one: an estimator with
        neither a kernel nor a reason warns when the engine falls back to numpy). A reason
        also keeps a definition the batched class names from being compiled.
    """

    batched: type[BatchEstimator]
    filterpy: Callable[[EstimatorModel, Array, Array], SingleEstimator]
    numpy_only: str = ""

    @property
    def name(self) -> str:
        """The condition's name."""
        return self.batched.name


ENTRIES: tuple[Entry, ...] = (
    Entry(DeadReckoning, FilterpyPoseFilter),
    Entry(BeamEKF, FilterpyPoseFilter),
    Entry(UntunedBeamEKF, filterpy_untuned),
    Entry(SelfCalibratingEKF, FilterpySelfCalibrating),
    Entry(ReplanningBeamEKF, FilterpyPoseFilter, REPLANS_IN_PYTHON),
    Entry(ReplanningCalibratingEKF, FilterpySelfCalibrating, REPLANS_IN_PYTHON),
    Entry(ReplanningTrueBeamEKF, FilterpyPoseFilter, REPLANS_IN_PYTHON),
    Entry(ReplanningCalibratingNominalEKF, FilterpySelfCalibrating, REPLANS_IN_PYTHON),
    Entry(ReplanningCalibratingTrueEKF, FilterpySelfCalibrating, REPLANS_IN_PYTHON),
    Entry(ReoptimizedCalibratingEKF, FilterpySelfCalibrating, REPLANS_IN_PYTHON),
)

#: Name → entry, in the order tables list the conditions.
ESTIMATORS: dict[str, Entry] = {e.name: e for e in ENTRIES}

#: The conditions a scenario runs unless its ``[estimator] conditions`` says otherwise: every
#: estimator but re-planning (a re-plan per update costs milliseconds; scenarios ask for it)
#: and the extras a scenario names (``BatchEstimator.by_default`` false: the untuned filter).
DEFAULT_CONDITIONS: tuple[str, ...] = tuple(
    e.name for e in ENTRIES if not e.batched.replans and e.batched.by_default
)


def estimator(name: str) -> Entry:
    """The entry of ``name``.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    """
    try:
        return ESTIMATORS[name]
    except KeyError:
        raise ValueError(f"unknown condition {name!r} (known: {', '.join(ESTIMATORS)})") from None


def ordered(names: Sequence[str]) -> list[str]:
    """``names`` in registry order (unknown names last, as given)."""
    rank = {n: i for i, n in enumerate(ESTIMATORS)}
    return sorted(dict.fromkeys(names), key=lambda n: (rank.get(n, len(rank)), 0))
