"""Re-planning at beam updates in the e-puck experiments (the ``replanning`` condition).

After a seed's beam update, its controller re-optimizes the remaining switching times of a
receding window from its new estimate (:func:`pipeline.control.replanning.replan`), warm-started
from its running schedule, and chases the landmarks of the re-planned schedule from the next
control step on. Each seed keeps its own schedule. The state the re-planner starts from is the
estimated pose with the commanded speeds ``(v, ω)``; the modes are the chase primitives of
eqs. (14)/(17) with the scenario's gain; the cost is eq. (16), squared, on the scenario's x_d.
Re-plans of one seed are at least ``min_interval`` apart. A re-plan keeps each mode at least
``keep`` times its offline duration (floors) and may change the window's sequence only by a
cost-justified removal or insertion (:func:`pipeline.control.replanning.revise_window`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..control.chase import chase_modes_with_gain
from ..control.replanning import ReplanOptions, replan
from ..switching import Mode, QuadraticTracking, evaluate_switching_cost


@dataclass(frozen=True)
class ReplanSpec:
    """What a re-planning controller needs, from the scenario and its offline schedule.

    Attributes
    ----------
    sequence
        Landmark index of each mode of the offline schedule.
    times
        Its interior switching times (s).
    weight
        The cost's W diagonal over (x, y, θ, v, ω).
    t, desired
        x_d sampled: times (N + 1,) s and states (N + 1, 5).
    options
        Window, tail, Newton iterations and RK4 steps of a re-plan.
    min_interval
        Shortest time between two re-plans of one seed (s).
    keep
        Each mode's floor as a fraction of its offline duration: a re-plan shortens a mode to no
        less than ``keep × δ_i`` (the ``floor`` of :func:`pipeline.control.replanning.replan`);
        0 lets re-plans close modes for good.
    """

    sequence: NDArray[np.int64]
    times: NDArray[np.float64]
    weight: NDArray[np.float64]
    t: NDArray[np.float64]
    desired: NDArray[np.float64]
    options: ReplanOptions = field(default_factory=ReplanOptions)
    min_interval: float = 1.0
    keep: float = 0.5


class Replanner:
    """Per-seed schedules and their re-plans for one batch of seeds.

    Each seed keeps its own sequence, switching times and floors (``keep`` × the offline
    durations, split with a mode when a revision inserts into it). ``count`` (seeds,) counts the
    re-plans, ``removed`` and ``inserted`` (seeds,) the revisions of the sequence, and
    ``wall_times`` the seconds of every re-plan (all seeds'). The compiled cost kernel is
    compiled (or loaded from its cache) when the planner is built, so that a re-plan's time is
    the steady-state one.
    """

    def __init__(
        self,
        spec: ReplanSpec,
        landmarks: NDArray[np.float64],
        gain: NDArray[np.float64],
        cos_power: float,
        fade: float,
        seeds: int,
        dt: float,
        n_steps: int,
    ) -> None:
        self.spec = spec
        self.modes: list[Mode] = chase_modes_with_gain(landmarks, gain, cos_power, fade)
        self.cost = QuadraticTracking.sampled(spec.weight, spec.t, spec.desired)
        self.t_final = float(n_steps * dt)
        self.dt = dt
        self.step_times = np.arange(n_steps) * dt  # start of each control step
        offline = np.diff(np.concatenate([[0.0], spec.times, [self.t_final]]))
        floor = spec.keep * np.maximum(offline, 0.0)
        self.sequences = [spec.sequence.astype(np.int64) for _ in range(seeds)]
        self.times = [spec.times.copy() for _ in range(seeds)]
        self.floors = [floor.copy() for _ in range(seeds)]
        first = self.mode_table(spec.sequence, spec.times, 0)
        self.table = np.tile(first, (seeds, 1))  # (seeds, n_steps): landmark of each step
        self.last = np.full(seeds, -np.inf)
        self.count = np.zeros(seeds, dtype=np.int64)
        self.removed = np.zeros(seeds, dtype=np.int64)
        self.inserted = np.zeros(seeds, dtype=np.int64)
        self.wall_times: list[float] = []
        # compile (or load) the cost kernel now rather than inside the first re-plan
        evaluate_switching_cost(
            self.modes,
            [int(spec.sequence[0])] * 2,
            spec.desired[0],
            0.0,
            2 * dt,
            [dt],
            self.cost,
            2,
            2,
        )

    def mode_table(
        self, sequence: NDArray[np.int64], times: NDArray[np.float64], start: int
    ) -> NDArray[np.int64]:
        """Landmark of each control step from ``start`` on under ``sequence`` switched at
        ``times``."""
        idx = np.searchsorted(times, self.step_times[start:], side="right")
        return np.asarray(sequence[idx], dtype=np.int64)

    def after_updates(
        self,
        seeds: NDArray[np.intp],
        k: int,
        pose: NDArray[np.float64],
        v: NDArray[np.float64],
        w: NDArray[np.float64],
    ) -> None:
        """Re-plan the seeds ``seeds`` (positions in the batch) updated during step k, from their
        poses (S, 3) and commanded speeds (S,) after it; steps k + 1 on follow the new plans."""
        t_now = (k + 1) * self.dt
        for s in np.unique(seeds):
            if t_now - self.last[s] < self.spec.min_interval or k + 1 >= self.table.shape[1]:
                continue
            x_now = np.array([pose[s, 0], pose[s, 1], pose[s, 2], v[s], w[s]])
            res = replan(
                self.modes,
                self.sequences[s],
                self.times[s],
                t_now,
                x_now,
                self.cost,
                self.t_final,
                self.spec.options,
                self.floors[s],
            )
            self.last[s] = t_now
            if res.free == 0:
                continue
            self.count[s] += 1
            self.removed[s] += res.change == "removed"
            self.inserted[s] += res.change == "inserted"
            self.wall_times.append(res.wall_time)
            self.sequences[s], self.times[s] = res.sequence, res.times
            if res.floor is not None:
                self.floors[s] = res.floor
            self.table[s, k + 1 :] = self.mode_table(res.sequence, res.times, k + 1)
