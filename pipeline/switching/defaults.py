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
the heuristic is one field of :class:`HeuristicOptions`, which scenarios share. The module imports
the standard library only, so the scenario parser reads these without loading the optimizer.
"""

from __future__ import annotations

from dataclasses import dataclass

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


@dataclass(frozen=True, kw_only=True)
class HeuristicOptions:
    """Parameters of the sec. IV-C heuristic (:mod:`pipeline.switching.heuristic`); their
    defaults serve scenarios too (see above).

    Attributes
    ----------
    switches_per_segment
        Equally spaced switches per tangent-pair segment of the initial sequence (paper: 4).
    min_dwell
        Modes shorter than this (s) after an optimization are removed.
    insert_threshold
        A mode whose segment cost exceeds this (units of J) gets a mode inserted.
    epsilon
        Stop once the cost is below this (the paper's ε).
    max_rounds
        Limit on optimize/remove/insert rounds.
    max_modes
        No insertion beyond this many modes.
    min_segment
        Tangent-pair segments shorter than this (s) are merged into their neighbours.
    inner_max_iter
        Newton iterations per round (warm-started, so rounds need not converge tightly).
    steps
        RK4 steps per mode segment.
    gtol
        Reduced-gradient tolerance of each round's optimization (J/s): tight, so that a round
        ends at its stationary point and the decisions that follow do not depend on rounding.
    cut_radius
        Each round's optimization shrinks its trust radius after a step cut at a closing mode
        (eq. (N.10a) of docs/method/trust-region.md): a long horizon of repeated loops needs it
        for a schedule that does not depend on rounding; off, a short horizon keeps the local
        optimum its wider steps reach.
    min_improvement
        Stop when an insertion round lowers the best cost by less than this fraction (the
        insert/remove cycle has stopped paying); the best schedule seen is returned.
    """

    switches_per_segment: int = 4
    min_dwell: float = 0.05
    insert_threshold: float = 0.01
    epsilon: float = 1e-4
    max_rounds: int = 8
    max_modes: int = MAX_MODES
    min_segment: float = 1.0
    inner_max_iter: int = MAX_ITER
    steps: int = DEFAULT_STEPS
    min_improvement: float = 0.01
    gtol: float = GTOL
    cut_radius: bool = False


__all__ = [
    "DEFAULT_STEPS",
    "GTOL",
    "MAX_ITER",
    "MAX_MODES",
    "REPLAN_STEPS",
    "SCENARIO_MAX_ITER",
    "SCENARIO_MAX_MODES",
    "SCENARIO_STEPS",
    "HeuristicOptions",
]
