"""Where the planned path crosses a layout's markings: the detections of the engines' sensing
model (:class:`pipeline.sim.epuck.sensing.FloorSensors`) along one known path, computed for
all steps at once.

At step boundary k each ground sensor's distance to marking j is ``|a s_x + b s_y + c|`` at the
sensor's position (∞ off a segment's extent). A *pass* over the marking is a maximal run of
boundaries at which some sensor is within the reach ``w/2 + 3σ``; the marking is detected at
the first boundary of a pass at which some sensor is within ``w/2`` (the nominal entry: the
entry spread is the world's zero-mean error, not the plan's), by the first such sensor, unless
the previous detection of that marking is less than the debounce time earlier (a pass whose
first entry is debounced is not detected later either, as in the engines).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..estimation.kernel_formulas import sensor_position
from .layouts import Layout

Array = NDArray[np.float64]


class Crossings(NamedTuple):
    """A layout's detections along a path, in the order the engines apply them (by boundary,
    then marking): boundary index (1…N), marking and detecting sensor, each (E,)."""

    step: NDArray[np.int64]
    marking: NDArray[np.int64]
    sensor: NDArray[np.int64]


def sensor_tracks(pose: Array, offsets: Array) -> Array:
    """Each sensor's world position at every boundary (N + 1, n_sensors, 2) for poses
    (N + 1, 3) and robot-frame offsets (n_sensors, 2) (m)."""
    c, s = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]
    f, lat = offsets[None, :, 0], offsets[None, :, 1]
    return np.stack(sensor_position(pose[:, 0:1], pose[:, 1:2], c, s, f, lat), axis=-1)


def start_sensors(pose: Array, offsets: Array) -> tuple[tuple[float, float], ...]:
    """The ground sensors' world positions (m) at the start pose ``pose[0]`` of a path (N + 1,
    3), for robot-frame offsets (n_sensors, 2): the points a layout keeps its markings clear of
    (:class:`~pipeline.design.layouts.LayoutSpace`). A marking nearer than half its width to one
    of them has that sensor on it at the first sensed boundary, a detection the engines report as
    an entry and the filters update with as one at the edge, though the sensor is anywhere inside
    (eq. (G.9) of docs/method/layout-design.md)."""
    at = sensor_tracks(np.asarray(pose, dtype=float)[:1], offsets)[0]
    return tuple((float(x), float(y)) for x, y in at)


def layout_crossings(
    layout: Layout, tracks: Array, *, half_width: float, reach: float, debounce_steps: float
) -> Crossings:
    """The detections of ``layout`` by sensors moving along ``tracks`` (N + 1, n, 2).

    ``half_width`` and ``reach`` (m) as in the module docstring; ``debounce_steps`` the debounce
    time in control steps (a detection at boundary k is suppressed when the marking's previous
    one is at a boundary later than ``k − debounce_steps``).
    """
    steps, marks, sensors = [], [], []
    for j in range(layout.lines.shape[0]):
        a, b, c = layout.lines[j]
        ah = np.abs(a * tracks[..., 0] + b * tracks[..., 1] + c)  # (N + 1, n)
        if np.isfinite(layout.length[j]):
            along = (tracks[..., 0] - layout.start[j, 0]) * layout.direction[j, 0] + (
                tracks[..., 1] - layout.start[j, 1]
            ) * layout.direction[j, 1]
            ah = np.where((along >= 0.0) & (along <= layout.length[j]), ah, np.inf)
        closest = ah.min(axis=1)
        near = closest <= reach
        near[0] = False  # the engines sense from boundary 1 on
        on = (closest <= half_width) & near
        run_start = near & ~np.concatenate([[False], near[:-1]])
        run_id = np.cumsum(run_start)
        ks = np.flatnonzero(on)
        if ks.size == 0:
            continue
        # the first on-boundary of each pass
        first = ks[np.concatenate([[True], run_id[ks[1:]] != run_id[ks[:-1]]])]
        last = -np.inf
        for k in first:
            if last <= k - debounce_steps:
                steps.append(int(k))
                marks.append(j)
                sensors.append(int(np.argmax(ah[k] <= half_width)))
                last = k
    order = np.lexsort((np.array(marks, dtype=np.int64), np.array(steps, dtype=np.int64)))
    return Crossings(
        np.array(steps, dtype=np.int64)[order],
        np.array(marks, dtype=np.int64)[order],
        np.array(sensors, dtype=np.int64)[order],
    )
