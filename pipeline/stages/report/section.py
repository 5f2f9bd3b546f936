"""What every part of the report is: a :class:`Section` of text, tables and figures, and the
artifacts a section read from the store (:class:`FoundSection`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import pandas as pd

#: The paired-gain columns of estimate and tracking RMS: the median over seeds and its 95 %
#: bootstrap interval (the e-puck paired rows and the sweep summaries show both).
RMS_INTERVAL_COLUMNS = [
    "estimate_rms_m_median",
    "estimate_rms_m_ci95_low",
    "estimate_rms_m_ci95_high",
    "tracking_rms_m_median",
    "tracking_rms_m_ci95_low",
    "tracking_rms_m_ci95_high",
]


@dataclass
class Section:
    """One part of the report: Markdown text, tables and figures (file name → object)."""

    title: str
    text: list[str] = field(default_factory=list)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)


class FoundSection(NamedTuple):
    """A section read from stored artifacts, and those artifacts (``STAGE/NAME`` → key)."""

    section: Section
    keys: dict[str, str]


def present(table: pd.DataFrame, columns: list[str]) -> list[str]:
    """The ones of ``columns`` that ``table`` has, in the order of ``columns``."""
    return [c for c in columns if c in table.columns]
