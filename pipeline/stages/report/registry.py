"""The report's sections, in the order the report shows them: :data:`SECTIONS`.

A section is a name and a function of :class:`ReportData` (the stage context, every scenario's
results, the sweeps asked for) that returns a :class:`~.section.Section`, or None when there is
nothing to show (no e-puck scenario, no sweep, no stored replay). A robot model's own sections
come from its record (:attr:`pipeline.robots.registry.RobotModel.sections`). Adding another is
its module beside this one (the function, reading the store through the stages' ``read_*``
readers) and one line in :data:`SECTIONS`; a section that reads another stage's artifacts also
names them in :func:`~.loading.report_inputs`, so that the report is made again when they
change.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ...robots.registry import ReportSection, report_sections
from ..context import StageContext
from .claims import claims_section
from .design import design_section
from .loading import ScenarioResults
from .replay import replay_section
from .schedules import schedule_figures, schedules_section, tracking_section
from .section import FoundSection, Section
from .sweeps import sweeps_section


@dataclass(frozen=True)
class ReportData:
    """What every section is drawn from.

    Attributes
    ----------
    ctx
        The stage context (its store holds the artifacts).
    results
        Every reported scenario's results, in the report's order.
    sweeps
        The sweeps reported (sorted).
    """

    ctx: StageContext
    results: list[ScenarioResults]
    sweeps: list[str]


@dataclass(frozen=True)
class SectionEntry:
    """One section of the report: its name and the function that draws it."""

    name: str
    draw: Callable[[ReportData], Section | None]


def _found(found: FoundSection | None) -> Section | None:
    """The section of a section read from the store (None stays None)."""
    return None if found is None else found.section


def _schedules(data: ReportData) -> Section | None:
    """The schedules table with the desired and actual paths of every scenario (None without
    a scenario)."""
    if not data.results:
        return None
    sec = schedules_section(data.results)
    schedule_figures(sec, data.results)
    return sec


def _model_section(section: ReportSection) -> SectionEntry:
    """A robot model's section (:attr:`pipeline.robots.registry.RobotModel.sections`), drawn
    from every scenario's results."""
    return SectionEntry(section.name, lambda d: section.draw(d.results))


#: The report's sections, in order: the schedules and tracking of every scenario, the robot
#: models' own sections (each once, in the order of :data:`pipeline.robots.registry.ROBOTS`),
#: then the sweeps, claims, replays and layout designs.
SECTIONS: tuple[SectionEntry, ...] = (
    SectionEntry("schedules", _schedules),
    SectionEntry("tracking", lambda d: tracking_section(d.results)),
    *(_model_section(s) for s in report_sections()),
    SectionEntry("sweeps", lambda d: _found(sweeps_section(d.ctx, d.sweeps))),
    SectionEntry("claims", lambda d: _found(claims_section(d.ctx))),
    SectionEntry("replay", lambda d: _found(replay_section(d.ctx))),
    SectionEntry("design", lambda d: _found(design_section(d.ctx))),
)


def draw_sections(data: ReportData, sections: Sequence[SectionEntry]) -> list[Section]:
    """Every section of ``sections`` that has something to show, in order."""
    drawn = (entry.draw(data) for entry in sections)
    return [sec for sec in drawn if sec is not None]
