"""The dataset authors' Markov localization (:mod:`pipeline.estimation.markov_grid`) as a replay
estimator, run the way their ``code/test.py`` runs it on these logs: one step every
``step_samples`` samples (0.3 s at 10 Hz), the odometry increment since the previous step in
the robot frame at its start, then the two ground-sensor readings of the step's last sample,
normalized to the map's grey scale. It starts from a uniform prior over the map and every
heading, and uses neither the initial pose nor the detections.

The grid lies in the map frame (the world frame moved by the calibration offset, as the EKFs'
map); its estimate is moved back to the world frame. Between steps the output holds the last
estimate.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..estimation import markov_grid as mg
from .estimator_records import DetectionOutcomes, EstimatorRun, ReplayInputs
from .estimator_spec import EstimatorConfig, MarkovConfig

Array = np.ndarray


def local_increment(d_l: Array, d_r: Array, axle: float) -> tuple[float, float, float]:
    """The pose change ``(dx, dy, dθ)`` (m, m, rad) over consecutive steps of wheel travels
    ``d_l``, ``d_r`` (m), in the robot frame at the first step's start (the midpoint rule per
    step, (C.5))."""
    x = y = th = 0.0
    for dl, dr in zip(d_l, d_r, strict=True):
        ds = 0.5 * (float(dl) + float(dr))
        dth = (float(dr) - float(dl)) / axle
        mid = th + 0.5 * dth
        x += ds * math.cos(mid)
        y += ds * math.sin(mid)
        th += dth
    return x, y, th


def run_markov_grid(cfg: EstimatorConfig, inp: ReplayInputs) -> EstimatorRun:
    """Run the grid of ``cfg`` over ``inp`` (deterministic: no random numbers).

    Raises
    ------
    ValueError
        When ``inp`` has no cell map or no sensor readings.
    """
    if inp.cells is None or inp.readings is None:
        raise ValueError(f"estimator {cfg.name}: the grid needs the cell map and the readings")
    mc = cfg.markov if cfg.markov is not None else MarkovConfig()
    model = mc.model()
    cells = inp.cells
    grey = mg.grey_grid(cells.white, cells.cell, model.resolution)
    tables = mg.sensor_tables(grey, inp.offsets, model)
    readings = mg.normalized_reading(inp.readings)
    P = mg.uniform(model, grey.shape)
    n = len(inp.t)
    states = np.zeros((n, 3))
    variances = np.zeros((n, 3))
    confidence = np.zeros(n)
    seconds: list[float] = []

    def world(e: mg.GridEstimate) -> Array:
        pose = e.pose.copy()
        pose[:2] -= cells.offset
        pose[2] = math.remainder(float(pose[2]), 2.0 * math.pi)
        return pose

    est = mg.estimate(P, model)
    step = mc.step_samples
    last = 0
    for k in range(n):
        if k >= last + step:
            clock = time.thread_time()
            dx, dy, dth = local_increment(
                inp.travels.d_l[last:k], inp.travels.d_r[last:k], inp.axle
            )
            P = mg.move(P, dx, dy, dth, model)
            P = mg.observe(P, tables, readings[k], model)
            est = mg.estimate(P, model)
            seconds.append(time.thread_time() - clock)
            last = k
        states[k] = world(est)
        variances[k] = est.variance
        confidence[k] = est.confidence
    return EstimatorRun(
        cfg.name,
        cfg.kind,
        states,
        variances,
        DetectionOutcomes.unused(len(inp.detections)),
        converged=confidence >= mc.confident,
        confidence=confidence,
        step_seconds=np.asarray(seconds),
    )
