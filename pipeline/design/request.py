"""A design request: what to design, with which constraints, search and validation (the
parameters of the ``design`` stage, from the command line or a design file)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from ..errors import InputError
from ..estimation.registry import estimator
from .layouts import Box
from .plan import VALIDATION_CONDITIONS, ValidationOptions
from .search import SearchOptions


@dataclass(frozen=True)
class DesignRequest:
    """What to design, for one or several K.

    Attributes
    ----------
    markings
        The numbers of markings K to design (one artifact each).
    kind
        ``line`` or ``segment``.
    filters
        The filters a layout is designed for (registry names that use detections): one search
        per filter, each minimizing that filter's objective (its expected covariance, or for a
        pose-only filter its error's: :func:`~pipeline.design.plan.layout_objective`); every
        designed layout is validated with every filter
        (:class:`~pipeline.design.plan.ValidationOptions`).
    floor
        The floor's bounds (m; None: the planned path's and landmarks' bounding box with
        :data:`FLOOR_MARGIN`).
    max_length, keep_out, min_angle_deg, directions_deg
        The constraints (:class:`~pipeline.design.layouts.LayoutSpace`; angles in degrees).
    goals_m
        Position RMS goals (m) for which the sweep states the K needed.
    search, validation
        The search's and the validation's options.
    """

    markings: tuple[int, ...]
    kind: str = "line"
    filters: tuple[str, ...] = VALIDATION_CONDITIONS
    floor: Box | None = None
    max_length: float = math.inf
    keep_out: tuple[Box, ...] = ()
    min_angle_deg: float = 0.0
    directions_deg: tuple[float, ...] = ()
    goals_m: tuple[float, ...] = (0.02, 0.05)
    search: SearchOptions = dataclasses.field(default_factory=SearchOptions)
    validation: ValidationOptions = dataclasses.field(default_factory=ValidationOptions)

    def __post_init__(self) -> None:
        if not self.markings or min(self.markings) < 1:
            raise InputError("command line", "--markings", "must be at least 1")
        if not self.filters:
            raise InputError("command line", "--filter", "names no filter")
        for name in self.filters:
            if not _condition(name):
                raise InputError("command line", "--filter", f"{name!r} does not use detections")

    def one(self, k: int) -> DesignRequest:
        """This request for K = ``k`` alone."""
        return dataclasses.replace(self, markings=(k,))

    def params(self) -> dict[str, Any]:
        """The stage's parameters (the artifact key's)."""
        return {
            "markings": list(self.markings),
            "kind": self.kind,
            "filters": list(self.filters),
            "floor": None if self.floor is None else dataclasses.asdict(self.floor),
            "max_length": None if math.isinf(self.max_length) else self.max_length,
            "keep_out": [dataclasses.asdict(b) for b in self.keep_out],
            "min_angle_deg": self.min_angle_deg,
            "directions_deg": list(self.directions_deg),
            "goals_m": list(self.goals_m),
            "search": dataclasses.asdict(self.search),
            "validation": dataclasses.asdict(self.validation),
        }


def _condition(name: str) -> bool:
    try:
        return estimator(name).batched.uses_detections
    except ValueError as exc:
        raise InputError("command line", "--filter", str(exc)) from None
