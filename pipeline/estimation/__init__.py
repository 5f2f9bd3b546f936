"""Localization from beam crossings (paper sec. III): compass fix, no-compass poses, Kalman view."""

from .compass import eq3_fix, fix_with_compass, intercept_offsets
from .ekf import FilterpyBeamEKF, beam_measurement, ekf_beam_update, odometry_predict
from .kalman import beam_update, eq7_update, project_onto_line
from .lines import normalize_lines, rotation
from .no_compass import poses_without_compass, residual_polynomial

__all__ = [
    "FilterpyBeamEKF",
    "beam_measurement",
    "beam_update",
    "ekf_beam_update",
    "eq3_fix",
    "eq7_update",
    "fix_with_compass",
    "intercept_offsets",
    "normalize_lines",
    "odometry_predict",
    "poses_without_compass",
    "project_onto_line",
    "residual_polynomial",
    "rotation",
]
