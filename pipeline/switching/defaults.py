"""The default parameters of the switching-time optimizer (sec. IV-B), stated once.

Two kinds of caller leave them out, and three numbers differ between the two on purpose:

* a *library* call (:func:`pipeline.switching.optimize_switching_times`,
  :class:`pipeline.switching.heuristic.HeuristicOptions`, the cost's evaluation) takes
  :data:`DEFAULT_STEPS` RK4 steps per mode, :data:`MAX_ITER` Newton iterations and at most
  :data:`MAX_MODES` modes: the tests and benchmarks of the switching package are written
  against these;
* a *scenario* whose ``[optimize]`` table leaves them out (:class:`pipeline.specs.OptimizeSpec`)
  takes :data:`SCENARIO_STEPS`, :data:`SCENARIO_MAX_ITER` (the ``times`` method) and
  :data:`SCENARIO_MAX_MODES`: the shipped scenarios fig1, fig3, fig4 and fig5 rely on them, so
  their committed schedules (results/reference) were computed with them.

Changing a number of either set changes results: the scenario set the shipped schedules, the
library set what the tests expect. The re-planner's :data:`REPLAN_STEPS` is a run-time compute
budget (:class:`pipeline.control.replanning.ReplanOptions` says why 10). Every other default of
the heuristic is one field of :class:`~pipeline.switching.heuristic.HeuristicOptions`, which
scenarios share.
"""

from __future__ import annotations

#: RK4 steps per mode segment of a library call that does not say.
DEFAULT_STEPS = 40
#: RK4 steps per mode segment of a scenario whose ``[optimize]`` table does not say.
SCENARIO_STEPS = 30
#: Newton iterations of a library call of the optimizer (and per heuristic round).
MAX_ITER = 100
#: Newton iterations of a scenario's ``times`` method when its ``[optimize]`` table does not say.
SCENARIO_MAX_ITER = 50
#: Most modes the heuristic inserts up to (per window), library call.
MAX_MODES = 40
#: Most modes the heuristic inserts up to (per window), scenario.
SCENARIO_MAX_MODES = 30
#: Tolerance on the reduced gradient (J/s), library and scenario alike.
GTOL = 1e-8
#: RK4 steps per segment of a re-plan's window cost.
REPLAN_STEPS = 10

__all__ = [
    "DEFAULT_STEPS",
    "GTOL",
    "MAX_ITER",
    "MAX_MODES",
    "REPLAN_STEPS",
    "SCENARIO_MAX_ITER",
    "SCENARIO_MAX_MODES",
    "SCENARIO_STEPS",
]
