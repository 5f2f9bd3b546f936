"""Recovery of a lost pose inside a replayed estimator: an online divergence alarm, and a
global particle search over the map that hands its pose back to the EKF.

**Alarm** (the rule of :func:`pipeline.replay.analysis.divergence_alarms`, online): a
detection is bad when no candidate passes the gate or its NIS is above the 99 % point of χ²₁;
the alarm goes off when at least ``fraction`` of the last ``window`` detections were bad. A
recovering estimator clears the window when it takes a recovered pose, so the next alarm needs
``window`` new detections.

**Search.** On an alarm a particle filter (:mod:`pipeline.estimation.particle_filter`) is
started from the detection that raised it, over the whole map and every heading, and fed the
same odometry and detections as the EKF. Meanwhile the EKF only predicts: its associations
from a wrong pose would be wrong (its state stays the estimator's output until the hand-back).
Odometry steps are merged until a sensor has travelled ``colour_spacing`` (the axle's middle's
travel plus the turn times the sensor's distance from it: a robot turning on the spot moves its
sensors across the floor) or a detection comes, so a standing robot costs nothing. A
detection whose sensor has moved less than ``hit_sigma`` since that sensor's previous
detection is not used by the search (a sensor flickering on a boundary while the robot stands
repeats one observation; counting it again would make the search overconfident).

**Restart.** A search that has not handed back after ``max_travel`` metres of odometry
travel starts over from the next detection: the robot may have been carried again meanwhile,
or the particles lost the true pose. Restarts are counted.

**Off the floor** (``off_floor_below`` > 0). A lifted robot's ground sensors see no floor and
read far below the black level (on the Thymio about 0-30 against 60 on black), and the
colour changes they report meanwhile are no crossings of the map's boundaries. When every
sensor reads below ``off_floor_below`` at a sample, the search forgets its particles and uses
no detection until a sample with the robot back on the floor; the next detection then starts
it again. (A search started from a detection made in the air has no particle near the pose the
robot is put down at, and would only start over after ``max_travel``.)

**Hand-back.** Once at least ``min_detections`` detections have been used and the particle
cloud is concentrated (the largest position standard deviation below
``converged_position_sigma``, the heading's below ``converged_heading_sigma``), the EKF takes
the cloud's weighted mean pose and its covariance plus ``(hit_sigma)²`` on each position axis
(the spread of a crossing, which the cloud's own spread can fall below when the particles have
converged on one cell corner), uncorrelated with the rest of the state. A self-calibrating EKF
goes back at the alarm to the scale ratios and their covariance it had before the ``window``
detections that raised it (between the loss and the alarm the ratios absorb wrong updates) and
keeps them through the search and the hand-back (eq. (D.8) of docs/method/replay.md).

**Output.** While a search has particles the estimator's pose is the cloud's weighted mean
(moved by the odometry not yet applied to the particles) and its variances the cloud's: the
EKF's own state during a search is a prediction from a pose it has lost (or, from an unknown
start, the map's centre), while the cloud has all the search's evidence.

**Tracking** (``track``). The search that handed back keeps running on the same odometry and
detections, no longer restarted after ``max_travel``, and the estimator's pose stays the
cloud's (D.9): its particles carry their own wheel ratios and a wheel noise wider than the
EKF's, so it holds a heading the EKF, once confident, lets drift. The EKF still associates
and updates as before, only to watch for the next alarm, which drops the tracking cloud and
starts a new search.

**The cloud's own alarm** (``lost_travel`` > 0, with ``track``; (D.10) of
docs/method/replay.md). The EKF's alarm needs ``window`` detections, more than a kidnapping
lasts, and after a hand-back the EKF's heading variance is too small for its NIS to be trusted.
So the tracking cloud watches itself, with the mean likelihoods its updates already compute
(the weighted mean of ``L`` over the cloud): a colour check *disagrees* when the cloud's mean
colour likelihood is below ``lost_colour_likelihood`` (with ``colour_miss`` 0.5 and two
sensors, 0.4 means more than about half the cloud has both sensors on the wrong colour); a
detection disagrees when its mean crossing likelihood is below ``lost_crossing_likelihood``.
The cloud is lost after ``lost_travel`` metres of sensor travel of disagreeing colour checks in
a row, or ``lost_crossings`` disagreeing detections in a row; that is an alarm: the tracking
cloud is dropped and a new search starts, from the detection that raised it or from the next
one. The EKF's own alarm is not used while the cloud tracks. The same readings serve as for the
search (the colour each sensor last entered, the detections): nothing the Markov grid does not
see.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..estimation import particle_filter as pf
from .estimator_spec import RecoveryConfig

Array = NDArray[np.float64]


class AlarmMonitor:
    """The online divergence alarm (see the module docstring).

    Parameters
    ----------
    window
        Number of detections looked at.
    fraction
        Fraction of them that must be bad to raise the alarm.
    """

    def __init__(self, window: int, fraction: float) -> None:
        self.window = window
        self.fraction = fraction
        self.recent: deque[bool] = deque(maxlen=window)
        self.on = False

    def add(self, bad: bool) -> bool:
        """Record one detection; True when this one raises a new alarm."""
        self.recent.append(bad)
        frac = sum(self.recent) / self.window if len(self.recent) == self.window else 0.0
        if frac >= self.fraction and not self.on:
            self.on = True
            return True
        if frac < self.fraction:
            self.on = False
        return False

    def clear(self) -> None:
        """Forget the window (after a recovered pose was taken)."""
        self.recent.clear()
        self.on = False


@dataclass(frozen=True)
class RecoveryEvent:
    """One search, from its alarm to its hand-back (times in s on the odometry time line).

    Attributes
    ----------
    alarm_time
        The detection that raised the alarm (the search starts from it).
    handback_time
        When the EKF took the recovered pose (NaN: the run ended first).
    pose
        (3,) the pose handed back (m, m, rad, world frame); NaN when none.
    covariance
        (3, 3) its covariance as handed back.
    detections
        Detections the search used.
    travelled
        Odometry travel (m, mean of the wheels) during the search.
    particles
        Particles at the hand-back (or at the end).
    restarts
        Times the search started over.
    """

    alarm_time: float
    handback_time: float
    pose: Array
    covariance: Array
    detections: int
    travelled: float
    particles: int
    restarts: int = 0


class Search:
    """A running global search (see the module docstring).

    Parameters
    ----------
    cfg
        The recovery settings.
    rng
        The estimator's random generator (shared by every search of the run, so the run is
        reproducible from the dataset's seed).
    cmap
        The floor.
    p0, p1, normal
        (m, 2) the map's beams in the world frame (m) and their unit normals.
    offsets
        (k, 2) the sensors in the robot frame (m).
    axle
        Nominal axle length (m).
    colour
        (k,) int8, the colour each sensor last entered (1 white, 0 black, −1 not yet known);
        the estimator run updates it in place at every detection, the search reads it.
    alarm_time
        Time of the alarm (s).
    """

    def __init__(
        self,
        cfg: RecoveryConfig,
        rng: np.random.Generator,
        cmap: pf.CellMap,
        p0: Array,
        p1: Array,
        normal: Array,
        offsets: Array,
        *,
        axle: float,
        colour: NDArray[np.int8],
        alarm_time: float,
    ) -> None:
        self.cfg = cfg
        self.model = cfg.model
        self.rng = rng
        self.cmap = cmap
        self.beams = (p0, p1, normal)
        self.offsets = offsets
        self.axle = axle
        self.colour = colour
        self.alarm_time = alarm_time
        self.particles: pf.Particles | None = None
        self.pending = np.zeros(3)  # merged odometry (d_l, d_r, dt) not yet applied
        self.since_colour = 0.0
        self.sensor_moved = np.full(len(offsets), np.inf)
        #: (k,) each sensor's distance from the axle's middle (m): how far it sweeps per rad
        self.reach = np.hypot(offsets[:, 0], offsets[:, 1])
        self.used = 0
        self.travelled = 0.0
        self.since_start = 0.0
        self.restarts = 0
        #: after a hand-back with ``track``: the cloud follows the robot and never restarts
        self.tracking = False
        self._estimate: pf.PoseEstimate | None = None  # of the particles as they are now
        #: while tracking: odometry travel (m) of the colour checks disagreeing in a row, and
        #: the disagreeing detections in a row; :attr:`lost` once either is over its limit
        self.disagreeing = 0.0
        self.bad_crossings = 0
        self.lost = False

    # ---------------------------------------------------------------- odometry
    def add_motion(self, d_l: float, d_r: float, dt: float) -> None:
        """Take a piece of an odometry step (wheel travels in m, duration in s)."""
        self.pending += (d_l, d_r, dt)
        ds = 0.5 * abs(d_l + d_r)
        dth = abs(d_r - d_l) / self.axle
        self.travelled += ds
        self.since_start += ds
        swept = ds + dth * self.reach
        self.since_colour += float(swept.max())
        self.sensor_moved += swept
        if (
            self.particles is not None
            and not self.tracking
            and self.since_start > self.cfg.max_travel
        ):
            self.particles = None
            self._estimate = None
            self.used = 0
            self.restarts += 1
            self.pending[:] = 0.0
            return
        if self.particles is not None and self.since_colour >= self.model.colour_spacing:
            self._flush()
            step = self.since_colour
            self.since_colour = 0.0
            mean = pf.weigh_colours(
                self.particles, self.cmap, self.model, self.offsets, self.colour
            )
            self._estimate = None
            if self.tracking:
                bad = mean < np.log(self.cfg.lost_colour_likelihood)
                self.disagreeing = self.disagreeing + step if bad else 0.0
                self._watch()
            self._maybe_resample()

    def _flush(self) -> None:
        if self.particles is None:
            self.pending[:] = 0.0
            return
        d_l, d_r, dt = (float(v) for v in self.pending)
        if d_l != 0.0 or d_r != 0.0 or dt != 0.0:
            pf.predict(self.particles, self.rng, self.model, d_l, d_r, dt, self.axle)
            self._estimate = None
        self.pending[:] = 0.0

    # ---------------------------------------------------------------- evidence
    def report(self, sensor: int, entered_white: bool, velocity_body: Array) -> None:
        """One detection: start the particles from it, or weigh them by it."""
        off = (float(self.offsets[sensor, 0]), float(self.offsets[sensor, 1]))
        if self.particles is None:
            p0, p1, normal = self.beams
            self.particles = pf.initialise(
                self.rng, self.model, p0, p1, normal, off, velocity_body, entered_white
            )
            self.pending[:] = 0.0
            self.since_start = 0.0
        else:
            if self.sensor_moved[sensor] < self.model.hit_sigma:
                return
            self._flush()
            mean = pf.weigh_crossing(
                self.particles, self.cmap, self.model, off, velocity_body, entered_white
            )
            if self.tracking:
                bad = mean < np.log(self.cfg.lost_crossing_likelihood)
                self.bad_crossings = self.bad_crossings + 1 if bad else 0
                self._watch()
            self._maybe_resample()
        self._estimate = None
        self.sensor_moved[sensor] = 0.0
        self.used += 1

    def drop(self) -> None:
        """The robot is off the floor: forget the particles (the next detection, back on the
        floor, starts them again; counted as a restart when there were any)."""
        if self.particles is not None:
            self.restarts += 1
        self.particles = None
        self._estimate = None
        self.used = 0
        self.pending[:] = 0.0

    def _watch(self) -> None:
        """Raise :attr:`lost` when the tracking cloud's evidence says so (module docstring)."""
        cfg = self.cfg
        if cfg.lost_travel > 0.0 and (
            self.disagreeing >= cfg.lost_travel or self.bad_crossings >= cfg.lost_crossings
        ):
            self.lost = True

    def _maybe_resample(self) -> None:
        assert self.particles is not None
        if self.particles.ess() < 0.5 * len(self.particles):
            self.particles = pf.resample(self.particles, self.rng, self.model)
            self._estimate = None

    # ---------------------------------------------------------------- outcome
    def converged(self) -> pf.PoseEstimate | None:
        """The cloud's estimate when the hand-back conditions hold, else None."""
        if self.particles is None or self.used < self.cfg.min_detections:
            return None
        self._flush()
        est = self._cloud()
        if (
            est.position_sigma <= self.cfg.converged_position_sigma
            and est.heading_sigma <= self.cfg.converged_heading_sigma
        ):
            return est
        return None

    def _cloud(self) -> pf.PoseEstimate:
        """:func:`pipeline.estimation.particle_filter.estimate` of the particles, computed
        once per change of them."""
        assert self.particles is not None
        if self._estimate is None:
            self._estimate = pf.estimate(self.particles)
        return self._estimate

    def current(self) -> pf.PoseEstimate | None:
        """The cloud's estimate now, without touching the particles: their weighted mean
        (:func:`pipeline.estimation.particle_filter.estimate`) moved by the odometry not yet
        applied to them, at the nominal wheel scales and by the midpoint rule; None before
        the first detection."""
        if self.particles is None:
            return None
        est = self._cloud()
        d_l, d_r, _ = (float(v) for v in self.pending)
        if d_l == 0.0 and d_r == 0.0:
            return est
        ds = 0.5 * (d_l + d_r)
        dth = (d_r - d_l) / self.axle
        x, y, th = (float(v) for v in est.mean)
        mid = th + 0.5 * dth
        mean = np.array([x + ds * np.cos(mid), y + ds * np.sin(mid), th + dth])
        return pf.PoseEstimate(mean, est.covariance, est.scales)

    def handback_covariance(self, est: pf.PoseEstimate) -> Array:
        """The covariance handed to the EKF (see the module docstring)."""
        cov = est.covariance.copy()
        cov[0, 0] += self.model.hit_sigma**2
        cov[1, 1] += self.model.hit_sigma**2
        return cov

    def event(self, time: float, est: pf.PoseEstimate | None) -> RecoveryEvent:
        """The record of this search, ended at ``time`` with ``est`` (None: not recovered)."""
        n = len(self.particles) if self.particles is not None else 0
        if est is None:
            nan3 = np.full(3, np.nan)
            return RecoveryEvent(
                self.alarm_time,
                float("nan"),
                nan3,
                np.full((3, 3), np.nan),
                self.used,
                self.travelled,
                n,
                self.restarts,
            )
        return RecoveryEvent(
            self.alarm_time,
            time,
            est.mean.copy(),
            self.handback_covariance(est),
            self.used,
            self.travelled,
            n,
            self.restarts,
        )
