"""What an estimator sees of a recorded run and what it makes of it (world frame, SI units):
the run's inputs (:class:`ReplayInputs`), the outcome of each detection
(:class:`DetectionOutcomes`, coded by :data:`STATUS_CODES`) and the estimator's run
(:class:`EstimatorRun`). The EKFs fill them in :mod:`pipeline.replay.estimator`, the Markov grid
in :mod:`pipeline.replay.markov_replay`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..estimation.odometry_filters import WheelTravels
from ..estimation.particle_filter import CellMap
from .detections import Detections
from .recovery import RecoveryEvent

Array = NDArray[np.float64]

#: Status codes of a detection in an estimator run.
STATUS_CODES = {"unused": 0, "accepted": 1, "no-candidate": 2, "ambiguous": 3, "searching": 4}
#: Status code → name.
STATUS_NAMES = {v: k for k, v in STATUS_CODES.items()}


@dataclass(frozen=True)
class ReplayInputs:
    """Everything an estimator sees of a run (world frame, SI units).

    Attributes
    ----------
    t
        (n,) sample times (s).
    travels
        The odometry's wheel travels of each step, from sample ``k`` to ``k + 1``.
    detections
        The detections, their times on the odometry's time line (s).
    offsets
        (k, 2) sensor positions ``(f, l)`` in the robot frame (m).
    p0, p1, normal
        (s, 2) beam segments in the world frame (m) and unit normals into white.
    axle
        Nominal axle length (m).
    start
        (3,) initial pose (m, m, rad).
    cells
        The floor as cells in the world frame (needed by estimators that recover).
    alarm_window, alarm_fraction
        The divergence alarm: this fraction of the last ``alarm_window`` detections bad.
    readings
        (n, k) raw ground-sensor readings at the pose of each sample (the sensor lag
        removed; needed by the ``markov-grid`` estimator, which reads them directly).
    """

    t: Array
    travels: WheelTravels
    detections: Detections
    offsets: Array
    p0: Array
    p1: Array
    normal: Array
    axle: float
    start: Array
    cells: CellMap | None = None
    alarm_window: int = 10
    alarm_fraction: float = 0.7
    readings: Array | None = None


@dataclass(frozen=True)
class DetectionOutcomes:
    """What an estimator made of each of the run's detections.

    Attributes
    ----------
    status
        (m,) :data:`STATUS_CODES` per detection.
    segment
        (m,) associated segment or −1.
    d2
        (m,) χ² (2 dof) of the best candidate (inf when none).
    innovation, innovation_var
        (m,) innovation (m) and its variance (m²) of each accepted detection (NaN otherwise).
    """

    status: NDArray[np.int64]
    segment: NDArray[np.int64]
    d2: Array
    innovation: Array
    innovation_var: Array

    @classmethod
    def unused(cls, m: int) -> DetectionOutcomes:
        """The outcomes of ``m`` detections not used yet (to be filled in as they come)."""
        return cls(
            np.zeros(m, dtype=np.int64),
            np.full(m, -1, dtype=np.int64),
            np.full(m, np.inf),
            np.full(m, np.nan),
            np.full(m, np.nan),
        )

    @property
    def nis(self) -> Array:
        """(m,) normalized innovation squared of each accepted detection (NaN otherwise)."""
        return np.asarray(self.innovation**2 / self.innovation_var)


@dataclass(frozen=True)
class EstimatorRun:
    """One estimator's trajectory and what it made of each detection.

    Attributes
    ----------
    name, kind
        From the dataset file.
    states
        (n, d) state after each sample (d = 3, or 6 with the scale ratios).
    variances
        (n, d) diagonal of the covariance after each sample.
    outcomes
        What it made of each detection.
    alarms
        Times (s) of the divergence alarms (online; none for odometry-only).
    recoveries
        The searches of a recovering estimator, one per alarm it answered.
    searching
        (n,) whether a search was running after each sample.
    converged
        (n,) whether the estimator reported itself localized after each sample (an EKF:
        not searching and, from an unknown start, after its first hand-back; the Markov grid:
        its self-confidence at or above its threshold).
    confidence
        (n,) the self-confidence reported (1 or 0 for an EKF, (W.7) for the grid).
    step_seconds
        CPU time (s, of the replaying thread) of each update of the estimator, measured in
        the run (machine-dependent: kept out of the tables).
    """

    name: str
    kind: str
    states: Array
    variances: Array
    outcomes: DetectionOutcomes
    alarms: tuple[float, ...] = ()
    recoveries: tuple[RecoveryEvent, ...] = ()
    searching: NDArray[np.bool_] | None = None
    converged: NDArray[np.bool_] | None = None
    confidence: Array | None = None
    step_seconds: Array | None = None
