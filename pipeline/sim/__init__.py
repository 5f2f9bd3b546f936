"""Simulation engines and their metrics.

A scenario through the simulate stage: :mod:`.epuck_setup` reads it (with its schedule and x_d)
into an :class:`~.epuck_config.EpuckConfig`, the engines' only input; :mod:`.montecarlo` runs
every condition over the seeds on an engine (:mod:`.epuck_engine`, the batched numpy model;
:mod:`.epuck_compiled`, the same compiled; :mod:`.epuck_filterpy`, one seed on filterpy, for the
tests; the ``replanning`` conditions re-plan with :mod:`.epuck_replanning`);
:mod:`.epuck_metrics` and :mod:`.epuck_metrics_consistency` turn the runs into tables.
:mod:`.metrics` (exported here) holds the tracking metrics of one noiseless trajectory.
"""

from .metrics import TrackingMetrics, tracking_metrics, trapezoid

__all__ = ["TrackingMetrics", "tracking_metrics", "trapezoid"]
