"""Switched systems of landmark-chasing modes (paper sec. IV)."""

from .modes import Mode
from .simulate import ScheduleTrajectory, simulate_schedule

__all__ = ["Mode", "ScheduleTrajectory", "simulate_schedule"]
