"""Tracking metrics of a sampled trajectory against the desired trajectory x_d."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


def trapezoid(y: NDArray[np.float64], t: NDArray[np.float64]) -> float:
    """Trapezoidal integral of samples ``y`` over times ``t``."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


@dataclass(frozen=True)
class TrackingMetrics:
    """Position tracking error ``‖q − q_d‖`` (m) and the weighted cost (eq. 16, squared).

    Attributes
    ----------
    rms, max, final
        Time-weighted RMS, maximum and final position error (m).
    cost
        ``∫ (x − x_d)ᵀ W (x − x_d) dt`` by the trapezoidal rule on the samples.
    """

    rms: float
    max: float
    final: float
    cost: float


def tracking_metrics(
    t: ArrayLike, x: ArrayLike, xd: ArrayLike, weight: ArrayLike
) -> TrackingMetrics:
    """Metrics of states ``x`` (N, 5) against the desired states ``xd`` (N, 5) at times ``t``
    (N,) (s), with the cost weight ``weight`` (the W diagonal (5,) or W (5, 5))."""
    tt = np.asarray(t, dtype=float)
    e = np.asarray(x, dtype=float) - np.asarray(xd, dtype=float)
    pos = np.hypot(e[:, 0], e[:, 1])
    span = float(tt[-1] - tt[0])
    rms = float(np.sqrt(trapezoid(pos**2, tt) / span)) if span > 0 else float(pos[0])
    w = np.asarray(weight, dtype=float)
    integrand = (
        np.einsum("ni,i,ni->n", e, w, e) if w.ndim == 1 else np.einsum("ni,ij,nj->n", e, w, e)
    )
    return TrackingMetrics(rms, float(pos.max()), float(pos[-1]), trapezoid(integrand, tt))
