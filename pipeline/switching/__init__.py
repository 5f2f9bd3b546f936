"""Switched systems of landmark-chasing modes (paper sec. IV): cost, derivatives, optimizer.

The names below are imported from their submodules on first use
(:func:`pipeline.lazy_exports.lazy_exports`), so that :mod:`.defaults` loads without the
compiled kernels.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy_exports import lazy_exports

if TYPE_CHECKING:
    from .cost import CostEvaluation, evaluate_switching_cost
    from .linear import linear_mode, linear_switching_cost
    from .modes import Mode
    from .optimize import SwitchingResult, optimize_switching_times
    from .problem import QuadraticTracking, SwitchingProblem, TrackingProblem
    from .simulate import ScheduleTrajectory, simulate_schedule
    from .trust_region import TrustRegionStep, solve_trust_region

__getattr__ = lazy_exports(
    __name__,
    {
        "CostEvaluation": "cost",
        "evaluate_switching_cost": "cost",
        "linear_mode": "linear",
        "linear_switching_cost": "linear",
        "Mode": "modes",
        "SwitchingResult": "optimize",
        "optimize_switching_times": "optimize",
        "QuadraticTracking": "problem",
        "SwitchingProblem": "problem",
        "TrackingProblem": "problem",
        "ScheduleTrajectory": "simulate",
        "simulate_schedule": "simulate",
        "TrustRegionStep": "trust_region",
        "solve_trust_region": "trust_region",
    },
)

__all__ = [
    "CostEvaluation",
    "Mode",
    "QuadraticTracking",
    "ScheduleTrajectory",
    "SwitchingProblem",
    "SwitchingResult",
    "TrackingProblem",
    "TrustRegionStep",
    "evaluate_switching_cost",
    "linear_mode",
    "linear_switching_cost",
    "optimize_switching_times",
    "simulate_schedule",
    "solve_trust_region",
]
