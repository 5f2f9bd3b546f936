"""MCAP logs of e-puck runs that Foxglove draws: JSON messages with JSON Schemas named after
the ``foxglove.*`` schemas (PoseInFrame, SceneUpdate, Log) and one numeric ``beamtrack.Errors``
channel to plot. Timestamps are simulation time in integer nanoseconds; the writer's library
string is fixed so that equal runs give equal bytes (:mod:`pipeline.io.mcap_json`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .mcap_json import (
    TIME_SCHEMA,
    JsonMcapWriter,
    log_line,
    numbers_schema,
    object_schema,
    pose_in_frame,
    pose_msg,
    scene_entity,
    scene_line,
    time_msg,
)

_NUMBER = {"type": "number"}
_VEC3 = object_schema({k: _NUMBER for k in "xyz"})
_QUAT = object_schema({k: _NUMBER for k in "xyzw"})
_POSE = object_schema({"position": _VEC3, "orientation": _QUAT})
_COLOR = object_schema({k: {"type": "number", "minimum": 0, "maximum": 1} for k in "rgba"})
_ARRAY = {"type": "array"}
_LINE = object_schema(
    {
        "type": {"type": "integer", "minimum": 0, "maximum": 2},
        "pose": _POSE,
        "thickness": _NUMBER,
        "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": _VEC3},
        "color": _COLOR,
        "colors": _ARRAY,
        "indices": _ARRAY,
    }
)
_SPHERE = object_schema({"pose": _POSE, "size": _VEC3, "color": _COLOR})
_ENTITY_REQUIRED = ("timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata")
_ENTITY = object_schema(
    {
        "timestamp": TIME_SCHEMA,
        "frame_id": {"type": "string"},
        "id": {"type": "string"},
        "lifetime": TIME_SCHEMA,
        "frame_locked": {"type": "boolean"},
        "metadata": _ARRAY,
        "lines": {"type": "array", "items": _LINE},
        "spheres": {"type": "array", "items": _SPHERE},
    }
    | dict.fromkeys(("texts", "arrows", "cubes", "cylinders", "triangles", "models"), _ARRAY),
    required=[*_ENTITY_REQUIRED, "lines", "spheres"],
)

SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.PoseInFrame": object_schema(
        {"timestamp": TIME_SCHEMA, "frame_id": {"type": "string"}, "pose": _POSE},
        title="foxglove.PoseInFrame",
    ),
    "foxglove.Log": object_schema(
        {
            "timestamp": TIME_SCHEMA,
            "level": {"type": "integer", "minimum": 0, "maximum": 5},
            "message": {"type": "string"},
            "name": {"type": "string"},
            "file": {"type": "string"},
            "line": {"type": "integer", "minimum": 0},
        },
        title="foxglove.Log",
    ),
    "foxglove.SceneUpdate": object_schema(
        {"deletions": _ARRAY, "entities": {"type": "array", "items": _ENTITY}},
        title="foxglove.SceneUpdate",
    ),
    "beamtrack.Errors": numbers_schema(
        "beamtrack.Errors", ("position_error", "heading_error", "tracking_error")
    ),
}

TOPICS = {
    "/robot/truth": "foxglove.PoseInFrame",
    "/robot/estimate": "foxglove.PoseInFrame",
    "/robot/desired": "foxglove.PoseInFrame",
    "/world": "foxglove.SceneUpdate",
    "/detections": "foxglove.Log",
    "/errors": "beamtrack.Errors",
}


MARKING_COLOR = {"r": 0.1, "g": 0.1, "b": 0.1, "a": 1.0}
LANDMARK_COLOR = {"r": 0.1, "g": 0.6, "b": 0.2, "a": 1.0}


def world_scene(
    lines: NDArray[np.float64],
    names: list[str],
    width: float,
    landmarks: NDArray[np.float64],
    landmark_names: list[str],
    *,
    extent: float,
) -> dict[str, Any]:
    """A SceneUpdate drawing the markings (as wide lines ``extent`` m either side of the foot
    of the origin's perpendicular) and the landmarks (as spheres)."""
    entities = []
    for line, name in zip(lines, names, strict=True):
        a, b, c = line
        foot = np.array([-a * c, -b * c])
        tang = np.array([b, -a])
        p, q = foot - extent * tang, foot + extent * tang
        points = [
            {"x": float(p[0]), "y": float(p[1]), "z": 0.0},
            {"x": float(q[0]), "y": float(q[1]), "z": 0.0},
        ]
        marking = scene_line(0, points, float(width), MARKING_COLOR)
        entities.append(scene_entity(f"marking/{name}", lines=[marking]))
    for (x, y), name in zip(landmarks, landmark_names, strict=True):
        sphere = {
            "pose": pose_msg(x, y, 0.0),
            "size": {"x": 0.02, "y": 0.02, "z": 0.02},
            "color": LANDMARK_COLOR,
        }
        entities.append(scene_entity(f"landmark/{name}", spheres=[sphere]))
    return {"deletions": [], "entities": entities}


def _put_sample(
    w: JsonMcapWriter,
    ns: int,
    truth: NDArray[np.float64],
    estimate: NDArray[np.float64],
    desired: NDArray[np.float64],
) -> None:
    """The poses (truth, estimate, desired) and the errors of one sample."""
    for topic, pose in (("/robot/truth", truth), ("/robot/estimate", estimate)):
        w.put(topic, ns, pose_in_frame(ns, pose[0], pose[1], pose[2]))
    w.put("/robot/desired", ns, pose_in_frame(ns, desired[0], desired[1], 0.0))
    e = estimate - truth
    w.put(
        "/errors",
        ns,
        {
            "timestamp": time_msg(ns),
            "position_error": float(math.hypot(e[0], e[1])),
            "heading_error": float(abs(math.remainder(e[2], 2 * math.pi))),
            "tracking_error": float(math.hypot(truth[0] - desired[0], truth[1] - desired[1])),
        },
    )


def detection_text(event: dict[str, Any], marking_names: list[str]) -> str:
    """The log line of one detection event (which marking, which sensor, false or not, the
    marking it was associated with)."""
    name = marking_names[event["marking"]]
    used = event.get("used")
    return (
        f"{'false detection' if event['false'] else 'detection'} of {name} "
        f"(sensor {event['sensor']})"
        + (f", associated with {marking_names[used]}" if used is not None else "")
    )


def write_run_log(
    t: NDArray[np.float64],
    truth: NDArray[np.float64],
    estimate: NDArray[np.float64],
    desired: NDArray[np.float64],
    events: list[dict[str, Any]],
    scene: dict[str, Any],
    marking_names: list[str],
    *,
    every: int = 3,
) -> bytes:
    """One run as MCAP bytes: poses every ``every`` steps, the world at t = 0, each detection."""
    w = JsonMcapWriter(SCHEMAS, TOPICS)
    ns_of = [round(float(x) * 1e9) for x in t]
    w.put("/world", 0, scene)
    timeline: list[tuple[int, int, dict[str, Any]]] = []
    for k in range(0, len(t), every):
        timeline.append((ns_of[k], 0, {"k": k}))
    for ev in events:
        timeline.append((round(ev["time"] * 1e9), 1, ev))
    timeline.sort(key=lambda item: (item[0], item[1]))
    for ns, kind, item in timeline:
        if kind == 0:
            k = item["k"]
            _put_sample(w, ns, truth[k], estimate[k], desired[k])
        else:
            w.put("/detections", ns, log_line(ns, detection_text(item, marking_names)))
    return w.finish()
