"""Simulation engines and their metrics."""

from .metrics import TrackingMetrics, tracking_metrics, trapezoid

__all__ = ["TrackingMetrics", "tracking_metrics", "trapezoid"]
