"""Stage 4, report: tables (CSV + Markdown), PNG figures and ``results/report.md``.

Everything is read from stored artifacts (the newest ``simulate`` artifact of each scenario and
the artifacts it was made from); nothing is recomputed here.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..artifacts import atomic_write_bytes
from ..errors import StageError
from ..plots import beam_from_dict, tracking_figure
from ..plots.swaplines import swap_lines_figure
from .build import STAGE as BUILD
from .context import StageContext, StageResult, done, existing
from .filtering import GROUP as FILTERING_GROUP
from .filtering import STAGE as FILTERING
from .optimize import STAGE as OPTIMIZE
from .simulate import STAGE as SIMULATE
from .tables import markdown, read_table, write_table

STAGE = "report"


@dataclass(frozen=True)
class ScenarioResults:
    """The stored results of one scenario, as read from its artifacts."""

    name: str
    scenario: dict[str, Any]
    schedule: dict[str, Any]
    runs: pd.DataFrame
    trajectory: pd.DataFrame
    crossings: pd.DataFrame
    keys: dict[str, str]


@dataclass
class Section:
    """One part of the report: Markdown text, tables and figures (file name → object)."""

    title: str
    text: list[str] = field(default_factory=list)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)


def load_results(ctx: StageContext, name: str) -> ScenarioResults:
    """Read the newest simulate artifact of ``name`` and its inputs."""
    store = ctx.store
    sim_key = store.latest(SIMULATE, name)
    if sim_key is None:
        raise StageError(f"no simulate artifact for {name}: run 'beamtrack simulate {name}'")
    manifest = store.manifest(SIMULATE, name, sim_key)
    build_key = manifest["inputs"][BUILD]
    opt_key = manifest["inputs"][OPTIMIZE]
    sim_dir = store.directory(SIMULATE, name, sim_key)
    try:
        scenario = json.loads(
            (store.directory(BUILD, name, build_key) / "scenario.json").read_text()
        )
        schedule = json.loads(
            (store.directory(OPTIMIZE, name, opt_key) / "schedule.json").read_text()
        )
    except (OSError, ValueError) as exc:
        raise StageError(f"{name}: cannot read its artifacts: {exc}") from None
    return ScenarioResults(
        name,
        scenario,
        schedule,
        read_table(sim_dir / "runs.csv"),
        read_table(sim_dir / "trajectory.csv"),
        read_table(sim_dir / "crossings.csv"),
        {BUILD: build_key, OPTIMIZE: opt_key, SIMULATE: sim_key},
    )


def tracking_section(results: list[ScenarioResults]) -> Section:
    """Per scenario: schedule size, cost and tracking error of the simulated runs."""
    rows = []
    sec = Section("Tracking")
    for r in results:
        runs = r.runs
        rows.append(
            {
                "scenario": r.name,
                "figure": r.scenario.get("figure", ""),
                "schedule": r.schedule["method"],
                "modes": r.schedule["modes"],
                "switches": r.schedule["switches"],
                "cost": r.schedule["cost"],
                "seeds": len(runs),
                "rms_error_m": float(runs["tracking_rms"].median()),
                "max_error_m": float(runs["tracking_max"].median()),
                "final_error_m": float(runs["tracking_final"].median()),
                "crossings": int(runs["crossings"].median()),
            }
        )
        traj = r.trajectory
        desired = traj[["x_d", "y_d"]].to_numpy()
        actual = traj[["x", "y"]].to_numpy()
        mode = traj["mode"].astype(str).to_numpy()
        starts = np.flatnonzero(np.concatenate([[True], mode[1:] != mode[:-1]]))
        labels = [(float(actual[i, 0]), float(actual[i, 1]), str(mode[i])) for i in starts]
        beams = [beam_from_dict(b) for b in r.scenario["beams"]]
        title = f"{r.name}: {r.scenario.get('description', '')}"
        title = title if len(title) <= 60 else title[:57] + "..."
        sec.figures[f"{r.name}_tracking.png"] = tracking_figure(
            title, r.scenario["landmarks"], beams, desired, actual, labels
        )
    sec.tables["tracking"] = pd.DataFrame(rows)
    sec.text.append(
        "Median over seeds of the simulated runs; errors are the position error "
        "‖q − q_d‖ in metres, cost is ∫(x − x_d)ᵀW(x − x_d)dt (eq. 16, squared)."
    )
    return sec


def filtering_section(ctx: StageContext) -> tuple[Section, str] | None:
    """The sec. III claim checks, from the newest filtering artifact (if any)."""
    key = ctx.store.latest(FILTERING, FILTERING_GROUP)
    if key is None:
        return None
    d = ctx.store.directory(FILTERING, FILTERING_GROUP, key)
    manifest = ctx.store.manifest(FILTERING, FILTERING_GROUP, key)
    sec = Section("Filtering from beam crossings (sec. III)")
    prm = manifest["params"]
    sec.text.append(
        f"{prm['trials']} random trials per beam source (seed {prm['seed']}): random beams, "
        "a smooth random unit-speed path, the exact crossings; 'signs' means the crossing "
        "directions are used. Fractions are of trials."
    )
    for name in ("claims", "no_compass", "compass", "kalman"):
        sec.tables[name] = read_table(d / f"{name}.csv")
    lms = read_table(d / "swap_landmarks.csv")
    path = read_table(d / "swap_path.csv")
    events = read_table(d / "swap_events.csv")
    sec.figures["swap_lines.png"] = swap_lines_figure(lms, path, events)
    return sec, key


def run_report(ctx: StageContext, names: list[str], group: str = "all") -> StageResult:
    """Build the report over ``names`` and write ``results/report.md``."""
    if not names:
        raise StageError("nothing to report: no scenarios given or found")
    results = [load_results(ctx, n) for n in names]
    inputs = {f"{SIMULATE}/{r.name}": r.keys[SIMULATE] for r in results}
    filtering = filtering_section(ctx)
    if filtering is not None:
        inputs[f"{FILTERING}/{FILTERING_GROUP}"] = filtering[1]
    params = {"scenarios": list(names)}
    key, found = existing(ctx, STAGE, group, inputs, params)
    if found:
        write_index(ctx, found.path)
        if filtering is not None:
            for fig in filtering[0].figures.values():
                plt.close(fig)
        return found
    sections = [tracking_section(results)]
    if filtering is not None:
        sections.append(filtering[0])
    with ctx.store.open(STAGE, group, key) as w:
        for sec in sections:
            for tname, df in sec.tables.items():
                write_table(w, tname, df)
            for fname, fig in sec.figures.items():
                w.write_figure(f"figures/{fname}", fig)
                plt.close(fig)
        w.write_text("report.md", render(sections, prefix=""))
        path = ctx.store.commit(w, params=params, inputs=inputs)
    write_index(ctx, path)
    return done(ctx, STAGE, group, key, path)


def render(sections: list[Section], prefix: str) -> str:
    """The report's Markdown; links are relative to ``prefix``."""
    lines = ["# beamtrack report", ""]
    for sec in sections:
        lines += [f"## {sec.title}", ""]
        lines += [*sec.text, ""]
        for tname, df in sec.tables.items():
            lines += [f"Table `{tname}` ([CSV]({prefix}{tname}.csv)):", "", markdown(df)]
        for fname in sec.figures:
            lines += [f"![{fname}]({prefix}figures/{fname})", ""]
    return "\n".join(lines)


def write_index(ctx: StageContext, artifact: Path) -> None:
    """Write ``results/report.md``: the artifact's report with links into the artifact."""
    rel = artifact.relative_to(ctx.store.root).as_posix() + "/"
    text = (artifact / "report.md").read_text()
    text = text.replace("](figures/", f"]({rel}figures/")
    text = _relink_tables(text, rel)
    atomic_write_bytes(ctx.store.root / "report.md", text.encode("utf-8"))


def _relink_tables(text: str, rel: str) -> str:
    out = []
    for line in text.splitlines():
        if line.startswith("Table `") and "([CSV](" in line:
            line = line.replace("([CSV](", f"([CSV]({rel}")
        out.append(line)
    return "\n".join(out) + "\n"
