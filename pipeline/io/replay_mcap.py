"""The replay's MCAP log for Foxglove: truth, odometry and every estimate as poses, the map
(black cells and beam segments) as a scene, detections as log lines, errors and NIS as plots.

JSON messages with JSON Schemas named after the ``foxglove.*`` schemas, timestamps the log's
time in integer nanoseconds, a fixed library string: equal replays give equal bytes
(:mod:`pipeline.io.mcap_json`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..replay.estimator_records import STATUS_NAMES
from ..replay.registration_tables import black_cells
from ..replay.run import ReplayResult
from .mcap_json import (
    JsonMcapWriter,
    log_line,
    numbers_schema,
    pose_in_frame,
    pose_msg,
    scene_entity,
    scene_line,
    time_msg,
)
from .mcap_log import SCHEMAS

Array = NDArray[np.float64]

REPLAY_SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.PoseInFrame": SCHEMAS["foxglove.PoseInFrame"],
    "foxglove.SceneUpdate": SCHEMAS["foxglove.SceneUpdate"],
    "foxglove.Log": SCHEMAS["foxglove.Log"],
    "beamtrack.ReplayErrors": numbers_schema(
        "beamtrack.ReplayErrors", ("position_error", "heading_error", "distance")
    ),
    "beamtrack.Innovation": numbers_schema(
        "beamtrack.Innovation", ("innovation", "variance", "nis")
    ),
}


def map_scene(black_cells: Array, cell: float, p0: Array, p1: Array) -> dict[str, Any]:
    """A SceneUpdate: each black cell (its lower-left corner, world frame, m) as a flat cube,
    every beam segment as one line list (red)."""
    cubes = [
        {
            "pose": pose_msg(x + cell / 2, y + cell / 2, 0.0),
            "size": {"x": float(cell), "y": float(cell), "z": 0.001},
            "color": {"r": 0.15, "g": 0.15, "b": 0.15, "a": 1.0},
        }
        for x, y in black_cells
    ]
    pts: list[dict[str, float]] = []
    for a, b in zip(p0, p1, strict=True):
        pts.append({"x": float(a[0]), "y": float(a[1]), "z": 0.002})
        pts.append({"x": float(b[0]), "y": float(b[1]), "z": 0.002})
    line = scene_line(2, pts, 0.001, {"r": 0.8, "g": 0.1, "b": 0.1, "a": 1.0})
    return {
        "deletions": [],
        "entities": [
            scene_entity("map/cells", cubes=cubes),
            scene_entity("map/beams", lines=[line]),
        ],
    }


def replay_topics(estimates: dict[str, Array], innovations: dict[str, Any]) -> dict[str, str]:
    """Topic → schema name of a replay log: the map, truth, odometry, detections, and per
    estimator its pose, its errors and (with beam updates) its innovations."""
    topics: dict[str, str] = {
        "/map": "foxglove.SceneUpdate",
        "/robot/truth": "foxglove.PoseInFrame",
        "/robot/odometry": "foxglove.PoseInFrame",
        "/detections": "foxglove.Log",
    }
    for name in estimates:
        topics[f"/estimate/{name}"] = "foxglove.PoseInFrame"
        topics[f"/errors/{name}"] = "beamtrack.ReplayErrors"
        if name in innovations:
            topics[f"/innovation/{name}"] = "beamtrack.Innovation"
    return topics


def _put_sample(
    w: JsonMcapWriter,
    ns: int,
    k: int,
    poses: dict[str, Array],
    estimates: dict[str, Array],
    errors: dict[str, tuple[Array, Array]],
    distance: Array,
) -> None:
    """Sample ``k``: the poses (``poses``: topic → (n, ≥3) truth and odometry), each
    estimate and its errors."""
    for topic, states in poses.items():
        p = states[k]
        w.put(topic, ns, pose_in_frame(ns, p[0], p[1], p[2]))
    for est, states in estimates.items():
        p = states[k]
        w.put(f"/estimate/{est}", ns, pose_in_frame(ns, p[0], p[1], p[2]))
        pe, he = errors[est]
        w.put(
            f"/errors/{est}",
            ns,
            {
                "timestamp": time_msg(ns),
                "position_error": float(pe[k]),
                "heading_error": float(he[k]),
                "distance": float(distance[k]),
            },
        )


def _innovation_msg(ns: int, nu: float, var: float) -> dict[str, Any]:
    return {
        "timestamp": time_msg(ns),
        "innovation": float(nu),
        "variance": float(var),
        "nis": float(nu * nu / var),
    }


def write_replay_log(
    stamps: NDArray[np.int64],
    truth: Array,
    odometry: Array,
    estimates: dict[str, Array],
    errors: dict[str, tuple[Array, Array]],
    distance: Array,
    detections: list[tuple[int, str]],
    innovations: dict[str, list[tuple[int, float, float]]],
    scene: dict[str, Any],
) -> bytes:
    """One replay as MCAP bytes.

    Parameters
    ----------
    stamps
        (n,) sample times (ns).
    truth, odometry
        (n, 3) poses (world frame; the odometry aligned to the truth at the start).
    estimates
        Estimator name → (n, ≥3) states.
    errors
        Estimator name → (position error (n,) m, heading error (n,) rad).
    distance
        (n,) distance travelled (m).
    detections
        ``(time ns, text)`` per detection, in time order.
    innovations
        Estimator name → ``(time ns, innovation m, variance m²)`` per accepted update.
    scene
        The map scene (:func:`map_scene`).
    """
    w = JsonMcapWriter(REPLAY_SCHEMAS, replay_topics(estimates, innovations))
    w.put("/map", int(stamps[0]), scene)
    events: list[tuple[int, int, str, Any]] = [(int(ns), 0, "", k) for k, ns in enumerate(stamps)]
    events += [(ns, 1, "/detections", text) for ns, text in detections]
    for name, rows in innovations.items():
        events += [(ns, 2, name, (nu, var)) for ns, nu, var in rows]
    events.sort(key=lambda e: (e[0], e[1], e[2]))
    poses = {"/robot/truth": truth, "/robot/odometry": odometry}
    for ns, kind, name, item in events:
        if kind == 0:
            _put_sample(w, ns, int(item), poses, estimates, errors, distance)
        elif kind == 1:
            w.put("/detections", ns, log_line(ns, str(item)))
        else:
            w.put(f"/innovation/{name}", ns, _innovation_msg(ns, *item))
    return w.finish()


def _ns(seconds: float) -> int:
    """A log time (s) in whole nanoseconds, not before the log's start."""
    return max(0, round(seconds * 1e9))


def detection_texts(r: ReplayResult) -> list[tuple[int, str]]:
    """``(time ns, text)`` of each detection (sensor, colour, the segment the truth crossed,
    what each estimator with beam updates made of it) and of each alarm and hand-back of a
    recovering estimator, in time order."""
    det = r.detections
    texts = []
    for i in range(len(det)):
        seg = int(r.true_segment[i])
        text = f"sensor {int(det.sensor[i])} entered {'white' if det.white[i] else 'black'}" + (
            f"; truth: segment {seg}" if seg >= 0 else "; truth: no segment within 1 cm"
        )
        for e in r.beam_estimators:
            text += f"; {e.run.name}: {STATUS_NAMES[int(e.run.outcomes.status[i])]}"
            if e.run.outcomes.segment[i] >= 0:
                text += f" {int(e.run.outcomes.segment[i])}"
        texts.append((_ns(float(r.det_time[i])), text))
    for e in r.estimators:
        for o in e.recoveries:
            texts.append((_ns(o.alarm_time), f"{e.run.name}: alarm, global search starts"))
            if np.isfinite(o.handback_time):
                texts.append(
                    (
                        _ns(o.handback_time),
                        f"{e.run.name}: recovered pose taken after {o.search_time:.1f} s "
                        f"({o.detections} detections); truth error {o.position_error * 100:.1f} cm"
                        + (" (false recovery)" if o.false else ""),
                    )
                )
    texts.sort(key=lambda x: x[0])
    return texts


def replay_log(r: ReplayResult) -> bytes:
    """The MCAP log of a replay (:func:`write_replay_log` of its poses, errors, detections,
    innovations and map)."""
    assert r.log.truth is not None
    innovations = {
        e.run.name: [
            (
                _ns(float(r.det_time[i])),
                float(e.run.outcomes.innovation[i]),
                float(e.run.outcomes.innovation_var[i]),
            )
            for i in np.nonzero(np.isfinite(e.run.outcomes.innovation))[0]
        ]
        for e in r.beam_estimators
    }
    p0, p1 = r.segments_world
    return write_replay_log(
        r.log.stamps,
        r.log.truth,
        r.odometry_world,
        {e.run.name: e.run.states for e in r.estimators},
        {e.run.name: (e.position_error, e.heading_error) for e in r.estimators},
        r.distance,
        detection_texts(r),
        innovations,
        map_scene(black_cells(r), r.gmap.cell, p0, p1),
    )
