"""Detections from ground-sensor traces: thresholded with hysteresis, with the colour entered.

A sensor's colour is white once its reading rises above the high threshold and black once it
falls below the low one; in between it keeps its colour, so noise near one threshold gives no
flurry of detections. Each change of colour is a detection: the sensor has just crossed a
boundary between a cell of the old and one of the new colour. Its time is where the trace
last passed the midpoint of the thresholds before the change (linear between the two samples
around it), which does not depend on the direction of the change, unlike the threshold the
change was decided on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Detections:
    """The detections of every sensor of a run, in time order.

    Attributes
    ----------
    time
        (m,) crossing times (s, the log's time line).
    sensor
        (m,) index of the sensor (column of the log's sensor readings).
    white
        (m,) True when the sensor entered white (came from black), False the reverse.
    sample
        (m,) index of the sample at which the change was decided.
    """

    time: NDArray[np.float64]
    sensor: NDArray[np.int64]
    white: NDArray[np.bool_]
    sample: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.time.shape[0])


def hysteresis_colour(values: NDArray[np.float64], low: float, high: float) -> NDArray[np.bool_]:
    """White (True) / black (False) per sample of one trace (raw units); the first sample is
    judged against the midpoint."""
    v = np.asarray(values, dtype=float)
    out = np.empty(len(v), dtype=bool)
    state = bool(v[0] > 0.5 * (low + high)) if len(v) else False
    for k, x in enumerate(v):
        if x > high:
            state = True
        elif x < low:
            state = False
        out[k] = state
    return out


def detect_changes(
    t: NDArray[np.float64], values: NDArray[np.float64], low: float, high: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64]]:
    """``(times, entered_white, samples)`` of the colour changes of one trace (see the module
    docstring)."""
    v = np.asarray(values, dtype=float)
    tt = np.asarray(t, dtype=float)
    colour = hysteresis_colour(v, low, high)
    mid = 0.5 * (low + high)
    ks = np.nonzero(colour[1:] != colour[:-1])[0] + 1
    times = np.empty(len(ks))
    for n, k in enumerate(ks):
        new = bool(colour[k])
        # the last pair (i−1, i), i ≤ k, where the trace passes the midpoint towards the new colour
        i = int(k)
        while i > 1 and ((v[i - 1] > mid) != (not new)):
            i -= 1
        a, b = v[i - 1], v[i]
        frac = 0.0 if b == a else float(np.clip((mid - a) / (b - a), 0.0, 1.0))
        times[n] = tt[i - 1] + frac * (tt[i] - tt[i - 1])
    return times, colour[ks].copy(), ks.astype(np.int64)


def detect_all(
    t: NDArray[np.float64], sensors: NDArray[np.float64], *, low: float, high: float
) -> Detections:
    """The detections of every sensor column, merged in time order (ties: sensor order)."""
    parts = [detect_changes(t, sensors[:, j], low, high) for j in range(sensors.shape[1])]
    time = np.concatenate([p[0] for p in parts])
    sensor = np.concatenate([np.full(len(p[0]), j, dtype=np.int64) for j, p in enumerate(parts)])
    white = np.concatenate([p[1] for p in parts]).astype(bool)
    sample = np.concatenate([p[2] for p in parts]).astype(np.int64)
    order = np.lexsort((sensor, time))
    return Detections(time[order], sensor[order], white[order], sample[order])
