"""Robot models: the unicycle of eq. (1) and the e-puck differential drive of sec. V.

The models a scenario may name are listed in :data:`pipeline.robots.registry.ROBOTS` (one line
each, with the engine that simulates the model).
"""

from .epuck import EpuckParams, WheelSpeeds, midpoint_pose, wheel_speeds
from .unicycle import (
    STATE_DIM,
    STATE_NAMES,
    UnicycleJacobians,
    unicycle_jacobians,
    unicycle_rhs,
)

__all__ = [
    "STATE_DIM",
    "STATE_NAMES",
    "EpuckParams",
    "UnicycleJacobians",
    "WheelSpeeds",
    "midpoint_pose",
    "unicycle_jacobians",
    "unicycle_rhs",
    "wheel_speeds",
]
