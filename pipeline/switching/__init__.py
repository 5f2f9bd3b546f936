"""Switched systems of landmark-chasing modes (paper sec. IV): cost, derivatives, optimizer."""

from .cost import CostEvaluation, evaluate_switching_cost
from .linear import linear_mode, linear_switching_cost
from .modes import Mode
from .optimize import SwitchingResult, optimize_switching_times
from .problem import QuadraticTracking, SwitchingProblem, TrackingProblem
from .simulate import ScheduleTrajectory, simulate_schedule
from .trust_region import TrustRegionStep, solve_trust_region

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
