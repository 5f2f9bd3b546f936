"""The ``design`` stage: where to put K markings for a scenario's planned path (beyond the
paper; :mod:`pipeline.design`).

It reads the scenario's build (x_d) and optimize (schedule) artifacts and, for each filter of
the request (``--filter``; default both validated filters), searches the layout that minimizes
that filter's own expected position error along the planned path. It validates every designed
layout with every filter by Monte Carlo against the scenario's own layout and random layouts on
robots drawn from the prior, and writes ``layout-FILTER.toml`` (the layout designed for FILTER
as ``[[beams]]``, ready to paste into a scenario file), ``design.json`` (the numbers),
``history.csv`` (the searches), ``layouts.csv`` (per layout and filter run: the filter it was
designed for, objective, Monte Carlo RMS, largest error, fraction within the lost threshold),
``paired.csv`` (each designed layout against each other layout, robot by robot),
``ranking.csv`` (per filter, Spearman's rank correlation of objective and Monte Carlo),
``runs.csv`` (every run), ``series.csv`` (expected σ along the path) and figures. A design over
several K is :mod:`.design_sweep`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..design.crossings import start_sensors
from ..design.layouts import Box, Layout, LayoutSpace
from ..design.plan import Design, designed_label, run_design
from ..design.request import DesignRequest
from ..errors import InputError
from ..geometry import Beam
from ..io.scenario import load_scenario
from ..robots.registry import ROBOTS, robot_model
from ..sim.epuck.config import EpuckConfig
from ..specs import Scenario
from ..trajectories import SampledTrajectory
from . import names
from .build import STAGE as BUILD
from .build import read_desired_trajectory
from .context import StageContext, StageResult, claim, done
from .optimize import STAGE as OPTIMIZE
from .optimize import read_schedule
from .runner import run_through
from .tables import table_bytes

STAGE = names.DESIGN
#: Margin (m) of the default floor around the planned path and the landmarks.
FLOOR_MARGIN = 0.1


def default_floor(cfg: EpuckConfig, path_xy: np.ndarray) -> Box:
    """The bounding box of the planned path and the landmarks, ``FLOOR_MARGIN`` wider."""
    pts = np.vstack([path_xy, cfg.landmarks])
    lo, hi = pts.min(axis=0) - FLOOR_MARGIN, pts.max(axis=0) + FLOOR_MARGIN
    return Box(float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))


def layout_space(
    req: DesignRequest, k: int, floor: Box, cfg: EpuckConfig, pose: np.ndarray
) -> LayoutSpace:
    """The layout space of ``req`` for K = ``k``, its markings clear of the ground sensors at
    the start of the planned path ``pose`` by half a marking's width (no ground sensor starts on a
    marking, :func:`~pipeline.design.crossings.start_sensors`)."""
    return LayoutSpace(
        k,
        req.kind,
        floor,
        max_length=req.max_length,
        keep_out=req.keep_out,
        min_angle=math.radians(req.min_angle_deg),
        directions=tuple(math.radians(d) for d in req.directions_deg),
        clear_of=start_sensors(pose, cfg.params.sensor_offsets()),
        clearance=0.5 * cfg.width,
    )


def layout_toml(beams: Sequence[Beam], comment: str) -> str:
    """``beams`` as ``[[beams]]`` tables of a scenario file."""
    out = [f"# {comment}", ""]
    for b in beams:
        out.append("[[beams]]")
        out.append(f'name = "{b.name}"')
        if b.kind == "line":
            out += [f"a = {b.a:.12g}", f"b = {b.b:.12g}", f"c = {b.c:.12g}"]
        else:
            assert b.start is not None and b.end is not None
            out.append(f'kind = "{b.kind}"')
            out.append(
                f"points = [[{b.start[0]:.12g}, {b.start[1]:.12g}], "
                f"[{b.end[0]:.12g}, {b.end[1]:.12g}]]"
            )
        out.append("")
    return "\n".join(out)


def _config(
    ctx: StageContext, scenario: Scenario, build_key: str, optimize_key: str
) -> EpuckConfig:
    sched = read_schedule(ctx.store, scenario.name, optimize_key)
    desired = read_desired_trajectory(ctx.store, scenario.name, build_key)
    return _configure(scenario, "")(
        scenario, list(sched["sequence"]), list(sched["times"]), desired
    )


def _configure(
    scenario: Scenario, source: str
) -> Callable[[Scenario, list[str], list[float], SampledTrajectory], EpuckConfig]:
    """The Monte Carlo configuration of the scenario's robot model (its engine's ``config``);
    an :class:`InputError` on ``robot.model`` when the model's engine has none."""
    config = robot_model(scenario).engine.config
    if config is None:
        models = ", ".join(n for n, m in ROBOTS.items() if m.engine.config is not None)
        raise InputError(
            source,
            "robot.model",
            f"the layout design needs an e-puck scenario (or another of: {models})",
        )
    return config


def run_design_stage(
    ctx: StageContext,
    scenario: Scenario,
    build_key: str,
    optimize_key: str,
    req: DesignRequest,
    source: str,
) -> StageResult:
    """Design ``req.markings[0]`` markings for ``scenario`` (skipped when stored)."""
    _configure(scenario, source)
    inputs = {BUILD: build_key, OPTIMIZE: optimize_key}
    params = req.params()
    with claim(ctx, STAGE, scenario.name, inputs, params) as (key, found):
        if found is not None:
            return found
        cfg = _config(ctx, scenario, build_key, optimize_key)
        return _design(ctx, scenario, cfg, req, inputs, params, key)


def _design(
    ctx: StageContext,
    scenario: Scenario,
    cfg: EpuckConfig,
    req: DesignRequest,
    inputs: dict[str, str],
    params: dict[str, Any],
    key: str,
) -> StageResult:
    from ..design.nominal import nominal_path
    from ..plots.design import covariance_figure, history_figure, layout_figure

    k = req.markings[0]
    pose = nominal_path(cfg).pose
    floor = req.floor or default_floor(cfg, pose[:, :2])
    space = layout_space(req, k, floor, cfg, pose)
    ms = cfg.markings
    own = Layout("line", ms.lines, ms.start, ms.direction, ms.length) if ms.kind.size else None
    if own is not None and np.any(ms.kind != 0):
        own = None  # only an all-line layout of the scenario starts the search
    design = run_design(
        cfg,
        space,
        req.filters,
        req.search,
        req.validation,
        scenario=scenario.name,
        scenario_layout=own if own is not None else None,
        progress=ctx.report_progress,
        echo=ctx.echo,
    )
    summary = design_summary(design, req, floor)
    scen_beams = tuple(scenario.beams)
    objective = _objectives(design)
    with ctx.store.open(STAGE, scenario.name, key) as w:
        for f, res in design.searches.items():
            beams = res.layout.beams(prefix="design")
            how = (
                f"Monte Carlo RMS {res.score * 1000:.3f} mm on {req.search.robots} design robots"
                if f in design.sampled
                else f"expected RMS {res.score * 1000:.3f} mm"
            )
            comment = (
                f"{k} {req.kind} marking(s) designed for {scenario.name} with {f}: "
                f"{how} (beamtrack design)"
            )
            w.write_text(f"layout-{f}.toml", layout_toml(beams, comment))
            mine = objective.get((f, "scenario"))
            linear = objective.get((f, designed_label(f)), res.score)
            w.write_figure(
                f"figures/layout-{f}.png",
                layout_figure(
                    beams,
                    scen_beams,
                    design.path.pose,
                    cfg.landmarks,
                    (linear * 1000, None if mine is None else mine * 1000),
                    title=f"designed for {f}",
                ),
            )
            w.write_figure(f"figures/history-{f}.png", history_figure(res.history))
        w.write_json("design.json", summary)
        history = pd.concat(
            [r.history.assign(designed_for=f) for f, r in design.searches.items()],
            ignore_index=True,
        )
        for name, df in (
            ("history", history),
            ("layouts", design.layouts),
            ("paired", design.paired),
            ("ranking", design.ranking),
            ("runs", design.runs),
            ("series", design.series),
        ):
            w.write_bytes(f"{name}.csv", table_bytes(df))
        w.write_figure("figures/covariance.png", covariance_figure(design.series))
        path = ctx.store.commit(w, params=params, inputs=inputs, seed=req.validation.seed)
    return done(ctx, STAGE, scenario.name, key, path)


def _objectives(design: Design) -> dict[tuple[str, str], float]:
    """The objective's score (m) per (filter, layout label) of the validated layouts."""
    t = design.layouts
    return {
        (str(r["condition"]), str(r["layout"])): float(r["objective_m"])
        for r in t.to_dict("records")
    }


def _finite(x: object) -> float | None:
    """``x`` as a float, None when it is not finite (JSON has no NaN: a rank correlation over
    two layouts has no p-value)."""
    v = float(x)  # type: ignore[arg-type]
    return v if math.isfinite(v) else None


def design_summary(design: Design, req: DesignRequest, floor: Box) -> dict[str, Any]:
    """The numbers of ``design.json``: per filter designed for, the objective of its layout and
    of the scenario's under that filter, the search's evaluations, and the paired Monte Carlo
    differences of each designed layout against the scenario's with every filter."""
    objective = _objectives(design)
    paired = design.paired
    scen = paired[paired["against"] == "scenario"] if not paired.empty else paired
    return {
        "markings": req.markings[0],
        "kind": req.kind,
        "filters": list(req.filters),
        "floor": dataclasses.asdict(floor),
        "path_length_m": design.path.length,
        "objective_m": {
            f: {
                "designed": objective.get((f, designed_label(f)), res.score),
                "scenario": objective.get((f, "scenario")),
            }
            for f, res in design.searches.items()
        },
        "search_objective": req.search.objective,
        "sampled_m": {
            f: {"designed": d, "scenario": o, "robots": req.search.robots}
            for f, (d, o) in design.sampled.items()
        },
        "evaluations": {f: res.evaluations for f, res in design.searches.items()},
        "spearman": {
            str(r["condition"]): {
                "rho": _finite(r["spearman"]),
                "p": _finite(r["p_value"]),
                "layouts": int(r["layouts"]),
            }
            for r in design.ranking.to_dict("records")
        },
        "designed_vs_scenario": [
            {
                "designed_for": str(r["designed_for"]),
                "condition": str(r["condition"]),
                "robots": int(r["robots"]),
                "rms_gain_mean_m": float(r["rms_gain_mean_m"]),
                "rms_gain_low_m": float(r["rms_gain_low_m"]),
                "rms_gain_high_m": float(r["rms_gain_high_m"]),
                "excludes_zero": bool(r["excludes_zero"]),
                "rms_gain_median_m": float(r["rms_gain_median_m"]),
                "designed_better": float(r["base_better"]),
            }
            for r in scen.to_dict("records")
        ],
    }


def design_scenario(ctx: StageContext, path: Path, req: DesignRequest) -> list[StageResult]:
    """Build and optimize the scenario at ``path`` (reusing stored artifacts), then design
    each K of ``req`` in this process; the design artifacts in K order."""
    scenario = load_scenario(path)
    _configure(scenario, str(path))
    up = run_through(ctx, path, OPTIMIZE)
    keys = {r.stage: r.key for r in up}
    return [
        run_design_stage(ctx, scenario, keys[BUILD], keys[OPTIMIZE], req.one(k), str(path))
        for k in req.markings
    ]
