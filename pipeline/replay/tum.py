"""Trajectories in the TUM format, and their errors computed by evo.

A replay writes the truth and every estimate as TUM trajectory files (one pose a line,
``timestamp x y z qx qy qz qw``: time in s, position in m in the motion-capture frame, z = 0,
the unit quaternion of a rotation by the heading θ about z, ``(0, 0, sin θ/2, cos θ/2)``), so
that tools made for odometry and SLAM evaluation read them. :func:`evo_errors` computes the
absolute and relative pose errors (APE, RPE) with evo (``evo.core.metrics``), the maintained
library behind ``evo_ape`` and ``evo_rpe``, with no alignment (the estimates start at the
truth's initial pose and live in its frame). Its APE of the translation is the project's
position error: its RMS over the same samples is the whole-run position RMS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Travel (m) between the two poses of each relative pose error: the skip distance of the
#: shipped dataset files, a few cells of the 3 cm floor.
RPE_DELTA = 0.2


def tum_quaternions(theta: Array) -> Array:
    """(n, 4) unit quaternions (qx, qy, qz, qw) of rotations by ``theta`` (rad) about z."""
    half = 0.5 * np.asarray(theta, dtype=float)
    zero = np.zeros_like(half)
    return np.column_stack([zero, zero, np.sin(half), np.cos(half)])


def tum_text(t: Array, poses: Array) -> bytes:
    """A TUM trajectory file: one line ``timestamp x y z qx qy qz qw`` per sample of ``t``
    (s) and ``poses`` (n, ≥3: x, y in m and θ in rad first), z = 0."""
    q = tum_quaternions(poses[:, 2])
    rows = np.column_stack([t, poses[:, 0], poses[:, 1], np.zeros(len(t)), q])
    lines = [" ".join(f"{v:.9f}" for v in row) for row in rows]
    return ("\n".join(lines) + "\n").encode()


def _trajectory(t: Array, poses: Array):  # type: ignore[no-untyped-def]
    from evo.core.trajectory import PoseTrajectory3D

    q = tum_quaternions(poses[:, 2])
    return PoseTrajectory3D(
        positions_xyz=np.column_stack([poses[:, 0], poses[:, 1], np.zeros(len(t))]),
        orientations_quat_wxyz=q[:, [3, 0, 1, 2]],
        timestamps=np.asarray(t, dtype=float),
    )


@dataclass(frozen=True)
class EvoErrors:
    """Errors of an estimate against the truth computed by evo, without alignment.

    ``ape_translation_rms``, ``ape_translation_max`` (m) and ``ape_rotation_rms`` (deg): the
    absolute pose error's translation part (the position error) and rotation angle;
    ``rpe_translation_rms`` (m) and ``rpe_rotation_rms`` (deg): the relative pose error
    between poses ``RPE_DELTA`` m of travel apart (NaN when the path is too short)."""

    ape_translation_rms: float
    ape_translation_max: float
    ape_rotation_rms: float
    rpe_translation_rms: float
    rpe_rotation_rms: float


def evo_errors(t: Array, truth: Array, estimate: Array, *, delta: float = RPE_DELTA) -> EvoErrors:
    """evo's APE and RPE (:class:`EvoErrors`) of ``estimate`` against ``truth`` ((n, ≥3) poses
    x, y (m), θ (rad) at the times ``t`` (s), the same samples)."""
    from evo.core import metrics
    from evo.core.units import Unit

    ref, est = _trajectory(t, truth), _trajectory(t, estimate)
    rms, mx = metrics.StatisticsType.rmse, metrics.StatisticsType.max

    def stat(metric: metrics.PE, kind: metrics.StatisticsType) -> float:
        try:
            metric.process_data((ref, est))
        except metrics.MetricsException:
            return float("nan")
        return float(metric.get_statistic(kind))

    ape_t = metrics.APE(metrics.PoseRelation.translation_part)
    ape_r = metrics.APE(metrics.PoseRelation.rotation_angle_deg)
    rpe_t = metrics.RPE(metrics.PoseRelation.translation_part, delta, Unit.meters, all_pairs=False)
    rpe_r = metrics.RPE(
        metrics.PoseRelation.rotation_angle_deg, delta, Unit.meters, all_pairs=False
    )
    return EvoErrors(
        stat(ape_t, rms),
        float(ape_t.get_statistic(mx)),
        stat(ape_r, rms),
        stat(rpe_t, rms),
        stat(rpe_r, rms),
    )
