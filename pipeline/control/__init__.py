"""LQR landmark-chasing primitives (paper sec. IV-A and eq. 17)."""

from .chase import ChaseField, ChaseParameters, chase_features, chase_modes
from .lqr import chase_linear_model, finite_horizon_riccati, lqr_gain

__all__ = [
    "ChaseField",
    "ChaseParameters",
    "chase_features",
    "chase_linear_model",
    "chase_modes",
    "finite_horizon_riccati",
    "lqr_gain",
]
