"""Robot models: the unicycle of eq. (1)."""

from .unicycle import STATE_DIM, STATE_NAMES, unicycle_jacobians, unicycle_rhs

__all__ = ["STATE_DIM", "STATE_NAMES", "unicycle_jacobians", "unicycle_rhs"]
