"""The sampled layout objective: the filter's Monte Carlo RMS position error on a declared set
of design robots, for a filter whose linearized score does not predict its Monte Carlo error
(the pose-only filter on robots with ratio errors: eq. (G.8) ff. of
docs/method/layout-design.md).

**Design robots.** ``robots`` seeds, each a robot whose wheel and axle ratios are drawn from the
filter's prior exactly as the validation's are (:func:`~pipeline.design.validation.prior_robots`),
with the scenario's random wheel error, sensor and filter models. Robot ``i``'s seed sequence is
``SeedSequence(seed, spawn_key=(DESIGN_BRANCH, i))`` with ``seed`` the search's root seed: a
spawn key of two words, where every validation robot's is one word (``spawn_key=(i,)`` of the
validation's root, :func:`~pipeline.design.validation.run_candidates`). Numpy pads the root's
entropy to the pool size before it appends the spawn key, so a design robot's assembled entropy is
never a validation robot's (one word longer), whatever the two roots, and their 128-bit states
could agree only by a collision of the hash: no design robot is a validation robot, and the
validation stays a test on robots the design never saw.

**Common random numbers.** Every layout is scored on the same robots, and a robot's true motion
does not depend on the markings (:class:`~pipeline.sim.epuck.config.SeedStreams`), so the score
is a deterministic function of the layout (what CMA-ES needs): the same layout gives the same
bits, and two layouts differ only by what their markings tell the filter.

**The score** is the mean over the design robots of each robot's RMS position error over the
run (m; ``estimate_rms_m``, the validation's measure), so the design minimizes the estimate of
the quantity the validation's paired difference compares. Every layout runs on the compiled
engine when the filter has a kernel (:func:`~pipeline.sim.montecarlo.run_monte_carlo`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..sim.epuck.config import EpuckConfig, MarkingSet
from ..sim.montecarlo import run_monte_carlo
from .layouts import Layout
from .validation import prior_robots

Array = NDArray[np.float64]

#: The first word of every design robot's two-word spawn key (module docstring).
DESIGN_BRANCH = 7


def design_trials(seed: int, robots: int) -> list[np.random.SeedSequence]:
    """The seed sequences of the ``robots`` design robots of the search root ``seed``."""
    return [np.random.SeedSequence(seed, spawn_key=(DESIGN_BRANCH, i)) for i in range(robots)]


class SampledObjective:
    """The Monte Carlo RMS of the filter ``condition`` on the design robots (module docstring).

    Parameters
    ----------
    cfg
        The scenario resolved for the engine (its markings are replaced by each layout's).
    condition
        The registered filter scored.
    robots
        Number of design robots.
    seed
        The search's root seed (:func:`design_trials`).
    scenario
        The scenario's name (a column of the runs).
    n_threads
        Threads of the compiled engine (default: :func:`~pipeline.sim.threads.threads`); the
        scores do not depend on it.
    """

    def __init__(
        self,
        cfg: EpuckConfig,
        condition: str,
        *,
        robots: int,
        seed: int,
        scenario: str,
        n_threads: int | None = None,
    ) -> None:
        self.world = prior_robots(cfg)
        self.condition = condition
        self.trials = design_trials(seed, robots)
        self.ids = np.arange(robots, dtype=np.int64)
        self.scenario = scenario
        self.evaluations = 0
        self.n_threads = n_threads

    def robot_rms(self, layout: Layout) -> Array:
        """Each design robot's RMS position error over the run (m) with ``layout``, (robots,)."""
        marked = dataclasses.replace(self.world, markings=MarkingSet.from_beams(layout.beams()))
        mc = run_monte_carlo(
            marked,
            self.trials,
            self.ids,
            self.scenario,
            conditions=[self.condition],
            n_threads=self.n_threads,
        )
        self.evaluations += 1
        runs = mc.runs.sort_values("seed")
        return np.asarray(runs["estimate_rms_m"].to_numpy(dtype=float))

    def scores(self, layouts: Sequence[Layout]) -> Array:
        """The mean over the design robots of their RMS error (m), per layout (L,)."""
        return np.array([float(np.mean(self.robot_rms(lay))) for lay in layouts])
