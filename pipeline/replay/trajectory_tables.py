"""The trajectories of a replay (:class:`~pipeline.replay.run.ReplayResult` in, DataFrames or
files out): the TUM files, and per sample the estimates with their errors and the paths of truth,
aligned odometry and estimates. The replay stage writes them (:mod:`pipeline.stages.replay`)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .run import ReplayResult
from .tum import tum_text


def tum_files(r: ReplayResult) -> dict[str, bytes]:
    """The TUM trajectory files of a replay by file name: ``truth.txt`` and one
    ``ESTIMATOR.txt`` per estimator, every sample (:func:`~.tum.tum_text`)."""
    assert r.log.truth is not None
    out = {"truth.txt": tum_text(r.log.t, r.log.truth)}
    for e in r.estimators:
        out[f"{e.run.name}.txt"] = tum_text(r.log.t, e.run.states)
    return out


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
    for e in r.beam_estimators:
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
