"""The report's section on the parameter sweeps (sec. V, extended)."""

from __future__ import annotations

from ...errors import StageError
from ...plots.sweep import sweep_figures
from ...plots.tuning import tuning_figure
from ...sweeps.tuning import TUNED_CONDITION, TUNING_SUFFIX, choose_from_runs
from ..context import StageContext
from ..sweep import STAGE as SWEEP
from ..sweep import read_sweep_spec, read_sweep_table
from .loading import newest
from .section import RMS_INTERVAL_COLUMNS, FoundSection, Section, present

SWEEP_COLUMNS = [
    "condition",
    "seeds",
    "robots",
    *RMS_INTERVAL_COLUMNS,
    "fraction_lost",
    "fraction_lost_ci95_low",
    "fraction_lost_ci95_high",
    "fraction_within_run",
    "fraction_within_settled",
    "detected_mean",
    "nees_mean",
    "nis_mean",
]
SWEEPS_TEXT = (
    "Each point runs every condition on the same seeds (and the same seeds across points). "
    "Bands and intervals are 95 %: bootstrap of the median for errors, Wilson for the "
    "fraction lost. Tracking RMS is the true position against x_d. `rms_gain_m` and "
    "`tracking_rms_gain_m` are the paired medians of (baseline − condition) estimate RMS "
    "and tracking RMS for every pair of conditions; positive means the condition helped, "
    "`better_fraction` and `tracking_better_fraction` the fractions of seeds where it did "
    "(figures `SWEEP-AXIS-gains.png`)."
)


def sweeps_section(ctx: StageContext, names: list[str]) -> FoundSection | None:
    """Parameter sweeps: per sweep, the summary per point and condition, the paired gains of
    every pair of conditions and the figures (redrawn from the stored summary and gains).
    None when ``names`` is empty."""
    if not names:
        return None
    sec = Section("Parameter sweeps (sec. V, extended)")
    sec.text.append(SWEEPS_TEXT)
    sec.text.append("")
    keys: dict[str, str] = {}
    for name in names:
        key = newest(ctx.store, SWEEP, name)
        keys[f"{SWEEP}/{name}"] = key
        try:
            spec = read_sweep_spec(ctx.store, name, key)
        except (OSError, ValueError) as exc:
            raise StageError(f"{SWEEP}/{name}/{key}: cannot read its sweep file: {exc}") from None
        axes = list(spec["axes"])
        summary = read_sweep_table(ctx.store, name, key, "summary")
        paired = read_sweep_table(ctx.store, name, key, "paired")
        sec.text.append(f"- **{name}**: {spec.get('description', '')} (base `{spec['base']}`).")
        sec.tables[f"sweep_{name}"] = summary[["point", *axes, *present(summary, SWEEP_COLUMNS)]]
        sec.tables[f"sweep_{name}_paired"] = paired
        sec.figures.update(sweep_figures(name, summary, axes, paired))
        if name.endswith(TUNING_SUFFIX) and axes:
            runs = read_sweep_table(ctx.store, name, key, "runs")
            choice = choose_from_runs(runs, axes[0], TUNED_CONDITION)
            table = choice.table.assign(rule=choice.how)
            sec.tables[f"tuning_{name.removesuffix(TUNING_SUFFIX)}"] = table
            sec.figures[f"{name}-choice.png"] = tuning_figure(name, choice.table, axes[0])
    return FoundSection(sec, keys)
