"""Replay one recorded run through one estimator (single run, one step at a time).

The estimator is a filter of the registry, advanced by its own definition's formulas on the
one run (:class:`~pipeline.estimation.filter_definition.SingleRun`: the prediction and the
Joseph update every simulated seed runs), with the dataset's noise model
(:func:`replay_model`). The run's odometry gives the wheel travels of each sample step; the
detections (already on the odometry's time line) fall inside steps. A step with detections is
cut at each detection time, the fraction of the step's travel before it predicted, the
detection associated to a segment (:mod:`pipeline.replay.association`) and, when accepted,
used in the filter's update by the beam measurement (eqs. 5-7 at the sensor,
:func:`pipeline.estimation.odometry_filters.line_measurement`), followed, when the dataset
asks for it, by the update by the segment's extent
(:func:`pipeline.estimation.odometry_filters.extent_measurement`). The odometry-only estimator
predicts through the same cuts and uses no detection.

Every estimator with beam updates runs the online divergence alarm of
:mod:`pipeline.replay.recovery`; one with a ``recovery`` section answers an alarm with a
global particle search and takes the pose it finds (the only random numbers of a replay,
drawn from a generator seeded by the dataset file). While the search runs the EKF only
predicts and the estimator's output is the search's cloud; with ``track`` the cloud keeps
running after the hand-back and stays the output (:mod:`pipeline.replay.recovery`). A
self-calibrating EKF goes back, at the alarm, to the scale ratios it had before the detections
that raised it.

What the estimator sees of the run and what it makes of it are
:mod:`pipeline.replay.estimator_records`.
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np
from numpy.typing import NDArray

from ..estimation.filter_definition import SingleRun
from ..estimation.odometry_filters import (
    extent_measurement,
    line_measurement,
    sensor_point,
    sensor_velocity,
)
from ..estimation.particle_filter import body_velocity
from ..estimation.self_calibrating import RATIO_NAMES
from .association import ACCEPTED, CHI2_1_99, NO_CANDIDATE, associate, segment_runs
from .estimator_kinds import REPLAY_ONLY, definition_of, state_size, uses_detections
from .estimator_records import STATUS_CODES, DetectionOutcomes, EstimatorRun, ReplayInputs
from .estimator_spec import EstimatorConfig, replay_model
from .handback import hand_back, restore_scales, unknown_prior
from .recovery import AlarmMonitor, RecoveryEvent, Search

Array = NDArray[np.float64]


class _Estimator:
    """One estimator's state while it runs over a log: the filter, what it made of each
    detection so far, its alarm monitor and its search (see the module docstring)."""

    def __init__(self, cfg: EstimatorConfig, inp: ReplayInputs) -> None:
        rec = cfg.recovery
        if rec is not None and inp.cells is None:
            raise ValueError(f"estimator {cfg.name} recovers but the inputs have no cell map")
        self.cfg, self.inp = cfg, inp
        self.dim = state_size(cfg.kind)
        self.updates = uses_detections(cfg.kind)
        pos, head = cfg.initial_position_sigma, cfg.initial_heading_sigma
        self.filter = SingleRun.initial(
            definition_of(cfg.kind),
            replay_model(cfg, inp.axle),
            np.asarray(inp.start, dtype=float),
            np.diag([pos * pos, pos * pos, head * head]),
        )
        #: whether the state holds the wheel and axle ratios after the pose (self-calibrating)
        self.ratios = self.filter.definition.state_names[3:] == RATIO_NAMES
        self.r = cfg.sensor_sigma**2
        self.out = DetectionOutcomes.unused(len(inp.detections))
        self.runs = segment_runs(inp.p0, inp.p1, inp.normal) if cfg.extent_update else None
        self.monitor = AlarmMonitor(inp.alarm_window, inp.alarm_fraction)
        self.alarms: list[float] = []
        self.rng = (
            np.random.default_rng(np.random.SeedSequence(rec.seed)) if rec is not None else None
        )
        self.colour = np.full(len(inp.offsets), -1, dtype=np.int8)  # colour last entered
        self.search: Search | None = None
        #: with ``track``: the search that handed back, still following the robot
        self.tracker: Search | None = None
        self.events: list[RecoveryEvent] = []
        self.history: deque[tuple[Array, Array]] = deque(maxlen=inp.alarm_window)
        #: the robot is off the floor (every sensor below ``off_floor_below`` at the last sample)
        self.lifted = False
        #: time (s) the motion taken so far reaches (set by the replay loop)
        self.clock = float(inp.t[0]) if len(inp.t) else 0.0
        #: an unknown start: no pose yet, the search starts at the first detection
        self.lost = cfg.unknown_start
        if self.lost:
            assert inp.cells is not None
            self.s, self.P = unknown_prior(inp.cells, self.s, self.P)

    @property
    def s(self) -> Array:
        """The filter's state (n,), the pose first (m, m, rad; changes in place)."""
        return self.filter.x

    @s.setter
    def s(self, value: Array) -> None:
        self.filter.x = np.array(value, dtype=float)

    @property
    def P(self) -> Array:
        """The filter's covariance (n, n) (changes in place)."""
        return self.filter.P

    @P.setter
    def P(self, value: Array) -> None:
        self.filter.P = np.array(value, dtype=float)

    def advance(self, part: float, dl: float, dr: float, dt: float) -> None:
        """Predict through the fraction ``part`` of a step (wheel travels ``dl``, ``dr`` m,
        duration ``dt`` s) by the filter's definition; a running search takes the same
        motion."""
        self.filter.predict(part * dl, part * dr, part * dt)
        for search in (self.search, self.tracker):
            if search is not None:
                search.add_motion(part * dl, part * dr, part * dt)
        if self.tracker is not None and self.tracker.lost:
            self._cloud_alarm(None, None)

    def detect(self, i: int, dl: float, dr: float) -> None:
        """Detection ``i``, inside a step of wheel travels ``dl``, ``dr`` (m)."""
        inp = self.inp
        det = inp.detections
        j = int(det.sensor[i])
        white = bool(det.white[i])
        self.colour[j] = 1 if white else 0
        if not self.updates:
            return
        off = inp.offsets[j]
        s = self.s
        kl, kr, kb = (s[3], s[4], s[5]) if self.ratios else (1.0, 1.0, 1.0)
        ds = 0.5 * (kl * dl + kr * dr)
        dth = (kr * dr - kl * dl) / (kb * inp.axle)
        if self.lost:
            # unknown start: the search starts from the first detection
            self.lost = False
            self.out.status[i] = STATUS_CODES["searching"]
            self._start_search(i, j, white, off, ds, dth)
            return
        if self.lifted and (self.search is not None or self.tracker is not None):
            # off the floor: not a crossing of the map (the search waits for the floor)
            if self.search is not None:
                self.out.status[i] = STATUS_CODES["searching"]
            return
        if self.search is not None:
            # lost: the EKF only predicts (updates from a wrong pose would be wrong, and a
            # self-calibrating filter's scales would absorb them); the search takes it
            self.out.status[i] = STATUS_CODES["searching"]
            self._search_report(i, j, white, off, ds, dth)
            return
        if self.tracker is not None:
            vb = body_velocity((float(off[0]), float(off[1])), ds, dth)
            self.tracker.report(j, white, vb)
            if self.tracker.lost:
                self._cloud_alarm(i, vb)
                return
        alarm = self._update(i, white, off, ds, dth)
        if alarm and self.tracker is not None and self.tracker.cfg.lost_travel > 0.0:
            alarm = False  # the tracking cloud watches itself: the EKF's alarm is not used
        if alarm:
            self.alarms.append(float(det.time[i]))
            self.tracker = None  # a new search replaces it
            if self.cfg.recovery is not None and self.rng is not None and inp.cells is not None:
                self._start_search(i, j, white, off, ds, dth)

    def _update(self, i: int, white: bool, off: Array, ds: float, dth: float) -> bool:
        """Associate detection ``i`` and, when accepted, update by it (eqs. 5-7 at the
        sensor, then the extent); whether the alarm monitor raised an alarm on it."""
        inp, cfg = self.inp, self.cfg
        s, P, r = self.s, self.P, self.r
        if self.ratios:
            self.history.append((s[3:].copy(), P[3:, 3:].copy()))
        p, J = sensor_point(s, off)
        vel = sensor_velocity(s, off, ds, dth)
        cov = J @ P @ J.T + r * np.eye(2)
        a = associate(
            p,
            cov,
            vel,
            white,
            inp.p0,
            inp.p1,
            inp.normal,
            gate=cfg.gate,
            ambiguity=cfg.ambiguity,
            tolerance=cfg.direction_tolerance,
            rule=cfg.association,
            heading_var=float(P[2, 2]),
        )
        out = self.out
        out.status[i] = STATUS_CODES[a.status]
        out.d2[i] = a.d2
        nis = float("nan")
        if a.status == ACCEPTED:
            out.segment[i] = a.segment
            nrm = inp.normal[a.segment]
            h, H = line_measurement(s, nrm, float(nrm @ inp.p0[a.segment]), off)
            nu, S = self.filter.update(0.0, h, H, r)
            out.innovation[i], out.innovation_var[i] = nu, S
            nis = nu * nu / S
            if self.runs is not None:
                tang, lo, hi = self.runs
                b = a.segment
                em = extent_measurement(self.s, self.P, tang[b], float(lo[b]), float(hi[b]), off, r)
                if em is not None:
                    self.filter.update(em.z, 0.0, em.H, em.R)
        return self.monitor.add(a.status == NO_CANDIDATE or nis > CHI2_1_99)

    def sample(self, k: int) -> None:
        """After sample ``k``: whether the robot is off the floor by its readings (every sensor
        below ``off_floor_below``); lifted, a tracking cloud raises its alarm and a search
        drops its particles (:mod:`pipeline.replay.recovery`)."""
        rec, readings = self.cfg.recovery, self.inp.readings
        if rec is None or rec.off_floor_below <= 0.0 or readings is None:
            return
        self.lifted = bool(np.all(readings[k] < rec.off_floor_below))
        if not self.lifted:
            return
        if self.tracker is not None:
            self._cloud_alarm(None, None)
        if self.search is not None:
            self.search.drop()

    def _new_search(self, alarm_time: float) -> Search:
        """A global search over the map, answering an alarm at ``alarm_time`` (s)."""
        inp = self.inp
        assert self.cfg.recovery is not None and self.rng is not None and inp.cells is not None
        return Search(
            self.cfg.recovery,
            self.rng,
            inp.cells,
            inp.p0,
            inp.p1,
            inp.normal,
            inp.offsets,
            axle=inp.axle,
            colour=self.colour,
            alarm_time=alarm_time,
        )

    def _cloud_alarm(self, i: int | None, velocity_body: Array | None) -> None:
        """The tracking cloud found itself lost (at detection ``i``, its sensor's body-frame
        displacement ``velocity_body``; or between detections, at :attr:`clock`: None): drop
        it and start a new search, from detection ``i`` or from the next one."""
        inp = self.inp
        assert self.cfg.recovery is not None and self.rng is not None and inp.cells is not None
        time_now = float(inp.detections.time[i]) if i is not None else self.clock
        self.alarms.append(time_now)
        self.tracker = None
        self.monitor.clear()
        self.search = self._new_search(time_now)
        if i is not None and velocity_body is not None:
            self.out.status[i] = STATUS_CODES["searching"]
            j = int(inp.detections.sensor[i])
            self.search.report(j, bool(inp.detections.white[i]), velocity_body)

    def _start_search(self, i: int, j: int, white: bool, off: Array, ds: float, dth: float) -> None:
        """Answer the alarm at detection ``i`` with a global search, started from it."""
        inp = self.inp
        assert self.cfg.recovery is not None and self.rng is not None and inp.cells is not None
        if self.ratios and self.history:
            # the scales as they were before the detections that raised the alarm (since the
            # loss they have been absorbing wrong updates)
            self.s, self.P = restore_scales(self.s, self.P, *self.history[0])
        self.search = self._new_search(float(inp.detections.time[i]))
        self.search.report(j, white, body_velocity((float(off[0]), float(off[1])), ds, dth))

    def _search_report(
        self, i: int, j: int, white: bool, off: Array, ds: float, dth: float
    ) -> None:
        """Detection ``i`` to the running search; take its pose once it has converged."""
        search = self.search
        assert search is not None
        search.report(j, white, body_velocity((float(off[0]), float(off[1])), ds, dth))
        est = search.converged()
        if est is not None:
            self.s, self.P = hand_back(self.s, self.P, est.mean, search.handback_covariance(est))
            self.events.append(search.event(float(self.inp.detections.time[i]), est))
            self.search = None
            if search.cfg.track:
                search.tracking = True
                self.tracker = search
            self.monitor.clear()

    def output(self) -> tuple[Array, Array]:
        """The estimator's state (n,) and variances (n,) after a sample: the filter's, or,
        while a search (or, with ``track``, the search that handed back) has particles, the
        cloud's pose and variances (:meth:`~pipeline.replay.recovery.Search.current`; the
        heading on the filter's unwrapped branch) with the rest of the filter's state."""
        follow = self.search if self.search is not None else self.tracker
        est = follow.current() if follow is not None else None
        s, var = self.s.copy(), np.diag(self.P).copy()
        if est is None:
            return s, var
        s[:2] = est.mean[:2]
        s[2] += float(np.remainder(est.mean[2] - s[2] + np.pi, 2 * np.pi) - np.pi)
        var[:3] = np.diag(est.covariance)
        return s, var

    @property
    def localized(self) -> bool:
        """Whether the estimator has a pose it trusts: not searching, and past the first
        hand-back when it started unknown."""
        return not self.lost and self.search is None

    def finish(
        self,
        states: Array,
        variances: Array,
        searching: NDArray[np.bool_],
        converged: NDArray[np.bool_],
        step_seconds: Array,
    ) -> EstimatorRun:
        """The run, given the states, variances, search and localized flags after each
        sample and the CPU time (s, of the replaying thread) of each step."""
        if self.search is not None:
            self.events.append(self.search.event(float(self.inp.t[-1]), None))
        return EstimatorRun(
            self.cfg.name,
            self.cfg.kind,
            states,
            variances,
            self.out,
            tuple(self.alarms),
            tuple(self.events),
            searching,
            converged,
            converged.astype(float),
            step_seconds,
        )


def run_estimator(cfg: EstimatorConfig, inp: ReplayInputs) -> EstimatorRun:
    """Run the estimator ``cfg`` over the run ``inp`` (deterministic: a recovering estimator
    draws from ``numpy.random.default_rng(SeedSequence(seed))`` of its dataset entry).

    Replay's own estimators (:data:`pipeline.replay.estimator_kinds.REPLAY_ONLY`, the
    ``markov-grid``) are not run here but by their own loops
    (:func:`pipeline.replay.estimator_kinds.runner`; :func:`pipeline.replay.run.replay` picks
    them).

    Raises
    ------
    ValueError
        When ``cfg`` recovers but ``inp`` has no cell map, or is one of replay's own.
    """
    own = REPLAY_ONLY.get(cfg.kind)
    if own is not None:
        raise ValueError(f"a {cfg.kind} estimator runs in {own.runner}")
    est = _Estimator(cfg, inp)
    t, d_l, d_r = inp.t, inp.travels.d_l, inp.travels.d_r
    det_time = inp.detections.time
    n, m = len(t), len(det_time)
    states = np.zeros((n, est.dim))
    variances = np.zeros((n, est.dim))
    states[0], variances[0] = est.s, np.diag(est.P)
    searching = np.zeros(n, dtype=bool)
    converged = np.zeros(n, dtype=bool)
    converged[0] = est.localized
    seconds = np.zeros(max(n - 1, 0))
    # detections per step: those with t_k < time <= t_{k+1}
    step_of = np.searchsorted(t, det_time, side="left") - 1
    order = np.argsort(det_time, kind="stable")
    pos = 0
    for k in range(n - 1):
        clock = time.thread_time()
        t0, t1 = t[k], t[k + 1]
        dt = t1 - t0
        dl, dr = d_l[k], d_r[k]
        done = 0.0  # fraction of the step already predicted
        while pos < m and step_of[order[pos]] < k:
            pos += 1  # before the first sample
        while pos < m and step_of[order[pos]] == k:
            i = int(order[pos])
            pos += 1
            frac = float(np.clip((det_time[i] - t0) / dt, done, 1.0))
            part = frac - done
            if part > 0.0:
                est.clock = t0 + frac * dt
                est.advance(part, dl, dr, dt)
                done = frac
            est.detect(i, dl, dr)
        if done < 1.0:
            est.clock = t1
            est.advance(1.0 - done, dl, dr, dt)
        est.sample(k + 1)
        states[k + 1], variances[k + 1] = est.output()
        searching[k + 1] = est.search is not None
        converged[k + 1] = est.localized
        seconds[k] = time.thread_time() - clock
    return est.finish(states, variances, searching, converged, seconds)
