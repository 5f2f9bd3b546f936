"""The stages as functions of a StageContext.

The scenario stages build → optimize → simulate are a declared graph (:mod:`.graph`, walked by
:func:`run_through`); the report reads the store. Each stage module reads the files it writes
(``read_*``); no other module opens them by name. The simulate stage's engines are a table
(:mod:`.engines`). The names below are imported from their modules on first use
(:func:`pipeline.lazy_exports.lazy_exports`), so that :mod:`.defaults` and :mod:`.context`
load without the stages' dependencies.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy_exports import lazy_exports

if TYPE_CHECKING:
    from .build import run_build
    from .context import StageContext, StageResult
    from .optimize import run_optimize
    from .report import run_report
    from .runner import run_through
    from .simulate import run_simulate

__getattr__ = lazy_exports(
    __name__,
    {
        "run_build": "build",
        "StageContext": "context",
        "StageResult": "context",
        "run_optimize": "optimize",
        "run_report": "report",
        "run_through": "runner",
        "run_simulate": "simulate",
    },
)

__all__ = [
    "StageContext",
    "StageResult",
    "run_build",
    "run_optimize",
    "run_report",
    "run_simulate",
    "run_through",
]
