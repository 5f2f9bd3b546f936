"""MCAP logs of e-puck runs that Foxglove draws: JSON messages with JSON Schemas named after
the ``foxglove.*`` schemas (PoseInFrame, SceneUpdate, Log) and one numeric ``beamtrack.Errors``
channel to plot. Timestamps are simulation time in integer nanoseconds; the writer's library
string is fixed so that equal runs give equal bytes."""

from __future__ import annotations

import io
import json
import math
from typing import Any

import numpy as np
from mcap.writer import Writer
from numpy.typing import NDArray

LIBRARY = "beamtrack"

_TIME = {
    "type": "object",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
    "required": ["sec", "nsec"],
}
_VEC3 = {
    "type": "object",
    "properties": {k: {"type": "number"} for k in "xyz"},
    "required": ["x", "y", "z"],
}
_QUAT = {
    "type": "object",
    "properties": {k: {"type": "number"} for k in "xyzw"},
    "required": ["x", "y", "z", "w"],
}
_POSE = {
    "type": "object",
    "properties": {"position": _VEC3, "orientation": _QUAT},
    "required": ["position", "orientation"],
}
_COLOR = {
    "type": "object",
    "properties": {k: {"type": "number", "minimum": 0, "maximum": 1} for k in "rgba"},
    "required": ["r", "g", "b", "a"],
}

SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.PoseInFrame": {
        "title": "foxglove.PoseInFrame",
        "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE},
        "required": ["timestamp", "frame_id", "pose"],
    },
    "foxglove.Log": {
        "title": "foxglove.Log",
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "level": {"type": "integer", "minimum": 0, "maximum": 5},
            "message": {"type": "string"},
            "name": {"type": "string"},
            "file": {"type": "string"},
            "line": {"type": "integer", "minimum": 0},
        },
        "required": ["timestamp", "level", "message", "name", "file", "line"],
    },
    "foxglove.SceneUpdate": {
        "title": "foxglove.SceneUpdate",
        "type": "object",
        "properties": {
            "deletions": {"type": "array"},
            "entities": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": _TIME,
                        "frame_id": {"type": "string"},
                        "id": {"type": "string"},
                        "lifetime": _TIME,
                        "frame_locked": {"type": "boolean"},
                        "metadata": {"type": "array"},
                        "lines": {
                            "type": "array",
                            "items": {
                                "type": "object",
                                "properties": {
                                    "type": {"type": "integer", "minimum": 0, "maximum": 2},
                                    "pose": _POSE,
                                    "thickness": {"type": "number"},
                                    "scale_invariant": {"type": "boolean"},
                                    "points": {"type": "array", "items": _VEC3},
                                    "color": _COLOR,
                                    "colors": {"type": "array"},
                                    "indices": {"type": "array"},
                                },
                                "required": [
                                    "type",
                                    "pose",
                                    "thickness",
                                    "scale_invariant",
                                    "points",
                                    "color",
                                    "colors",
                                    "indices",
                                ],
                            },
                        },
                        "spheres": {
                            "type": "array",
                            "items": {
                                "type": "object",
                                "properties": {"pose": _POSE, "size": _VEC3, "color": _COLOR},
                                "required": ["pose", "size", "color"],
                            },
                        },
                        "texts": {"type": "array"},
                        "arrows": {"type": "array"},
                        "cubes": {"type": "array"},
                        "cylinders": {"type": "array"},
                        "triangles": {"type": "array"},
                        "models": {"type": "array"},
                    },
                    "required": [
                        "timestamp",
                        "frame_id",
                        "id",
                        "lifetime",
                        "frame_locked",
                        "metadata",
                        "lines",
                        "spheres",
                    ],
                },
            },
        },
        "required": ["deletions", "entities"],
    },
    "beamtrack.Errors": {
        "title": "beamtrack.Errors",
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "position_error": {"type": "number"},
            "heading_error": {"type": "number"},
            "tracking_error": {"type": "number"},
        },
        "required": ["timestamp", "position_error", "heading_error", "tracking_error"],
    },
}

TOPICS = {
    "/robot/truth": "foxglove.PoseInFrame",
    "/robot/estimate": "foxglove.PoseInFrame",
    "/robot/desired": "foxglove.PoseInFrame",
    "/world": "foxglove.SceneUpdate",
    "/detections": "foxglove.Log",
    "/errors": "beamtrack.Errors",
}


def _time(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _pose(x: float, y: float, theta: float) -> dict[str, Any]:
    return {
        "position": {"x": float(x), "y": float(y), "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)},
    }


def _identity() -> dict[str, Any]:
    return _pose(0.0, 0.0, 0.0)


def world_scene(
    lines: NDArray[np.float64],
    names: list[str],
    width: float,
    landmarks: NDArray[np.float64],
    landmark_names: list[str],
    extent: float,
) -> dict[str, Any]:
    """A SceneUpdate drawing the markings (as wide lines) and the landmarks (as spheres)."""
    entities = []
    for line, name in zip(lines, names, strict=True):
        a, b, c = line
        foot = np.array([-a * c, -b * c])
        tang = np.array([b, -a])
        p, q = foot - extent * tang, foot + extent * tang
        entities.append(
            {
                "timestamp": _time(0),
                "frame_id": "world",
                "id": f"marking/{name}",
                "lifetime": _time(0),
                "frame_locked": False,
                "metadata": [],
                "lines": [
                    {
                        "type": 0,
                        "pose": _identity(),
                        "thickness": float(width),
                        "scale_invariant": False,
                        "points": [
                            {"x": float(p[0]), "y": float(p[1]), "z": 0.0},
                            {"x": float(q[0]), "y": float(q[1]), "z": 0.0},
                        ],
                        "color": {"r": 0.1, "g": 0.1, "b": 0.1, "a": 1.0},
                        "colors": [],
                        "indices": [],
                    }
                ],
                "spheres": [],
                "texts": [],
                "arrows": [],
                "cubes": [],
                "cylinders": [],
                "triangles": [],
                "models": [],
            }
        )
    for (x, y), name in zip(landmarks, landmark_names, strict=True):
        entities.append(
            {
                "timestamp": _time(0),
                "frame_id": "world",
                "id": f"landmark/{name}",
                "lifetime": _time(0),
                "frame_locked": False,
                "metadata": [],
                "lines": [],
                "spheres": [
                    {
                        "pose": _pose(x, y, 0.0),
                        "size": {"x": 0.02, "y": 0.02, "z": 0.02},
                        "color": {"r": 0.1, "g": 0.6, "b": 0.2, "a": 1.0},
                    }
                ],
                "texts": [],
                "arrows": [],
                "cubes": [],
                "cylinders": [],
                "triangles": [],
                "models": [],
            }
        )
    return {"deletions": [], "entities": entities}


def write_run_log(
    t: NDArray[np.float64],
    truth: NDArray[np.float64],
    estimate: NDArray[np.float64],
    desired: NDArray[np.float64],
    events: list[dict[str, Any]],
    scene: dict[str, Any],
    marking_names: list[str],
    every: int = 3,
) -> bytes:
    """One run as MCAP bytes: poses every ``every`` steps, the world at t = 0, each detection."""
    buf = io.BytesIO()
    w = Writer(buf)
    w.start(profile="", library=LIBRARY)
    sid = {
        name: w.register_schema(name, "jsonschema", json.dumps(s, sort_keys=True).encode())
        for name, s in SCHEMAS.items()
    }
    cid = {
        topic: w.register_channel(topic, "json", sid[schema]) for topic, schema in TOPICS.items()
    }
    seq = dict.fromkeys(TOPICS, 0)

    def put(topic: str, ns: int, msg: dict[str, Any]) -> None:
        data = json.dumps(msg, sort_keys=True, separators=(",", ":")).encode()
        w.add_message(cid[topic], log_time=ns, data=data, publish_time=ns, sequence=seq[topic])
        seq[topic] += 1

    ns_of = [round(float(x) * 1e9) for x in t]
    put("/world", 0, scene)
    timeline: list[tuple[int, int, dict[str, Any]]] = []
    for k in range(0, len(t), every):
        timeline.append((ns_of[k], 0, {"k": k}))
    for ev in events:
        timeline.append((round(ev["time"] * 1e9), 1, ev))
    timeline.sort(key=lambda item: (item[0], item[1]))
    for ns, kind, item in timeline:
        if kind == 0:
            k = item["k"]
            ts = _time(ns)
            for topic, pose in (("/robot/truth", truth[k]), ("/robot/estimate", estimate[k])):
                put(
                    topic,
                    ns,
                    {
                        "timestamp": ts,
                        "frame_id": "world",
                        "pose": _pose(pose[0], pose[1], pose[2]),
                    },
                )
            put(
                "/robot/desired",
                ns,
                {
                    "timestamp": ts,
                    "frame_id": "world",
                    "pose": _pose(desired[k, 0], desired[k, 1], 0.0),
                },
            )
            e = estimate[k] - truth[k]
            put(
                "/errors",
                ns,
                {
                    "timestamp": ts,
                    "position_error": float(math.hypot(e[0], e[1])),
                    "heading_error": float(abs(math.remainder(e[2], 2 * math.pi))),
                    "tracking_error": float(
                        math.hypot(truth[k, 0] - desired[k, 0], truth[k, 1] - desired[k, 1])
                    ),
                },
            )
        else:
            name = marking_names[item["marking"]]
            used = item.get("used")
            text = (
                f"{'false detection' if item['false'] else 'detection'} of {name} "
                f"(sensor {item['sensor']})"
                + (f", associated with {marking_names[used]}" if used is not None else "")
            )
            put(
                "/detections",
                ns,
                {
                    "timestamp": _time(ns),
                    "level": 2,
                    "message": text,
                    "name": "ground-sensors",
                    "file": "",
                    "line": 0,
                },
            )
    w.finish()  # type: ignore[no-untyped-call]
    return buf.getvalue()
