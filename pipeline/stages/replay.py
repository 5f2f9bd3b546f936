"""The replay stage: a recorded run through every estimator of its dataset file, against the
motion-capture truth.

Writes ``results/replay/DATASET/KEY/``: ``summary`` (per estimator: position and heading error
after the skip distance and from the first sample, evo's APE and RPE, detections associated,
misassociations, NIS, alarms, final scale ratios), ``per_run_fit`` (the same errors with the
registration fitted on the run itself, a diagnostic), ``ratios`` (the estimators' wheel and axle
ratios against those fitted from the truth), ``errors.csv`` (per estimator and sample: estimate
and errors over time and distance), ``paths.csv`` (truth, aligned odometry and estimates),
``detections.csv``, ``associations.csv``, ``alarms.csv`` (divergence alarms and the kidnappings
they follow), ``recoveries`` (each search of an estimator that recovers, judged against the
truth) and ``kidnap_recoveries`` (per kidnapping and recovering estimator: time and distance to
recover, error after), ``global_localization`` (per global-localization estimator and segment:
distance to converge and stay, error after, false convergences; its compute per step is the
manifest's ``step_ms``, machine-dependent), ``registration.json`` and
``registration_grid.csv``, the truth and every estimate as TUM trajectories
(``trajectories/*.txt``), figures (``figures/*.png``) and ``log.mcap`` for Foxglove. The run
is scored with the registration its ``[calibration]`` declares (fitted on other runs, never on
its own samples). The key covers the resolved dataset file, the SHA-256 of every data file it
reads and of every calibration run's, not where they are.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..artifacts import ArtifactStore, sha256_file
from ..errors import InputError, StageError
from ..io.dataset_file import list_datasets, load_dataset
from ..io.map_image import load_ground_map
from ..io.replay_mcap import replay_log
from ..io.robot_logs import read_log
from ..plots.replay import (
    errors_figure,
    nis_figure,
    paths_figure,
    recovery_figure,
    registration_figure,
)
from ..replay.analysis import CHI2_1_99
from ..replay.dataset_spec import Dataset
from ..replay.detection_tables import associations_table, detections_table
from ..replay.global_localization import global_table, step_times
from ..replay.groundmap import GroundMap
from ..replay.recovery_tables import (
    alarms_table,
    kidnap_recoveries_table,
    kidnaps_table,
    recoveries_table,
)
from ..replay.registration import (
    agreement_grid,
    offset_spread,
    pooled_registration,
    search_grid,
)
from ..replay.registration_tables import registration_grid, registration_record
from ..replay.run import Calibration, ReplayResult, is_global, registration_problem, replay
from ..replay.summary_tables import per_run_fit_table, ratios_table, summary_table
from ..replay.trajectory_tables import errors_table, paths_table, tum_files
from . import names
from .context import StageContext, StageResult, claim, done
from .tables import read_table, table_bytes, write_table

STAGE = names.REPLAY
#: How the replay runs its estimators (recorded in its parameters): one recorded run, one step
#: at a time (:mod:`pipeline.replay.estimator`).
METHOD = "single-run"

REPLAY_TABLES: tuple[str, ...] = (
    "summary",
    "per_run_fit",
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
    "global_localization",
)
"""The table stems a replay artifact may hold (``<stem>.csv``)."""
TUM_DIR = "trajectories"
"""Folder of the artifact holding the TUM trajectory files (``truth.txt``, ``ESTIMATOR.txt``)."""
OPTIONAL_TABLES = frozenset({"kidnaps", "recoveries", "kidnap_recoveries", "global_localization"})
"""Tables written only when the run has kidnappings / recovering / global estimators."""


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


def _portable(ds: Dataset) -> dict[str, Any]:
    """The resolved dataset with every path reduced to its name."""
    d = ds.to_dict()
    d["source"] = Path(ds.source).name
    d["log"]["path"] = Path(ds.log.path).name
    d["map"]["path"] = Path(ds.map.path).name
    d["calibration"]["runs"] = [Path(r).stem for r in ds.calibration.runs]
    return d


def _data_sha256(ds: Dataset) -> dict[str, str]:
    return {f"{f.parent.name}/{f.name}": sha256_file(f) for f in data_files(ds)}


def replay_params(ds: Dataset) -> dict[str, Any]:
    """The stage's parameters: the resolved dataset with paths reduced to their names, the
    SHA-256 of every data file (so moving the checkout keeps the key, editing data changes
    it), and of each calibration run what its registration reads (log, map, robot, sensor)
    with the SHA-256 of its data files."""
    calibration = {}
    for f in ds.calibration_runs():
        other = load_dataset(f)
        d = _portable(other)
        calibration[Path(f).stem] = {
            **{k: d[k] for k in ("log", "map", "robot", "sensor")},
            "data_sha256": _data_sha256(other),
        }
    return {
        "method": METHOD,
        "dataset": _portable(ds),
        "data_sha256": _data_sha256(ds),
        "calibration_runs": calibration,
    }


def _ground_map(ds: Dataset) -> GroundMap:
    return load_ground_map(
        ds.map.path, resolution=ds.map.resolution, cell=ds.map.cell, white_above=ds.map.white_above
    )


_GRIDS: dict[tuple[str, str, bytes, bytes], np.ndarray] = {}
"""Agreement grids of calibration runs already computed in this process, by dataset file,
the hash of its data, and the grid searched."""


def _calibration_grid(file: str, offsets: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """The agreement grid of the calibration run ``file`` (a dataset file) over ``lags`` and
    ``offsets × offsets`` (kept for the process: every run of a set-up uses the others)."""
    ds = load_dataset(file)
    digest = json.dumps(_data_sha256(ds), sort_keys=True)
    key = (file, digest, offsets.tobytes(), lags.tobytes())
    if key not in _GRIDS:
        problem = registration_problem(ds, read_log(ds.log), _ground_map(ds))
        _GRIDS[key] = agreement_grid(problem, offsets, lags)
    return _GRIDS[key]


def calibration_of(ds: Dataset) -> Calibration:
    """The registration ``ds`` is scored with (its ``[calibration]``): the declared offset and
    lag, or the pooled fit (:func:`~pipeline.replay.registration.pooled_registration`) over
    its calibration runs on the offsets of its ``[registration]`` and the calibration's
    lags."""
    cal = ds.calibration
    if cal.method == "fixed":
        return Calibration("fixed", np.array(cal.offset, dtype=float), cal.lag)
    offsets, lags = search_grid(ds.registration, cal.lag_min, cal.lag_max)
    runs = ds.calibration_runs()
    grids = [_calibration_grid(f, offsets, lags) for f in runs]
    offset, lag, agreement = pooled_registration(grids, offsets, lags)
    spread = offset_spread(grids, offsets, lags, lag)
    return Calibration(
        cal.method, offset, lag, tuple(Path(f).stem for f in runs), agreement, spread
    )


def run_replay(ctx: StageContext, ds: Dataset) -> StageResult:
    """Replay one dataset (skipped when its artifact exists)."""
    params = replay_params(ds)
    with claim(ctx, STAGE, ds.name, {}, params) as (key, found):
        if found:
            return found
        calibration = calibration_of(ds)
        result = replay(ds, read_log(ds.log), _ground_map(ds), calibration)
        with ctx.store.open(STAGE, ds.name, key) as w:
            write_replay(w, result)
            # CPU time per step: machine-dependent, so in the manifest, not a table
            path = ctx.store.commit(
                w, params=params, inputs={}, extra={"step_ms": step_times(result)}
            )
        return done(ctx, STAGE, ds.name, key, path)


def run_replays(ctx: StageContext, datasets_dir: Path) -> list[StageResult]:
    """Replay every dataset file of ``datasets_dir`` (all validated first)."""
    files = list_datasets(datasets_dir)
    if not files:
        raise InputError(str(datasets_dir), "<dir>", "no dataset files (*.toml) found")
    sets = [load_dataset(f) for f in files]
    return [run_replay(ctx, ds) for ds in sets]


def write_replay(w: Any, r: ReplayResult) -> None:
    """Write every table, figure and the MCAP log of a replay into the artifact ``w``."""
    recovering = any(c.recovery is not None for c in r.dataset.estimators)
    write_table(w, "summary", summary_table(r))
    write_table(w, "per_run_fit", per_run_fit_table(r))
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
    if recovering:
        write_table(w, "recoveries", recoveries)
        write_table(w, "kidnap_recoveries", kidnap_recoveries_table(r))
    if any(is_global(c) for c in r.dataset.estimators):
        write_table(w, "global_localization", global_table(r))  # with the trackers beside
    w.write_bytes("registration_grid.csv", table_bytes(registration_grid(r)))
    w.write_json("registration.json", registration_record(r))
    for name, text in tum_files(r).items():
        w.write_bytes(f"{TUM_DIR}/{name}", text)
    figs = replay_figures(
        r, errors=errors, paths=paths, assoc=assoc, alarms=alarms, recoveries=recoveries
    )
    for name, fig in figs.items():
        w.write_figure(f"figures/{name}", fig)
        plt.close(fig)
    w.write_bytes("log.mcap", replay_log(r))


def replay_figures(
    r: ReplayResult,
    *,
    errors: pd.DataFrame,
    paths: pd.DataFrame,
    assoc: pd.DataFrame,
    alarms: pd.DataFrame,
    recoveries: pd.DataFrame,
) -> dict[str, Figure]:
    """The replay's figures by file name, drawn from its tables: errors, paths and
    registration always, NIS with beam updates, recovery with a recovering estimator."""
    ds = r.dataset
    reg = r.per_run
    kid = r.kidnap_times
    ev = ds.evaluation
    a = int(np.nonzero(reg.lags == reg.lag)[0][0])
    figs = {
        "errors.png": errors_figure(ds.name, errors, ev.goal, ev.skip_distance, kid),
        "paths.png": paths_figure(
            f"{ds.name}: truth, odometry and estimates"
            + (" (up to the first kidnapping)" if kid else ""),
            r.gmap.white,
            r.gmap.cell,
            -r.calibration.offset,
            paths,
            kid[0][0] if kid else None,
        ),
        "registration.png": registration_figure(
            f"{ds.name}: agreement at lag {reg.lag} (per-run best {reg.agreement:.3f}, "
            f"scored {r.calibration.method} {r.agreement:.3f} at lag {r.calibration.lag})",
            reg.offsets,
            reg.grid[a],
            (float(reg.offset[0]), float(reg.offset[1])),
            (float(r.calibration.offset[0]), float(r.calibration.offset[1])),
        ),
    }
    if len(assoc):
        figs["nis.png"] = nis_figure(ds.name, assoc, CHI2_1_99, alarms, kid)
    if any(c.recovery is not None for c in ds.estimators):
        figs["recovery.png"] = recovery_figure(ds.name, errors, recoveries, ev.goal, kid)
    return figs
