"""Stage 4, report: tables (CSV + Markdown), PNG figures and ``results/report.md``.

Everything is read from stored artifacts (the newest ``simulate`` artifact of each scenario and
the artifacts it was made from, the newest sweep, claims and replay artifacts) through their
stages' readers; nothing is recomputed here. The modules:

``loading``
    The artifacts the report is made from (:func:`report_inputs`) and each scenario's results
    (:class:`ScenarioResults`).
``schedules``, ``epuck``, ``claims``, ``sweeps``, ``replay``
    One module per family of sections (:class:`Section`).
``registry``
    The sections in the report's order (:data:`~.registry.SECTIONS`, one line per section).
``rendering``
    The Markdown, the artifact's files and ``results/report.md`` (:func:`write_index`).
"""

from __future__ import annotations

import matplotlib

from ...errors import StageError
from .. import names
from ..context import StageContext, StageResult, claim, done
from . import registry
from .claims import claims_section
from .epuck import calibration_table, epuck_figures, epuck_section, goal_table
from .loading import ScenarioResults, load_results, report_inputs
from .registry import ReportData, SectionEntry
from .rendering import index_path, render, write_index, write_sections
from .replay import replay_section
from .schedules import schedule_figures, schedules_section, tracking_section
from .section import FoundSection, Section
from .sweeps import sweeps_section

__all__ = [
    "STAGE",
    "FoundSection",
    "ReportData",
    "ScenarioResults",
    "Section",
    "SectionEntry",
    "calibration_table",
    "claims_section",
    "epuck_figures",
    "epuck_section",
    "goal_table",
    "index_path",
    "load_results",
    "render",
    "replay_section",
    "report_inputs",
    "run_report",
    "schedule_figures",
    "schedules_section",
    "sweeps_section",
    "tracking_section",
    "write_index",
]

STAGE = names.REPORT
matplotlib.rcParams["figure.max_open_warning"] = 0  # the report closes all its figures itself


def run_report(
    ctx: StageContext,
    names: list[str],
    *,
    group: str = "all",
    sweeps: list[str] | None = None,
) -> StageResult:
    """Build the report over scenarios ``names`` and the newest artifacts of ``sweeps``, and
    write ``results/report.md``; the sections (:data:`.registry.SECTIONS`, in its order) are
    read and drawn only when the report is not stored yet. ``names`` may be empty when there is
    something else to report (a sweep, the claims, a replay or a design): a user who only
    replays their robot's logs gets the replay section alone."""
    inputs = report_inputs(ctx, names, sweeps)
    if not inputs:
        raise StageError(
            "nothing to report: no simulated scenario, sweep, claims, replay or design in "
            f"{ctx.store.root}: run 'beamtrack simulate SCENARIO' or 'make reproduce'"
        )
    params = {"scenarios": list(names), "sweeps": sorted(sweeps or [])}
    with claim(ctx, STAGE, group, inputs, params) as (key, found):
        if found:
            write_index(ctx, found.path)
            return found
        results = [load_results(ctx, n) for n in names]
        data = ReportData(ctx, results, sorted(sweeps or []))
        sections = registry.draw_sections(data, registry.SECTIONS)
        with ctx.store.open(STAGE, group, key) as w:
            write_sections(w, sections)
            path = ctx.store.commit(w, params=params, inputs=inputs)
        write_index(ctx, path)
        return done(ctx, STAGE, group, key, path)
