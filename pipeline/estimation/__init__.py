"""Localization from beam crossings (paper sec. III): compass fix, no-compass poses, Kalman view.

The names below are imported from their modules on first use
(:func:`pipeline.lazy_exports.lazy_exports`): the scenario parser reads the estimators' names
from :mod:`.registry` without loading the sec. III solvers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy_exports import lazy_exports

if TYPE_CHECKING:
    from .compass import eq3_fix, fix_with_compass, intercept_offsets
    from .ekf import FilterpyBeamEKF, beam_measurement, ekf_beam_update, odometry_predict
    from .kalman import beam_update, eq7_update, project_onto_line
    from .lines import normalize_lines, rotation
    from .no_compass import poses_without_compass, residual_polynomial

_NAMES = {
    "eq3_fix": "compass",
    "fix_with_compass": "compass",
    "intercept_offsets": "compass",
    "FilterpyBeamEKF": "ekf",
    "beam_measurement": "ekf",
    "ekf_beam_update": "ekf",
    "odometry_predict": "ekf",
    "beam_update": "kalman",
    "eq7_update": "kalman",
    "project_onto_line": "kalman",
    "normalize_lines": "lines",
    "rotation": "lines",
    "poses_without_compass": "no_compass",
    "residual_polynomial": "no_compass",
}
__getattr__ = lazy_exports(__name__, _NAMES)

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
