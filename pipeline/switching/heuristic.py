"""The mode-sequence heuristic of sec. IV-C: initial sequence from the tangent ray, then
optimize → remove collapsed modes → insert modes where the robot is far from x_d.

1. *Initial sequence* (:mod:`pipeline.switching.tangent`). The ray from ``q_d(t)`` along
   ``θ_d(t)`` falls between two landmarks; each stretch of x_d with one pair is a segment, and
   each segment gets four equally spaced switches alternating between its pair (the paper's
   "four equidistant time switches per segment"), the landmark nearer the tangent first.
2. *Iterate*: optimize the switching times (warm-started, :func:`optimize_switching_times`);
   remove every mode whose duration fell below the minimum dwell (its time goes to its
   neighbours) and merge adjacent identical modes; if nothing was removed, split every mode
   whose segment cost exceeds the threshold into three, the middle third (from τ_i + L/3 to
   τ_i + 2L/3, L = τ_{i+1} − τ_i) chasing the other landmark of the pair there; stop when nothing
   changes, the cost is below ε (the optimum chatters, [3]), or the round limit is reached.

The paper writes the inserted interval as from ``(1/3)(τ_i + τ_{i+1})`` to ``(2/3)(τ_i + τ_{i+1})``,
which is not inside the segment in general; we read it as the middle third. Eqs. (H.1)-(H.5) of
docs/method/heuristic.md.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cost import CostEvaluation, evaluate_switching_cost
from .defaults import HeuristicOptions as HeuristicOptions
from .optimize import SwitchingResult, optimize_switching_times
from .problem import TrackingProblem
from .sequences import COLLAPSED, ModeDurations, ModeTimes, drop_collapsed, merge_identical
from .tangent import initial_schedule, other_landmark

#: Relative difference of cost below which two rounds' schedules tie: the earlier stays the best.
#: A removal round that drops only modes of zero length costs what the round before did, to the
#: last bits, and which of the two was kept followed those bits.
COST_TIE = 1e-10


class Spent(ABC):
    """Newton iterations and trajectory simulations summed over the parts of a result."""

    @abstractmethod
    def _parts(self) -> Sequence[Any]:
        """The parts (each with ``iterations`` and ``evaluations``) the result is made of."""

    @property
    def iterations(self) -> int:
        """Newton iterations over all parts (rounds, windows)."""
        return sum(int(r.iterations) for r in self._parts())

    @property
    def evaluations(self) -> int:
        """Trajectory simulations over all parts (rounds, windows)."""
        return sum(int(r.evaluations) for r in self._parts())


@dataclass(frozen=True)
class HeuristicResult(Spent):
    """The schedule found, the last optimization, and one record per round."""

    sequence: list[int]
    tau: NDArray[np.float64]
    cost: float
    initial_cost: float
    rounds: list[dict[str, Any]]
    optimizations: list[SwitchingResult] = field(default_factory=list)
    initial_sequence: list[int] = field(default_factory=list)
    initial_tau: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def _parts(self) -> Sequence[SwitchingResult]:
        return self.optimizations


@dataclass(frozen=True)
class _Run:
    """What every round of one heuristic run shares: the problem and the options."""

    problem: TrackingProblem
    opt: HeuristicOptions

    def optimize(self, seq: list[int], dur: NDArray[np.float64]) -> SwitchingResult:
        """One round's optimization of the times, warm-started at the durations ``dur``."""
        opt = self.opt
        tau0 = self.problem.t0 + np.cumsum(dur)[:-1]
        return optimize_switching_times(
            self.problem.switching(seq),
            tau0,
            max_iter=opt.inner_max_iter,
            steps=opt.steps,
            gtol=opt.gtol,
            ftol=0.0,
            cut_radius=opt.cut_radius,
        )

    def evaluate(self, seq: list[int], tau: NDArray[np.float64]) -> CostEvaluation:
        """The cost (no derivatives) of the schedule ``(seq, tau)``."""
        return evaluate_switching_cost(
            self.problem.switching(seq), tau, order=0, steps=self.opt.steps
        )


def _remove_short(
    seq: list[int], dur: NDArray[np.float64], min_dwell: float
) -> tuple[ModeDurations, int] | None:
    """The schedule without its modes shorter than ``min_dwell`` (their time to a kept
    neighbour, identical neighbours merged) and how many went, or None if none is short."""
    short = dur < min_dwell
    if not (short.any() and len(seq) > 1):
        return None
    keep = ~short
    new_dur = dur.copy()
    for i in np.flatnonzero(short):  # give a removed mode's time to a kept neighbour
        nbrs = [j for j in (i - 1, i + 1) if 0 <= j < len(seq) and keep[j]]
        if nbrs:
            new_dur[nbrs[0]] += new_dur[i]
        else:
            keep[i] = True
    kept = merge_identical([s for s, k in zip(seq, keep, strict=True) if k], new_dur[keep])
    return kept, int(short.sum())


def _insert_modes(
    run: _Run, seq: list[int], dur: NDArray[np.float64], tau: NDArray[np.float64]
) -> tuple[ModeDurations, int] | None:
    """The schedule with the other landmark inserted in the middle third of every mode whose
    segment cost exceeds the threshold (in time order while the schedule stays within
    ``max_modes``), and how many were inserted, or None if none was."""
    opt, problem = run.opt, run.problem
    lm, t, xd = problem.landmarks, problem.desired_t, problem.desired_x
    ev = run.evaluate(seq, tau)
    over = [
        int(i)
        for i in np.argsort(-ev.segment_costs)
        if ev.segment_costs[i] > opt.insert_threshold and dur[i] > 3 * opt.min_dwell
    ]
    new_seq: list[int] = []
    split: list[float] = []
    inserted = 0
    bounds = np.concatenate([[problem.t0], tau, [problem.tf]])
    for idx, (mode, d) in enumerate(zip(seq, dur, strict=True)):
        if idx in over and len(seq) + 2 * (inserted + 1) <= opt.max_modes:
            mid_t = 0.5 * (bounds[idx] + bounds[idx + 1])
            k = min(int(np.searchsorted(t, mid_t)), len(t) - 1)
            other = other_landmark(lm, xd[k], mode)
            if other != mode:
                new_seq += [mode, other, mode]
                split += [d / 3, d / 3, d / 3]
                inserted += 1
                continue
        new_seq.append(mode)
        split.append(float(d))
    if inserted == 0:
        return None
    return merge_identical(new_seq, split), inserted


def _next_schedule(
    run: _Run,
    seq: list[int],
    res: SwitchingResult,
    last_action: str,
    improved: bool,
) -> tuple[str, ModeDurations | None]:
    """What a round does after its optimization: the action (for the round's record) and the
    next round's schedule, or None to stop."""
    opt = run.opt
    dur = res.durations.copy()
    if last_action.startswith("inserted") and not improved:
        return "insertion did not pay: stop", None
    if res.cost < opt.epsilon:
        return "cost below epsilon", None
    removed = _remove_short(seq, dur, opt.min_dwell)
    if removed is not None:
        return f"removed {removed[1]} mode(s)", removed[0]
    inserted = _insert_modes(run, seq, dur, res.tau)
    if inserted is None:
        return "no change", None
    return f"inserted {inserted[1]} mode(s)", inserted[0]


def _run_rounds(
    run: _Run, seq: list[int], dur: NDArray[np.float64]
) -> tuple[
    list[dict[str, Any]], list[SwitchingResult], tuple[float, list[int], NDArray[np.float64]]
]:
    """The optimize/remove/insert rounds from ``(seq, dur)``: one record and one optimization
    per round, and the best (cost, sequence, durations) seen."""
    opt = run.opt
    rounds: list[dict[str, Any]] = []
    results: list[SwitchingResult] = []
    best: tuple[float, list[int], NDArray[np.float64]] | None = None
    last_action = ""
    for rnd in range(1, opt.max_rounds + 1):
        res = run.optimize(seq, dur)
        results.append(res)
        improved = best is None or res.cost < best[0] * (1.0 - opt.min_improvement)
        if best is None or res.cost < best[0] * (1.0 - COST_TIE):
            best = (res.cost, list(seq), res.durations.copy())
        action, following = _next_schedule(run, seq, res, last_action, improved)
        rounds.append(
            {
                "round": rnd,
                "modes": len(seq),
                "cost_before": res.initial_cost,
                "cost": res.cost,
                "iterations": res.iterations,
                "converged": res.converged,
                "action": action,
            }
        )
        if following is None:
            break
        seq, dur = following
        last_action = action
    assert best is not None
    return rounds, results, best


def run_heuristic(
    problem: TrackingProblem,
    *,
    options: HeuristicOptions | None = None,
    start: tuple[Sequence[int], ArrayLike] | None = None,
) -> HeuristicResult:
    """Build and refine a mode sequence tracking the sampled x_d (sec. IV-C).

    Parameters
    ----------
    problem
        The modes (one per landmark), the landmarks, x_d's samples (the horizon is
        ``[desired_t[0], desired_t[-1]]``), the start and the cost.
    options
        The heuristic's parameters (default :class:`HeuristicOptions`).
    start
        Optional initial (sequence, durations (s)) instead of the tangent-ray construction.
    """
    opt = options or HeuristicOptions()
    run = _Run(problem, opt)
    t0, tf = problem.t0, problem.tf
    if start is None:
        seq, dur = initial_schedule(
            problem.landmarks,
            problem.desired_t,
            problem.desired_x,
            switches_per_segment=opt.switches_per_segment,
            min_segment=opt.min_segment,
        )
    else:
        seq, dur = list(start[0]), np.asarray(start[1], dtype=float)
    initial = ModeTimes(list(seq), t0 + np.cumsum(dur)[:-1])
    rounds, results, best = _run_rounds(run, seq, dur)
    seq, dur = drop_collapsed(best[1], best[2], tol=COLLAPSED * (tf - t0))
    tau = t0 + np.cumsum(dur)[:-1]
    return HeuristicResult(
        sequence=seq,
        tau=tau,
        cost=run.evaluate(seq, tau).cost,
        initial_cost=results[0].initial_cost,
        rounds=rounds,
        optimizations=results,
        initial_sequence=initial.sequence,
        initial_tau=initial.times,
    )
