"""The replay stage: a recorded run through every estimator of its dataset file, against the
motion-capture truth.

Writes ``results/replay/DATASET/KEY/``: ``summary`` (per estimator: position and heading error
after the skip distance and over the run, detections associated, misassociations, NIS,
alarms, final scale ratios), ``ratios`` (the estimators' wheel and axle ratios against those
fitted from the truth), ``errors.csv`` (per estimator and sample: estimate and errors over
time and distance), ``paths.csv`` (truth, aligned odometry and estimates), ``detections.csv``,
``associations.csv``, ``alarms.csv`` (divergence alarms and the kidnappings they follow),
``recoveries`` (each search of an estimator that recovers, judged against the truth) and
``kidnap_recoveries`` (per kidnapping and recovering estimator: time and distance to recover,
error after), ``registration.json`` and ``registration_grid.csv``, figures
(``figures/*.png``) and ``log.mcap`` for Foxglove. The key covers the resolved dataset file and
the SHA-256 of every data file it reads, not where they are.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..artifacts import ArtifactStore, sha256_file
from ..errors import InputError, StageError
from ..plots.replay import (
    errors_figure,
    nis_figure,
    paths_figure,
    recovery_figure,
    registration_figure,
)
from ..replay.analysis import CHI2_1_99
from ..replay.dataset import Dataset, list_datasets, load_dataset
from ..replay.engine import STATUS_CODES
from ..replay.groundmap import load_ground_map
from ..replay.log import read_log
from ..replay.mcap_out import map_scene, write_replay_log
from ..replay.run import ReplayResult, replay
from .context import StageContext, StageResult, claim, done
from .tables import read_table, table_bytes, write_table

STAGE = "replay"
ENGINE = "replay-single-run"
STATUS_NAMES = {v: k for k, v in STATUS_CODES.items()}

REPLAY_TABLES: tuple[str, ...] = (
    "summary",
    "ratios",
    "errors",
    "paths",
    "detections",
    "associations",
    "alarms",
    "kidnaps",
    "recoveries",
    "kidnap_recoveries",
    "registration_grid",
)
"""The table stems a replay artifact may hold (``<stem>.csv``)."""
OPTIONAL_TABLES = frozenset({"kidnaps", "recoveries", "kidnap_recoveries"})
"""Tables written only when the run has kidnappings / recovering estimators."""


def read_replay_table(
    store: ArtifactStore, dataset: str, key: str, table: str
) -> pd.DataFrame | None:
    """A table of the replay artifact ``replay/DATASET/KEY`` (``table``: a stem of
    :data:`REPLAY_TABLES`, no ``.csv``), read as written; ``None`` when an optional table
    (kidnappings, recoveries) was not written. ``ValueError`` for an unknown stem."""
    if table not in REPLAY_TABLES:
        raise ValueError(f"unknown replay table {table!r} (one of {', '.join(REPLAY_TABLES)})")
    path = store.directory(STAGE, dataset, key) / f"{table}.csv"
    if table in OPTIONAL_TABLES and not path.is_file():
        return None
    return read_table(path)


def read_registration(store: ArtifactStore, dataset: str, key: str) -> dict[str, Any]:
    """``registration.json`` of the replay artifact ``replay/DATASET/KEY`` (the map offset,
    lag, agreement, initial pose, and the share of detections the truth explains)."""
    d = store.directory(STAGE, dataset, key)
    try:
        record: dict[str, Any] = json.loads((d / "registration.json").read_text())
    except (OSError, ValueError) as exc:
        raise StageError(f"{d}: cannot read registration.json: {exc}") from None
    return record


def data_files(ds: Dataset) -> list[Path]:
    """Every file the replay of ``ds`` reads (log files and the map)."""
    p = Path(ds.log.path)
    files = sorted(x for x in p.iterdir() if x.is_file()) if p.is_dir() else [p]
    return [*files, Path(ds.map.path)]


def replay_params(ds: Dataset) -> dict[str, Any]:
    """The stage's parameters: the resolved dataset with paths reduced to their names, and the
    SHA-256 of every data file (so moving the checkout keeps the key, editing data changes
    it)."""
    d = ds.to_dict()
    d["source"] = Path(ds.source).name
    d["log"]["path"] = Path(ds.log.path).name
    d["map"]["path"] = Path(ds.map.path).name
    return {
        "engine": ENGINE,
        "dataset": d,
        "data_sha256": {f"{f.parent.name}/{f.name}": sha256_file(f) for f in data_files(ds)},
    }


def run_replay(ctx: StageContext, ds: Dataset) -> StageResult:
    """Replay one dataset (skipped when its artifact exists)."""
    params = replay_params(ds)
    with claim(ctx, STAGE, ds.name, {}, params) as (key, found):
        if found:
            return found
        log = read_log(ds.log)
        gmap = load_ground_map(ds.map.path, ds.map.resolution, ds.map.cell, ds.map.white_above)
        result = replay(ds, log, gmap)
        with ctx.store.open(STAGE, ds.name, key) as w:
            write_replay(w, result)
            path = ctx.store.commit(w, params=params, inputs={})
        return done(ctx, STAGE, ds.name, key, path)


def run_replays(ctx: StageContext, datasets_dir: Path) -> list[StageResult]:
    """Replay every dataset file of ``datasets_dir`` (all validated first)."""
    files = list_datasets(datasets_dir)
    if not files:
        raise InputError(str(datasets_dir), "<dir>", "no dataset files (*.toml) found")
    sets = [load_dataset(f) for f in files]
    return [run_replay(ctx, ds) for ds in sets]


# ---------------------------------------------------------------------- tables
def summary_table(r: ReplayResult) -> pd.DataFrame:
    """One row per estimator (see the module docstring)."""
    n_det = len(r.detections)
    judged_distance = (
        float(r.distance[r.judged].max() - r.distance[r.judged].min()) if r.judged.any() else 0.0
    )
    rows = []
    for e in r.estimators:
        a, wh = e.after, e.whole
        used = e.run.kind != "odometry"
        final = e.run.states[-1]
        rows.append(
            {
                "dataset": r.dataset.name,
                "estimator": e.run.name,
                "kind": e.run.kind,
                "judged_m": judged_distance,
                "position_rms_m": a.position_rms,
                "position_max_m": a.position_max,
                "position_final_m": a.position_final,
                "heading_rms_deg": float(np.degrees(a.heading_rms)),
                "heading_final_deg": float(np.degrees(a.heading_final)),
                "within_goal": a.fraction_within_goal,
                "goal_reached": bool(a.position_max <= r.dataset.evaluation.goal),
                "whole_position_rms_m": wh.position_rms,
                "whole_position_max_m": wh.position_max,
                "detections": n_det,
                "associated": e.accepted if used else 0,
                "fraction_associated": e.accepted / n_det if used and n_det else float("nan"),
                "no_candidate": e.no_candidate,
                "ambiguous": e.ambiguous,
                "misassociated": e.misassociated,
                "unexplained_associated": e.unexplained_accepted,
                "nis_mean": e.nis_mean,
                "nis_above_95": e.nis_above_95,
                "alarms": len(e.alarms),
                "recoveries": sum(1 for o in e.recoveries if np.isfinite(o.handback_time)),
                "false_recoveries": sum(1 for o in e.recoveries if o.false),
                "k_l": float(final[3]) if final.shape[0] == 6 else float("nan"),
                "k_r": float(final[4]) if final.shape[0] == 6 else float("nan"),
                "k_b": float(final[5]) if final.shape[0] == 6 else float("nan"),
            }
        )
    return pd.DataFrame(rows)


def ratios_table(r: ReplayResult) -> pd.DataFrame:
    """The wheel and axle ratios: fitted from the truth, and each self-calibrating
    estimator's final estimate with its standard deviation."""
    f = r.ratios
    rows: list[dict[str, Any]] = [
        {
            "dataset": r.dataset.name,
            "source": "fitted-from-truth",
            "k_l": f.k_l,
            "k_r": f.k_r,
            "k_b": f.k_b,
            "k_l_sigma": f.sigma[0],
            "k_r_sigma": f.sigma[1],
            "k_b_sigma": f.sigma[2],
            "window_rms_m": f.rms_fitted,
            "window_rms_nominal_m": f.rms_nominal,
        }
    ]
    for e in r.estimators:
        if e.run.states.shape[1] != 6:
            continue
        s, v = e.run.states[-1], e.run.variances[-1]
        rows.append(
            {
                "dataset": r.dataset.name,
                "source": e.run.name,
                "k_l": float(s[3]),
                "k_r": float(s[4]),
                "k_b": float(s[5]),
                "k_l_sigma": float(np.sqrt(v[3])),
                "k_r_sigma": float(np.sqrt(v[4])),
                "k_b_sigma": float(np.sqrt(v[5])),
                "window_rms_m": float("nan"),
                "window_rms_nominal_m": float("nan"),
            }
        )
    return pd.DataFrame(rows)


def errors_table(r: ReplayResult) -> pd.DataFrame:
    """Per estimator and sample: time, distance, estimate, position and heading error."""
    parts = []
    for e in r.estimators:
        s = e.run.states
        parts.append(
            pd.DataFrame(
                {
                    "estimator": e.run.name,
                    "kind": e.run.kind,
                    "t": r.log.t,
                    "distance": r.distance,
                    "x": s[:, 0],
                    "y": s[:, 1],
                    "theta": s[:, 2],
                    "position_error": e.position_error,
                    "heading_error": e.heading_error,
                    "position_sigma": np.sqrt(e.run.variances[:, 0] + e.run.variances[:, 1]),
                    "searching": e.run.searching
                    if e.run.searching is not None
                    else np.zeros(len(r.log.t), dtype=bool),
                }
            )
        )
    return pd.concat(parts, ignore_index=True)


def paths_table(r: ReplayResult) -> pd.DataFrame:
    """Truth, aligned odometry and estimates (every sample)."""
    assert r.log.truth is not None
    t = r.log.t
    parts = [
        pd.DataFrame(
            {
                "source": "truth",
                "kind": "truth",
                "t": t,
                "x": r.log.truth[:, 0],
                "y": r.log.truth[:, 1],
            }
        ),
        pd.DataFrame(
            {
                "source": "odometry (aligned)",
                "kind": "odometry-raw",
                "t": t,
                "x": r.odometry_world[:, 0],
                "y": r.odometry_world[:, 1],
            }
        ),
    ]
    for e in r.estimators:
        if e.run.kind == "odometry":
            continue
        parts.append(
            pd.DataFrame(
                {
                    "source": e.run.name,
                    "kind": e.run.kind,
                    "t": t,
                    "x": e.run.states[:, 0],
                    "y": e.run.states[:, 1],
                }
            )
        )
    return pd.concat(parts, ignore_index=True)


def detections_table(r: ReplayResult) -> pd.DataFrame:
    """Each detection: times, sensor, colour entered, the segment the truth says it crossed."""
    d = r.detections
    p0, p1 = r.segments_world
    seg = r.true_segment
    has = seg >= 0
    return pd.DataFrame(
        {
            "detection": np.arange(len(d)),
            "sensor_time": d.time,
            "time": r.det_time,
            "sensor": d.sensor,
            "entered": np.where(d.white, "white", "black"),
            "true_segment": seg,
            "true_distance_m": r.true_distance,
            "true_x0": np.where(has, p0[np.maximum(seg, 0), 0], np.nan),
            "true_y0": np.where(has, p0[np.maximum(seg, 0), 1], np.nan),
            "true_x1": np.where(has, p1[np.maximum(seg, 0), 0], np.nan),
            "true_y1": np.where(has, p1[np.maximum(seg, 0), 1], np.nan),
        }
    )


def associations_table(r: ReplayResult) -> pd.DataFrame:
    """Per estimator with beam updates and detection: status, segment, χ², innovation, NIS."""
    parts = []
    for e in r.estimators:
        if e.run.kind == "odometry":
            continue
        parts.append(
            pd.DataFrame(
                {
                    "estimator": e.run.name,
                    "kind": e.run.kind,
                    "detection": np.arange(len(r.det_time)),
                    "time": r.det_time,
                    "status": [STATUS_NAMES[int(c)] for c in e.run.status],
                    "segment": e.run.segment,
                    "true_segment": r.true_segment,
                    "d2": np.where(np.isfinite(e.run.d2), e.run.d2, np.nan),
                    "innovation": e.run.innovation,
                    "innovation_var": e.run.innovation_var,
                    "nis": e.run.nis,
                }
            )
        )
    cols = [
        "estimator",
        "kind",
        "detection",
        "time",
        "status",
        "segment",
        "true_segment",
        "d2",
        "innovation",
        "innovation_var",
        "nis",
    ]
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)


def alarms_table(r: ReplayResult) -> pd.DataFrame:
    """Divergence alarms per estimator, each with the kidnapping it follows (if one ended
    within 30 s before it or is under way) and the delay from the kidnapping's start."""
    t = r.log.t
    kid = [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in r.kidnaps]
    rows = []
    for e in r.estimators:
        for at in e.alarms:
            follows = [k for k, (a, b) in enumerate(kid) if a <= at <= b + 30.0]
            k = follows[-1] if follows else -1
            rows.append(
                {
                    "estimator": e.run.name,
                    "time": at,
                    "kidnap": k,
                    "kidnap_start": kid[k][0] if k >= 0 else float("nan"),
                    "delay_s": at - kid[k][0] if k >= 0 else float("nan"),
                }
            )
    return pd.DataFrame(rows, columns=["estimator", "time", "kidnap", "kidnap_start", "delay_s"])


def kidnaps_table(r: ReplayResult) -> pd.DataFrame:
    """The kidnappings (truth faster than the dataset's kidnap speed) and, per estimator with
    beam updates, the first alarm after each one's start (within 30 s) and its delay."""
    t = r.log.t
    alarms = alarms_table(r)
    rows = []
    for k, (a, b) in enumerate(r.kidnaps):
        assert r.log.truth is not None
        jump = float(np.hypot(*(r.log.truth[min(b, len(t) - 1), :2] - r.log.truth[a, :2])))
        row: dict[str, Any] = {
            "kidnap": k,
            "start_s": float(t[a]),
            "end_s": float(t[min(b, len(t) - 1)]),
            "moved_m": jump,
        }
        for e in r.estimators:
            if e.run.kind == "odometry":
                continue
            sel = alarms[(alarms["estimator"] == e.run.name) & (alarms["kidnap"] == k)]
            row[f"{e.run.name}_delay_s"] = float(sel["delay_s"].min()) if len(sel) else float("nan")
        rows.append(row)
    return pd.DataFrame(rows)


RECOVERY_COLUMNS = [
    "estimator",
    "alarm_time",
    "handback_time",
    "search_s",
    "travelled_m",
    "detections",
    "particles",
    "restarts",
    "position_error_m",
    "heading_error_deg",
    "nees",
    "false",
    "kidnap",
]


def recoveries_table(r: ReplayResult) -> pd.DataFrame:
    """Every search of every recovering estimator: its alarm, hand-back, duration, the
    distance the truth travelled meanwhile, the detections and particles it ended with, its
    restarts, and the pose handed back against the truth (error, NEES, false or not)."""
    rows = []
    for e in r.estimators:
        for o, ev in zip(e.recoveries, e.run.recoveries, strict=True):
            rows.append(
                {
                    "estimator": e.run.name,
                    "alarm_time": o.alarm_time,
                    "handback_time": o.handback_time,
                    "search_s": o.search_time,
                    "travelled_m": o.travelled,
                    "detections": o.detections,
                    "particles": o.particles,
                    "restarts": ev.restarts,
                    "position_error_m": o.position_error,
                    "heading_error_deg": float(np.degrees(o.heading_error)),
                    "nees": o.nees,
                    "false": o.false,
                    "kidnap": o.kidnap,
                }
            )
    return pd.DataFrame(rows, columns=RECOVERY_COLUMNS)


KIDNAP_RECOVERY_COLUMNS = [
    "estimator",
    "kidnap",
    "put_down_s",
    "alarm_delay_s",
    "time_to_recover_s",
    "distance_to_recover_m",
    "false_before",
    "error_at_recovery_m",
    "after_rms_m",
    "after_max_m",
    "after_within_goal",
]


def kidnap_recoveries_table(r: ReplayResult) -> pd.DataFrame:
    """Per recovering estimator and kidnapping: the first alarm after it started, the first
    hand-back after the put-down that was not false (time and truth distance from the
    put-down), false ones before it, and the error from it to the next kidnapping."""
    rows = []
    for e in r.estimators:
        for k in e.kidnap_recoveries:
            rows.append(
                {
                    "estimator": e.run.name,
                    "kidnap": k.kidnap,
                    "put_down_s": k.put_down,
                    "alarm_delay_s": k.alarm_delay,
                    "time_to_recover_s": k.time_to_recover,
                    "distance_to_recover_m": k.distance_to_recover,
                    "false_before": k.false_before,
                    "error_at_recovery_m": k.error_at_recovery,
                    "after_rms_m": k.after_rms,
                    "after_max_m": k.after_max,
                    "after_within_goal": k.after_within_goal,
                }
            )
    return pd.DataFrame(rows, columns=KIDNAP_RECOVERY_COLUMNS)


def black_cells(r: ReplayResult) -> np.ndarray:
    """Lower-left corners (world frame, m) of the map's black cells."""
    ii, jj = np.nonzero(~r.gmap.white)
    return np.column_stack([ii, jj]) * r.gmap.cell - r.registration.offset


def write_replay(w: Any, r: ReplayResult) -> None:
    """Write every table, figure and the MCAP log of a replay into the artifact ``w``."""
    ds = r.dataset
    reg = r.registration
    t = r.log.t
    write_table(w, "summary", summary_table(r))
    write_table(w, "ratios", ratios_table(r))
    errors = errors_table(r)
    w.write_bytes("errors.csv", table_bytes(errors))
    paths = paths_table(r)
    w.write_bytes("paths.csv", table_bytes(paths))
    w.write_bytes("detections.csv", table_bytes(detections_table(r)))
    assoc = associations_table(r)
    w.write_bytes("associations.csv", table_bytes(assoc))
    alarms = alarms_table(r)
    w.write_bytes("alarms.csv", table_bytes(alarms))
    if r.kidnaps:
        write_table(w, "kidnaps", kidnaps_table(r))
    recoveries = recoveries_table(r)
    if any(c.recovery is not None for c in ds.estimators):
        write_table(w, "recoveries", recoveries)
        write_table(w, "kidnap_recoveries", kidnap_recoveries_table(r))
    a = int(np.nonzero(reg.lags == reg.lag)[0][0])
    grid = pd.DataFrame(
        [
            {
                "lag": int(lag),
                "dx": float(dx),
                "dy": float(dy),
                "agreement": float(reg.grid[i, b, c]),
            }
            for i, lag in enumerate(reg.lags)
            for b, dx in enumerate(reg.offsets)
            for c, dy in enumerate(reg.offsets)
        ]
    )
    w.write_bytes("registration_grid.csv", table_bytes(grid))
    w.write_json(
        "registration.json",
        {
            "method": "grid search maximizing agreement of thresholded sensors with the map",
            "offset_m": [float(reg.offset[0]), float(reg.offset[1])],
            "lag_samples": reg.lag,
            "agreement": reg.agreement,
            "agreement_unregistered": reg.agreement_unregistered,
            "grid_step_m": ds.registration.step,
            "max_offset_m": ds.registration.max_offset,
            "lags_searched": [int(x) for x in reg.lags],
            "initial_pose": [float(x) for x in r.start],
            "detections_explained_by_truth": float(np.mean(r.true_segment >= 0))
            if len(r.true_segment)
            else float("nan"),
        },
    )
    kid = [(float(t[a0]), float(t[min(b0, len(t) - 1)])) for a0, b0 in r.kidnaps]
    ev = ds.evaluation
    figs = {
        "errors.png": errors_figure(ds.name, errors, ev.goal, ev.skip_distance, kid),
        "paths.png": paths_figure(
            f"{ds.name}: truth, odometry and estimates"
            + (" (up to the first kidnapping)" if kid else ""),
            r.gmap.white,
            r.gmap.cell,
            -r.registration.offset,
            paths,
            kid[0][0] if kid else None,
        ),
        "registration.png": registration_figure(
            f"{ds.name}: agreement at lag {reg.lag} (best {reg.agreement:.3f})",
            reg.offsets,
            reg.grid[a],
            (float(reg.offset[0]), float(reg.offset[1])),
        ),
    }
    if len(assoc):
        figs["nis.png"] = nis_figure(ds.name, assoc, CHI2_1_99, alarms, kid)
    if any(c.recovery is not None for c in ds.estimators):
        figs["recovery.png"] = recovery_figure(ds.name, errors, recoveries, ev.goal, kid)
    for name, fig in figs.items():
        w.write_figure(f"figures/{name}", fig)
        plt.close(fig)
    w.write_bytes("log.mcap", replay_log(r))


def replay_log(r: ReplayResult) -> bytes:
    """The MCAP log of a replay (see :mod:`pipeline.replay.mcap_out`)."""
    assert r.log.truth is not None
    stamps = r.log.stamps
    det = r.detections
    texts = []
    for i in range(len(det)):
        seg = int(r.true_segment[i])
        text = f"sensor {int(det.sensor[i])} entered {'white' if det.white[i] else 'black'}" + (
            f"; truth: segment {seg}" if seg >= 0 else "; truth: no segment within 1 cm"
        )
        for e in r.estimators:
            if e.run.kind != "odometry":
                text += f"; {e.run.name}: {STATUS_NAMES[int(e.run.status[i])]}"
                if e.run.segment[i] >= 0:
                    text += f" {int(e.run.segment[i])}"
        texts.append((max(0, round(float(r.det_time[i]) * 1e9)), text))
    for e in r.estimators:
        for o in e.recoveries:
            texts.append(
                (max(0, round(o.alarm_time * 1e9)), f"{e.run.name}: alarm, global search starts")
            )
            if np.isfinite(o.handback_time):
                texts.append(
                    (
                        max(0, round(o.handback_time * 1e9)),
                        f"{e.run.name}: recovered pose taken after {o.search_time:.1f} s "
                        f"({o.detections} detections); truth error {o.position_error * 100:.1f} cm"
                        + (" (false recovery)" if o.false else ""),
                    )
                )
    texts.sort(key=lambda x: x[0])
    innovations = {
        e.run.name: [
            (
                max(0, round(float(r.det_time[i]) * 1e9)),
                float(e.run.innovation[i]),
                float(e.run.innovation_var[i]),
            )
            for i in np.nonzero(np.isfinite(e.run.innovation))[0]
        ]
        for e in r.estimators
        if e.run.kind != "odometry"
    }
    p0, p1 = r.segments_world
    return write_replay_log(
        stamps,
        r.log.truth,
        r.odometry_world,
        {e.run.name: e.run.states for e in r.estimators},
        {e.run.name: (e.position_error, e.heading_error) for e in r.estimators},
        r.distance,
        texts,
        innovations,
        map_scene(black_cells(r), r.gmap.cell, p0, p1),
    )
