"""Robot models: the unicycle of eq. (1) and the e-puck differential drive of sec. V."""

from .epuck import EpuckParams, midpoint_pose, wheel_speeds
from .unicycle import STATE_DIM, STATE_NAMES, unicycle_jacobians, unicycle_rhs

__all__ = [
    "STATE_DIM",
    "STATE_NAMES",
    "EpuckParams",
    "midpoint_pose",
    "unicycle_jacobians",
    "unicycle_rhs",
    "wheel_speeds",
]
