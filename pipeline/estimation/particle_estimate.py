"""The particle set of :mod:`pipeline.estimation.particle_filter` summarised as one pose: its
weighted mean and covariance (the cloud's estimate, and what a hand-back to an EKF starts from)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .particle_filter import Particles

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PoseEstimate:
    """The particle set summarised: weighted mean pose ``(x, y, θ)`` (m, m, rad; circular
    mean of θ), its covariance (3, 3) (heading deviations wrapped), and the mean wheel scale
    ratios ``(k_l, k_r)``."""

    mean: Array
    covariance: Array
    scales: Array

    @property
    def position_sigma(self) -> float:
        """Square root of the largest eigenvalue of the position covariance (m)."""
        return float(np.sqrt(max(np.linalg.eigvalsh(self.covariance[:2, :2])[-1], 0.0)))

    @property
    def heading_sigma(self) -> float:
        """Standard deviation of the heading (rad)."""
        return float(np.sqrt(max(self.covariance[2, 2], 0.0)))


def estimate(pf: Particles, *, compiled: bool = True) -> PoseEstimate:
    """Weighted mean and covariance of the particle poses (``compiled``: in compiled passes,
    :func:`pipeline.estimation.particle_kernels.moments`, else with numpy)."""
    if compiled:
        from . import particle_kernels  # compiled: numba is imported on the first update only

        mean, cov, scales = particle_kernels.moments(pf.state, pf.log_weight)
        return PoseEstimate(mean, cov, scales)
    w = pf.weights()
    st = pf.state
    th = float(np.arctan2(_wsum(w, np.sin(st[2])), _wsum(w, np.cos(st[2]))))
    mean = np.array([_wsum(w, st[0]), _wsum(w, st[1]), th])
    dev = (
        st[0] - mean[0],
        st[1] - mean[1],
        np.remainder(st[2] - th + np.pi, 2 * np.pi) - np.pi,
    )
    cov = np.empty((3, 3))
    for a in range(3):
        wa = w * dev[a]
        for b in range(a, 3):
            cov[a, b] = cov[b, a] = _wsum(wa, dev[b])
    return PoseEstimate(mean, cov, np.array([_wsum(w, st[3]), _wsum(w, st[4])]))


def _wsum(a: Array, b: Array) -> float:
    """``Σ a_i b_i`` without BLAS (whose threads cost more than they gain on shared cores)."""
    return float(np.einsum("i,i->", a, b))
