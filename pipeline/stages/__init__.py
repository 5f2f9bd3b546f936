"""The four stages (build → optimize → simulate → report) as functions of a StageContext."""

from .build import run_build
from .context import StageContext, StageResult
from .optimize import run_optimize
from .report import run_report
from .runner import run_through
from .simulate import run_simulate

__all__ = [
    "StageContext",
    "StageResult",
    "run_build",
    "run_optimize",
    "run_report",
    "run_simulate",
    "run_through",
]
