"""Stage 4, report: tables (CSV + Markdown), PNG figures and ``results/report.md``.

Everything is read from stored artifacts (the newest ``simulate`` artifact of each scenario and
the artifacts it was made from); nothing is recomputed here.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..artifacts import atomic_write_bytes
from ..artifacts.store import remove_stale_temporaries
from ..errors import StageError
from ..plots import beam_from_dict, schedule_figure
from ..plots.epuck import (
    calibration_figure,
    consistency_figure,
    epuck_paths_figure,
    error_bands_figure,
    loop_rms_figure,
    loops_figure,
)
from ..plots.replay import errors_figure as replay_errors_figure
from ..plots.swaplines import swap_lines_figure
from ..plots.sweep import sweep_figures
from .build import STAGE as BUILD
from .context import StageContext, StageResult, claim, done
from .epuck import ENGINE as EPUCK_ENGINE
from .filtering import GROUP as FILTERING_GROUP
from .filtering import STAGE as FILTERING
from .optimize import STAGE as OPTIMIZE
from .replay import STAGE as REPLAY
from .simulate import STAGE as SIMULATE
from .sweep import STAGE as SWEEP
from .tables import markdown, read_table, write_table

STAGE = "report"
matplotlib.rcParams["figure.max_open_warning"] = 0  # the report closes all its figures itself


@dataclass(frozen=True)
class ScenarioResults:
    """The stored results of one scenario, as read from its artifacts."""

    name: str
    scenario: dict[str, Any]
    schedule: dict[str, Any]
    runs: pd.DataFrame
    trajectory: pd.DataFrame | None
    crossings: pd.DataFrame | None
    keys: dict[str, str]
    desired: pd.DataFrame
    initial_path: pd.DataFrame | None
    final_path: pd.DataFrame
    sim_dir: Path
    engine: str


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
    opt_dir = store.directory(OPTIMIZE, name, opt_key)
    initial = opt_dir / "initial.csv"
    return ScenarioResults(
        name,
        scenario,
        schedule,
        read_table(sim_dir / "runs.csv"),
        _optional_table(sim_dir / "trajectory.csv"),
        _optional_table(sim_dir / "crossings.csv"),
        {BUILD: build_key, OPTIMIZE: opt_key, SIMULATE: sim_key},
        read_table(store.directory(BUILD, name, build_key) / "desired.csv"),
        read_table(initial) if initial.is_file() else None,
        read_table(opt_dir / "final.csv"),
        sim_dir,
        str(manifest["params"].get("engine", "")),
    )


def _optional_table(path: Path) -> pd.DataFrame | None:
    return read_table(path) if path.is_file() else None


def schedules_section(results: list[ScenarioResults]) -> Section:
    """Per scenario: how the optimize stage found its schedule (sec. IV)."""
    rows = []
    for r in results:
        s = r.schedule
        rows.append(
            {
                "scenario": r.name,
                "method": s["method"],
                "modes": s["modes"],
                "switches": s["switches"],
                "initial_cost": s["initial_cost"],
                "cost": s["cost"],
                "iterations": s["iterations"],
                "evaluations": s.get("evaluations", 0),
                "converged": s["converged"],
                "rms_error_m": s.get("tracking_rms"),
                "max_error_m": s.get("tracking_max"),
                "time_error_s": s.get("time_error_max"),
            }
        )
    sec = Section("Switching schedules (sec. IV)")
    sec.text.append(
        "`times`: switching times optimized by the trust-region Newton method with exact "
        "first and second derivatives (sec. IV-B); `heuristic`: mode sequence and times by the "
        "sec. IV-C heuristic (window by window for long horizons). Cost J = ∫(x − x_d)ᵀW(x − "
        "x_d)dt; iterations are Newton iterations, evaluations trajectory simulations (with "
        "sensitivities); errors are position errors of the noiseless unicycle under the final "
        "schedule; time_error_s is the largest error of the recovered switching times where "
        "x_d was generated by the same sequence (fig3)."
    )
    sec.tables["schedules"] = pd.DataFrame(rows)
    return sec


def schedule_figures(sec: Section, results: list[ScenarioResults]) -> None:
    """The initial and final schedule of each scenario, like the paper's figs. 3-5."""
    for r in results:
        beams = [beam_from_dict(b) for b in r.scenario["beams"]]
        title = f"{r.name}: {r.scenario.get('description', '')}"
        sched = r.schedule
        panels = []
        if r.initial_path is not None:
            panels.append(
                (f"initial ({sched['method']}): J = {sched['initial_cost']:.4g}", r.initial_path)
            )
        panels.append((f"final: J = {sched['cost']:.4g}, {sched['modes']} modes", r.final_path))
        sec.figures[f"{r.name}_schedule.png"] = schedule_figure(
            title, r.scenario["landmarks"], beams, r.desired.to_numpy(), panels
        )


def tracking_section(results: list[ScenarioResults]) -> Section | None:
    """Noiseless unicycle scenarios: schedule size, cost and tracking error."""
    rows = []
    sec = Section("Tracking with the noiseless unicycle (sec. IV)")
    for r in results:
        if r.engine == EPUCK_ENGINE:
            continue
        runs = r.runs
        rows.append(
            {
                "scenario": r.name,
                "figure": r.scenario.get("figure", ""),
                "schedule": r.schedule["method"],
                "modes": r.schedule["modes"],
                "switches": r.schedule["switches"],
                "cost": r.schedule["cost"],
                "rms_error_m": float(runs["tracking_rms"].median()),
                "max_error_m": float(runs["tracking_max"].median()),
                "final_error_m": float(runs["tracking_final"].median()),
                "crossings": int(runs["crossings"].median()),
            }
        )
    if not rows:
        return None
    sec.tables["tracking"] = pd.DataFrame(rows)
    sec.text.append(
        "The robot of eq. (1) under the final schedule, integrated at the scenario's dt; errors "
        "are the position error ‖q − q_d‖ in metres, cost is ∫(x − x_d)ᵀW(x − x_d)dt "
        "(eq. 16, squared); crossings are beam crossings of the path."
    )
    return sec


EPUCK_COLUMNS = [
    "scenario",
    "condition",
    "seeds",
    "fraction_lost",
    "estimate_rms_m_median",
    "estimate_rms_m_p5",
    "estimate_rms_m_p95",
    "estimate_max_m_median",
    "estimate_final_m_median",
    "heading_rms_rad_median",
    "tracking_rms_m_median",
    "tracking_max_m_median",
    "detected_median",
    "missed_median",
    "misassociated_median",
    "time_first_lost_s_median",
    "fraction_within_settled",
    "estimate_max_settled_m_median",
    "nees_mean_median",
    "nis_mean_median",
]
PAIRED_COLUMNS = [
    "scenario",
    "condition",
    "seeds",
    "estimate_rms_m_median",
    "estimate_rms_m_ci95_low",
    "estimate_rms_m_ci95_high",
    "tracking_rms_m_median",
    "tracking_rms_m_ci95_low",
    "tracking_rms_m_ci95_high",
]


LOOP_COLUMNS = [
    "scenario",
    "condition",
    "loop",
    "seeds",
    "tracking_rms_m_median",
    "tracking_rms_m_ci95_low",
    "tracking_rms_m_ci95_high",
    "estimate_rms_m_median",
    "estimate_rms_m_ci95_low",
    "estimate_rms_m_ci95_high",
    "max_error_median_m",
]


#: The goal of issue 11 (sec. V's "useful estimate for a dozen loops", made measurable): at
#: least this fraction of seeds within the lost threshold after the first loop ...
GOAL_FRACTION = 0.9
CONSISTENCY_COLUMNS = [
    "scenario",
    "condition",
    "seeds",
    "nees_mean",
    "nees_band_low",
    "nees_band_high",
    "nees_time_inside",
    "nees_time_above",
    "nees_mean_settled",
    "updates",
    "nis_mean",
    "nis_band_low",
    "nis_band_high",
    "nis_above_95",
]


def goal_table(summary: pd.DataFrame, consistency: pd.DataFrame) -> pd.DataFrame:
    """Per scenario and condition: estimate RMS and largest error (medians over seeds), the
    fraction of seeds lost at any time and the fraction within the lost threshold after the
    first loop, the average NEES and NIS, and whether the goal is reached: at least
    :data:`GOAL_FRACTION` of the seeds within the threshold after the first loop, and the
    average NEES (over seeds and time) inside its χ² 95 % band."""
    cols = ["scenario", "condition"]
    merged = summary.merge(consistency, on=cols, how="left", suffixes=("", "_c"))
    rows = []
    for r in merged.to_dict("records"):
        within = float(r.get("fraction_within_settled", float("nan")))
        nees = float(r.get("nees_mean", float("nan")))
        lo, hi = float(r.get("nees_band_low", float("nan"))), float(r.get("nees_band_high", 0.0))
        rows.append(
            {
                "scenario": r["scenario"],
                "condition": r["condition"],
                "estimate_rms_m": r.get("estimate_rms_m_median"),
                "largest_error_m": r.get("estimate_max_m_median"),
                "largest_error_after_loop1_m": r.get("estimate_max_settled_m_median"),
                "fraction_lost": r.get("fraction_lost"),
                "fraction_within_after_loop1": within,
                "nees_mean": nees,
                "nees_band": f"[{lo:.2f}, {hi:.2f}]",
                "nis_mean": r.get("nis_mean_c", r.get("nis_mean")),
                "goal": bool(within >= GOAL_FRACTION and lo <= nees <= hi),
            }
        )
    return pd.DataFrame(rows)


def calibration_table(calibration: pd.DataFrame, samples: int = 6) -> pd.DataFrame:
    """The ratio rows of ``calibration.csv`` at ``samples`` times spread over the run."""
    t = calibration["t"].unique()
    pick = t[np.unique(np.linspace(0, t.size - 1, samples).round().astype(int))]
    cols = [
        "t",
        "ratio",
        "true_median",
        "estimate_median",
        "estimate_p5",
        "estimate_p95",
        "abs_error_median",
        "abs_error_p95",
        "sigma_median",
    ]
    return calibration.loc[calibration["t"].isin(pick), cols].reset_index(drop=True)


def epuck_section(results: list[ScenarioResults]) -> Section | None:
    """The e-puck Monte Carlo (sec. V): every condition, same seeds; consistency; the
    self-calibrating filter's ratios."""
    ep = [r for r in results if r.engine == EPUCK_ENGINE]
    if not ep:
        return None
    sec = Section("The e-puck experiments (sec. V)")
    summaries = [read_table(r.sim_dir / "summary.csv") for r in ep]
    summary = pd.concat(summaries, ignore_index=True)
    paired = summary["condition"].str.startswith("paired")
    sec.tables["epuck_summary"] = summary.loc[
        ~paired, [c for c in EPUCK_COLUMNS if c in summary.columns]
    ].reset_index(drop=True)
    sec.tables["epuck_paired"] = summary.loc[
        paired, [c for c in PAIRED_COLUMNS if c in summary.columns]
    ].reset_index(drop=True)
    sec.text.append(
        "Each seed runs every condition with the same random draws (paired). Estimate error is "
        "the distance between the estimated and the true position; lost means it exceeded the "
        "scenario's lost threshold at some time; tracking error is the true robot against x_d. "
        "The paired rows give the median over seeds of (baseline − condition) for every pair "
        "of conditions, with a 95 % bootstrap interval. MCAP logs of the first seeds are in the "
        "simulate artifacts (`logs/`)."
    )
    consistency = [
        read_table(r.sim_dir / "consistency.csv")
        for r in ep
        if (r.sim_dir / "consistency.csv").is_file()
    ]
    if consistency:
        cons = pd.concat(consistency, ignore_index=True)
        sec.tables["epuck_consistency"] = cons[
            [c for c in CONSISTENCY_COLUMNS if c in cons.columns]
        ]
        sec.tables["epuck_goal"] = goal_table(summary.loc[~paired], cons)
        sec.text += [
            "",
            "**Consistency.** `nees_mean` is the pose NEES eᵀP⁻¹e of (x, y, θ) averaged over "
            "seeds and time; a consistent filter's average over N seeds lies in the χ² 95 % "
            "band [χ²(3N)/N] (`nees_band_*`); `nees_time_inside` / `_above` are the fractions of "
            "time the average over seeds is inside / above it (above: overconfident). "
            "`nis_mean` is the average normalized innovation squared ν²/S of all updates (1 for "
            "a consistent filter, band over the number of updates); `nis_above_95`, the "
            "fraction of updates above 3.84. Odometry-only propagates its covariance with the "
            "pose filters' wheel model and never updates.",
            "",
            f"**The goal** (`epuck_goal`): at least {GOAL_FRACTION:.0%} of the seeds within "
            "the lost threshold after the first loop (`fraction_within_after_loop1`), and the "
            "average NEES inside its band.",
        ]
    loop_tables = [
        read_table(r.sim_dir / "loops.csv").assign(scenario=r.name)
        for r in ep
        if (r.sim_dir / "loops.csv").is_file()
    ]
    if loop_tables:
        every_loop = pd.concat(loop_tables, ignore_index=True)
        sec.tables["epuck_loops"] = every_loop[
            [c for c in LOOP_COLUMNS if c in every_loop.columns]
        ].reset_index(drop=True)
        sec.text += [
            "",
            "**Per loop** (`epuck_loops`, scenarios whose x_d is a circle or a figure eight): "
            "for each condition and loop of x_d (loop k from (k − 1)·period to k·period), the "
            "median over seeds of the loop's tracking RMS (true position against x_d) and "
            "estimate RMS (estimated against true position), with 95 % bootstrap intervals of "
            "the median, and the median of the loop's largest estimate error.",
        ]
    for r in ep:
        calib = r.sim_dir / "calibration.csv"
        if calib.is_file():
            sec.tables[f"{r.name}_calibration"] = calibration_table(read_table(calib))
    if any((r.sim_dir / "calibration.csv").is_file() for r in ep):
        sec.text += [
            "",
            "**Self-calibration** (`SCENARIO_calibration`): the self-calibrating filter's "
            "wheel and axle ratios k_l, k_r, k_b over time, median and 5-95 % over seeds, "
            "against the true ones; `sigma_median` is the median posterior standard deviation "
            "(the prior's at t = 0). A ratio whose σ stays near its prior is not observed on "
            "that path.",
        ]
    for r in ep:
        beams = [beam_from_dict(b) for b in r.scenario["beams"]]
        thr = float(r.scenario["estimator"]["lost_threshold"])
        paths = read_table(r.sim_dir / "paths.csv")
        ellipses = r.sim_dir / "ellipses.csv"
        sec.figures[f"{r.name}_epuck_paths.png"] = epuck_paths_figure(
            f"{r.name}: {r.scenario.get('description', '')}",
            r.scenario["landmarks"],
            beams,
            paths,
            ellipses=read_table(ellipses) if ellipses.is_file() else None,
        )
        sec.figures[f"{r.name}_epuck_error.png"] = error_bands_figure(
            f"{r.name}: position estimate error", read_table(r.sim_dir / "bands.csv"), thr
        )
        loops = r.sim_dir / "loops.csv"
        if loops.is_file():
            per_loop = read_table(loops)
            sec.figures[f"{r.name}_epuck_loops.png"] = loops_figure(
                f"{r.name}: largest estimate error per loop", per_loop, thr
            )
            if "tracking_rms_m_median" in per_loop.columns:
                sec.figures[f"{r.name}_epuck_loop_rms.png"] = loop_rms_figure(
                    f"{r.name}: tracking and estimate RMS per loop", per_loop
                )
        nees, nis = r.sim_dir / "nees.csv", r.sim_dir / "nis.csv"
        if nees.is_file() and nis.is_file():
            sec.figures[f"{r.name}_epuck_consistency.png"] = consistency_figure(
                f"{r.name}: consistency (average NEES and NIS against their 95 % bands)",
                read_table(nees),
                read_table(nis),
            )
        calib = r.sim_dir / "calibration.csv"
        if calib.is_file():
            sec.figures[f"{r.name}_epuck_calibration.png"] = calibration_figure(
                f"{r.name}: self-calibrating filter, wheel and axle ratios",
                read_table(calib),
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


SWEEP_COLUMNS = [
    "condition",
    "seeds",
    "estimate_rms_m_median",
    "estimate_rms_m_ci95_low",
    "estimate_rms_m_ci95_high",
    "tracking_rms_m_median",
    "tracking_rms_m_ci95_low",
    "tracking_rms_m_ci95_high",
    "fraction_lost",
    "fraction_lost_ci95_low",
    "fraction_lost_ci95_high",
    "fraction_within_settled",
    "detected_mean",
    "nees_mean",
    "nis_mean",
]


def sweeps_section(ctx: StageContext, names: list[str]) -> tuple[Section, dict[str, str]] | None:
    """Parameter sweeps: per sweep, the summary per point and condition, the paired gains of
    every pair of conditions and the figures (redrawn from the stored summary and gains)."""
    if not names:
        return None
    sec = Section("Parameter sweeps (sec. V, extended)")
    sec.text.append(
        "Each point runs every condition on the same seeds (and the same seeds across points). "
        "Bands and intervals are 95 %: bootstrap of the median for errors, Wilson for the "
        "fraction lost. Tracking RMS is the true position against x_d. `rms_gain_m` and "
        "`tracking_rms_gain_m` are the paired medians of (baseline − condition) estimate RMS "
        "and tracking RMS for every pair of conditions; positive means the condition helped, "
        "`better_fraction` and `tracking_better_fraction` the fractions of seeds where it did "
        "(figures `SWEEP-AXIS-gains.png`)."
    )
    sec.text.append("")
    keys: dict[str, str] = {}
    for name in names:
        key = ctx.store.latest(SWEEP, name)
        if key is None:
            raise StageError(f"no sweep artifact for {name}: run 'beamtrack sweep {name}'")
        keys[f"{SWEEP}/{name}"] = key
        d = ctx.store.directory(SWEEP, name, key)
        try:
            spec = json.loads((d / "sweep.json").read_text())
        except (OSError, ValueError) as exc:
            raise StageError(f"{d}: cannot read sweep.json: {exc}") from None
        axes = list(spec["axes"])
        summary = read_table(d / "summary.csv")
        paired = read_table(d / "paired.csv")
        sec.text.append(f"- **{name}**: {spec.get('description', '')} (base `{spec['base']}`).")
        cols = ["point", *axes, *[c for c in SWEEP_COLUMNS if c in summary.columns]]
        sec.tables[f"sweep_{name}"] = summary[cols]
        sec.tables[f"sweep_{name}_paired"] = paired
        sec.figures.update(sweep_figures(name, summary, axes, paired))
    return sec, keys


REPLAY_COLUMNS = [
    "dataset",
    "estimator",
    "position_rms_m",
    "position_max_m",
    "position_final_m",
    "heading_rms_deg",
    "goal_reached",
    "whole_position_max_m",
    "fraction_associated",
    "misassociated",
    "nis_mean",
    "nis_above_95",
    "alarms",
    "recoveries",
    "false_recoveries",
]


def _replay_keys(ctx: StageContext) -> dict[str, str]:
    """``replay/NAME`` → the newest replay artifact's key, for every replayed dataset."""
    root = ctx.store.root / REPLAY
    names = sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
    return {f"{REPLAY}/{n}": k for n in names if (k := ctx.store.latest(REPLAY, n)) is not None}


def replay_section(ctx: StageContext) -> tuple[Section, dict[str, str]] | None:
    """Real robot data: the newest replay artifact of every dataset (tables as stored, the
    error figures redrawn from ``errors.csv``)."""
    keys = _replay_keys(ctx)
    if not keys:
        return None
    sec = Section("Real data: recorded Thymio runs (replay)")
    sec.text.append(
        "Recorded runs of the Thymio ground-localisation dataset (Wang et al., DARS 2016; LGPL "
        "v3) replayed through each estimator, against motion-capture truth. Errors after the "
        "first 20 cm of travel (up to the first kidnapping), in m and degrees; the goal is 3 "
        "cm; `fraction_associated` is of the detections (colour changes under a sensor); "
        "`misassociated` counts accepted detections whose line differs from the one the truth "
        "crossed; NIS is the normalized innovation squared of the accepted updates (1 on "
        "average and 5 % above 3.84 for a consistent filter); alarms are divergence alarms "
        "from the innovations; `recoveries` are the poses a global particle search over the "
        "map handed back to an EKF after an alarm, `false_recoveries` those farther than the "
        "dataset's `false_recovery` from the truth. `replay_kidnap_recoveries`: per "
        "kidnapping, time and truth distance from the put-down to the first good hand-back, "
        "and the error from it to the next kidnapping."
    )
    summaries, ratios, regs, kidnaps, recovered = [], [], [], [], []
    for art, key in keys.items():
        name = art.split("/", 1)[1]
        d = ctx.store.directory(REPLAY, name, key)
        summaries.append(read_table(d / "summary.csv"))
        ratios.append(read_table(d / "ratios.csv"))
        try:
            reg = json.loads((d / "registration.json").read_text())
        except (OSError, ValueError) as exc:
            raise StageError(f"{d}: cannot read registration.json: {exc}") from None
        regs.append(
            {
                "dataset": name,
                "offset_x_m": reg["offset_m"][0],
                "offset_y_m": reg["offset_m"][1],
                "lag_samples": reg["lag_samples"],
                "agreement": reg["agreement"],
                "agreement_unregistered": reg["agreement_unregistered"],
                "explained_by_truth": reg["detections_explained_by_truth"],
            }
        )
        if (d / "kidnaps.csv").is_file():
            kidnaps.append(read_table(d / "kidnaps.csv").assign(dataset=name))
        if (d / "kidnap_recoveries.csv").is_file():
            recovered.append(read_table(d / "kidnap_recoveries.csv").assign(dataset=name))
        errors = read_table(d / "errors.csv")
        manifest = ctx.store.manifest(REPLAY, name, key)
        ev = manifest["params"]["dataset"]["evaluation"]
        sec.figures[f"replay_{name}_errors.png"] = replay_errors_figure(
            name, errors, float(ev["goal"]), float(ev["skip_distance"])
        )
    summary = pd.concat(summaries, ignore_index=True)
    sec.tables["replay_summary"] = summary[[c for c in REPLAY_COLUMNS if c in summary.columns]]
    sec.tables["replay_registration"] = pd.DataFrame(regs)
    sec.tables["replay_ratios"] = pd.concat(ratios, ignore_index=True)
    if kidnaps:
        sec.tables["replay_kidnaps"] = pd.concat(kidnaps, ignore_index=True)
    if recovered:
        sec.tables["replay_kidnap_recoveries"] = pd.concat(recovered, ignore_index=True)
    return sec, keys


def report_inputs(
    ctx: StageContext, names: list[str], sweeps: list[str] | None = None
) -> dict[str, str]:
    """The artifacts the report over ``names`` and ``sweeps`` is made from, by their keys: the
    newest simulate artifact of every scenario and sweep, and the newest filtering and replay
    artifacts when there are any (read from the store alone, so that an up-to-date report is
    found without reading a table or drawing a figure)."""
    store = ctx.store
    inputs: dict[str, str] = {}
    for name in names:
        key = store.latest(SIMULATE, name)
        if key is None:
            raise StageError(f"no simulate artifact for {name}: run 'beamtrack simulate {name}'")
        inputs[f"{SIMULATE}/{name}"] = key
    filtering = store.latest(FILTERING, FILTERING_GROUP)
    if filtering is not None:
        inputs[f"{FILTERING}/{FILTERING_GROUP}"] = filtering
    for name in sorted(sweeps or []):
        key = store.latest(SWEEP, name)
        if key is None:
            raise StageError(f"no sweep artifact for {name}: run 'beamtrack sweep {name}'")
        inputs[f"{SWEEP}/{name}"] = key
    inputs.update(_replay_keys(ctx))
    return inputs


def run_report(
    ctx: StageContext, names: list[str], group: str = "all", sweeps: list[str] | None = None
) -> StageResult:
    """Build the report over scenarios ``names`` and the newest artifacts of ``sweeps``, and
    write ``results/report.md``; the sections are read and drawn only when the report is not
    stored yet."""
    if not names:
        raise StageError("nothing to report: no scenarios given or found")
    inputs = report_inputs(ctx, names, sweeps)
    params = {"scenarios": list(names), "sweeps": sorted(sweeps or [])}
    with claim(ctx, STAGE, group, inputs, params) as (key, found):
        if found:
            write_index(ctx, found.path)
            return found
        results = [load_results(ctx, n) for n in names]
        tail = [
            x[0]
            for x in (
                sweeps_section(ctx, sorted(sweeps or [])),
                filtering_section(ctx),
                replay_section(ctx),
            )
            if x is not None
        ]
        return _report(ctx, results, tail, group, key, inputs, params)


def _report(
    ctx: StageContext,
    results: list[ScenarioResults],
    tail: list[Section],
    group: str,
    key: str,
    inputs: dict[str, str],
    params: dict[str, Any],
) -> StageResult:
    schedules = schedules_section(results)
    schedule_figures(schedules, results)
    optional = [tracking_section(results), epuck_section(results)]
    sections = [schedules, *[sec for sec in optional if sec is not None], *tail]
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
    remove_stale_temporaries(ctx.store.root)
    atomic_write_bytes(ctx.store.root / "report.md", text.encode("utf-8"))


def _relink_tables(text: str, rel: str) -> str:
    out = []
    for line in text.splitlines():
        if line.startswith("Table `") and "([CSV](" in line:
            line = line.replace("([CSV](", f"([CSV]({rel}")
        out.append(line)
    return "\n".join(out) + "\n"
