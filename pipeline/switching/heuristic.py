"""The mode-sequence heuristic of sec. IV-C: initial sequence from the tangent ray, then
optimize → remove collapsed modes → insert modes where the robot is far from x_d.

1. *Initial sequence.* The ray from ``q_d(t)`` along ``θ_d(t)`` falls between two landmarks:
   the first one counter-clockwise and the first one clockwise of it, seen from ``q_d(t)``. As t
   sweeps the horizon, the pair changes; each stretch with one pair is a segment of x_d. Each
   segment gets four equally spaced switches alternating between its pair (the paper's "four
   equidistant time switches per segment"), the landmark nearer the tangent first.
2. *Iterate*: optimize the switching times (warm-started, :func:`optimize_switching_times`);
   remove every mode whose duration fell below the minimum dwell (its time goes to its
   neighbours) and merge adjacent identical modes; if nothing was removed, split every mode
   whose segment cost exceeds the threshold into three, the middle third (from τ_i + L/3 to
   τ_i + 2L/3, L = τ_{i+1} − τ_i) chasing the other landmark of the pair there; stop when nothing
   changes, the cost is below ε (the optimum chatters, [3]), or the round limit is reached.

The paper writes the inserted interval as from ``(1/3)(τ_i + τ_{i+1})`` to ``(2/3)(τ_i + τ_{i+1})``,
which is not inside the segment in general; we read it as the middle third.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cost import DEFAULT_STEPS, QuadraticTracking, evaluate_switching_cost
from .modes import Mode
from .optimize import SwitchingResult, optimize_switching_times


@dataclass(frozen=True)
class HeuristicOptions:
    """Parameters of the sec. IV-C heuristic.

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
    min_improvement
        Stop when an insertion round lowers the best cost by less than this fraction (the
        insert/remove cycle has stopped paying); the best schedule seen is returned.
    """

    switches_per_segment: int = 4
    min_dwell: float = 0.05
    insert_threshold: float = 0.01
    epsilon: float = 1e-4
    max_rounds: int = 8
    max_modes: int = 40
    min_segment: float = 1.0
    inner_max_iter: int = 100
    steps: int = DEFAULT_STEPS
    min_improvement: float = 0.01
    gtol: float = 1e-8


@dataclass(frozen=True)
class HeuristicResult:
    """The schedule found, the last optimization, and one record per round."""

    sequence: list[int]
    tau: NDArray[np.float64]
    cost: float
    initial_cost: float
    rounds: list[dict[str, Any]]
    optimizations: list[SwitchingResult] = field(default_factory=list)
    initial_sequence: list[int] = field(default_factory=list)
    initial_tau: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @property
    def iterations(self) -> int:
        """Newton iterations over all rounds."""
        return sum(r.iterations for r in self.optimizations)

    @property
    def evaluations(self) -> int:
        """Trajectory simulations over all rounds."""
        return sum(r.evaluations for r in self.optimizations)


def tangent_pair(landmarks: NDArray[np.float64], xd: NDArray[np.float64]) -> NDArray[np.int64]:
    """For states ``xd`` (N, 5): the (counter-clockwise, clockwise) landmarks around the tangent
    ray, shape (N, 2)."""
    rel = landmarks[None, :, :] - xd[:, None, :2]
    bearing = np.arctan2(rel[..., 1], rel[..., 0])
    alpha = np.mod(bearing - xd[:, 2:3], 2 * np.pi)  # in [0, 2π): counter-clockwise angle
    left = np.argmin(alpha, axis=1)
    right = np.argmax(alpha, axis=1)
    return np.stack([left, right], axis=1).astype(np.int64)


def pair_segments(
    landmarks: NDArray[np.float64],
    t: NDArray[np.float64],
    xd: NDArray[np.float64],
    min_segment: float,
) -> list[tuple[float, float, tuple[int, int]]]:
    """Stretches of time with one tangent pair; stretches under ``min_segment`` are absorbed."""
    pairs = tangent_pair(landmarks, xd)
    keys = [tuple(sorted(map(int, p))) for p in pairs]
    segs: list[list[Any]] = []
    for i, key in enumerate(keys):
        if segs and segs[-1][2] == key:
            segs[-1][1] = float(t[i])
        else:
            segs.append([float(t[i]), float(t[i]), key])
    for i in range(1, len(segs)):
        segs[i][0] = segs[i - 1][1]
    segs[-1][1] = float(t[-1])
    changed = True
    while changed and len(segs) > 1:
        changed = False
        lengths = [s[1] - s[0] for s in segs]
        i = int(np.argmin(lengths))
        if lengths[i] < min_segment:
            if i == 0:
                segs[1][0] = segs[0][0]
            elif i == len(segs) - 1 or lengths[i - 1] >= lengths[i + 1]:
                segs[i - 1][1] = segs[i][1]
            else:
                segs[i + 1][0] = segs[i][0]
            del segs[i]
            changed = True
    merged: list[list[Any]] = []
    for s in segs:
        if merged and merged[-1][2] == s[2]:
            merged[-1][1] = s[1]
        else:
            merged.append(s)
    return [(s[0], s[1], (int(s[2][0]), int(s[2][1]))) for s in merged]


def merge_identical(
    sequence: Sequence[int], durations: ArrayLike
) -> tuple[list[int], NDArray[np.float64]]:
    """Merge adjacent identical modes (their durations add)."""
    d = np.asarray(durations, dtype=float)
    seq: list[int] = []
    out: list[float] = []
    for mode, dur in zip(sequence, d, strict=True):
        if seq and seq[-1] == mode:
            out[-1] += float(dur)
        else:
            seq.append(int(mode))
            out.append(float(dur))
    return seq, np.array(out)


#: Modes shorter than this fraction of the horizon count as collapsed (closed bounds of the
#: optimizer, which come back from switching times as durations of a few ulps).
COLLAPSED = 1e-8


def drop_collapsed(
    sequence: Sequence[int], durations: ArrayLike, tol: float
) -> tuple[list[int], NDArray[np.float64]]:
    """Remove modes of duration ≤ ``tol`` (s), giving their time to the preceding kept mode
    (the following one for a first mode), then merge adjacent identical modes."""
    d = np.asarray(durations, dtype=float)
    seq: list[int] = []
    out: list[float] = []
    carry = 0.0
    for mode, dur in zip(sequence, d, strict=True):
        if dur <= tol:
            if out:
                out[-1] += float(dur)
            else:
                carry += float(dur)
            continue
        seq.append(int(mode))
        out.append(float(dur) + carry)
        carry = 0.0
    if not seq:  # all collapsed: keep the longest
        i = int(np.argmax(d))
        return [int(sequence[i])], np.array([float(d.sum())])
    return merge_identical(seq, out)


def initial_schedule(
    landmarks: NDArray[np.float64],
    t: NDArray[np.float64],
    xd: NDArray[np.float64],
    switches_per_segment: int = 4,
    min_segment: float = 1.0,
) -> tuple[list[int], NDArray[np.float64]]:
    """(sequence, durations) of the paper's initial sequence σ⁰, τ⁰."""
    seq: list[int] = []
    dur: list[float] = []
    for a, b, (i, j) in pair_segments(landmarks, t, xd, min_segment):
        mid = min(int(np.searchsorted(t, 0.5 * (a + b))), len(t) - 1)
        rel = landmarks[[i, j]] - xd[mid, :2]
        off = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - xd[mid, 2]))))
        first, second = (i, j) if off[0] <= off[1] else (j, i)
        n = switches_per_segment + 1
        for k in range(n):
            seq.append(first if k % 2 == 0 else second)
            dur.append((b - a) / n)
    return merge_identical(seq, dur)


def _other_landmark(
    landmarks: NDArray[np.float64], state: NDArray[np.float64], current: int
) -> int:
    left, right = (int(v) for v in tangent_pair(landmarks, state[None, :])[0])
    if current == left:
        return right
    if current == right:
        return left
    rel = landmarks[[left, right]] - state[:2]
    off = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - state[2]))))
    return left if off[0] <= off[1] else right


def run_heuristic(
    modes: Sequence[Mode],
    landmarks: ArrayLike,
    desired_t: ArrayLike,
    desired_x: ArrayLike,
    x0: ArrayLike,
    cost: QuadraticTracking,
    options: HeuristicOptions | None = None,
    start: tuple[list[int], NDArray[np.float64]] | None = None,
) -> HeuristicResult:
    """Build and refine a mode sequence tracking the sampled reference (sec. IV-C).

    Parameters
    ----------
    modes
        One chase mode per landmark, in landmark order.
    landmarks
        Landmark positions (n, 2), m.
    desired_t, desired_x
        x_d sampled on its horizon: times (N,) and states (N, 5); the horizon is
        ``[desired_t[0], desired_t[-1]]``.
    x0
        Initial state.
    cost
        The tracking cost (its reference must agree with the samples).
    start
        Optional initial (sequence, durations) instead of the tangent-ray construction.
    """
    opt = options or HeuristicOptions()
    lm = np.asarray(landmarks, dtype=float).reshape(-1, 2)
    t = np.asarray(desired_t, dtype=float)
    xd = np.asarray(desired_x, dtype=float)
    t0, tf = float(t[0]), float(t[-1])
    if start is None:
        seq, dur = initial_schedule(lm, t, xd, opt.switches_per_segment, opt.min_segment)
    else:
        seq, dur = list(start[0]), np.asarray(start[1], dtype=float)
    initial = (list(seq), t0 + np.cumsum(dur)[:-1])
    rounds: list[dict[str, Any]] = []
    results: list[SwitchingResult] = []
    first_cost = float("nan")
    res: SwitchingResult | None = None
    best: tuple[float, list[int], NDArray[np.float64]] | None = None
    last_action = ""
    for rnd in range(1, opt.max_rounds + 1):
        tau0 = t0 + np.cumsum(dur)[:-1]
        res = optimize_switching_times(
            modes,
            seq,
            x0,
            t0,
            tf,
            tau0,
            cost,
            max_iter=opt.inner_max_iter,
            steps=opt.steps,
            gtol=opt.gtol,
            ftol=0.0,
        )
        results.append(res)
        if rnd == 1:
            first_cost = res.initial_cost
        record: dict[str, Any] = {
            "round": rnd,
            "modes": len(seq),
            "cost_before": res.initial_cost,
            "cost": res.cost,
            "iterations": res.iterations,
            "converged": res.converged,
        }
        dur = res.durations.copy()
        improved = best is None or res.cost < best[0] * (1.0 - opt.min_improvement)
        if best is None or res.cost < best[0]:
            best = (res.cost, list(seq), dur.copy())
        if last_action.startswith("inserted") and not improved:
            record["action"] = "insertion did not pay: stop"
            rounds.append(record)
            break
        if res.cost < opt.epsilon:
            record["action"] = "cost below epsilon"
            rounds.append(record)
            break
        short = dur < opt.min_dwell
        if short.any() and len(seq) > 1:
            keep = ~short
            new_dur = dur.copy()
            for i in np.flatnonzero(short):  # give a removed mode's time to a kept neighbour
                nbrs = [j for j in (i - 1, i + 1) if 0 <= j < len(seq) and keep[j]]
                if nbrs:
                    new_dur[nbrs[0]] += new_dur[i]
                else:
                    keep[i] = True
            seq, dur = merge_identical(
                [s for s, k in zip(seq, keep, strict=True) if k], new_dur[keep]
            )
            record["action"] = f"removed {int(short.sum())} mode(s)"
            last_action = "removed"
            rounds.append(record)
            continue
        ev = evaluate_switching_cost(
            modes, seq, x0, t0, tf, res.tau, cost, order=0, steps=opt.steps
        )
        over = [
            int(i)
            for i in np.argsort(-ev.segment_costs)
            if ev.segment_costs[i] > opt.insert_threshold and dur[i] > 3 * opt.min_dwell
        ]
        new_seq: list[int] = []
        split: list[float] = []
        inserted = 0
        bounds = np.concatenate([[t0], res.tau, [tf]])
        for idx, (mode, d) in enumerate(zip(seq, dur, strict=True)):
            if idx in over and len(seq) + 2 * (inserted + 1) <= opt.max_modes:
                mid_t = 0.5 * (bounds[idx] + bounds[idx + 1])
                k = min(int(np.searchsorted(t, mid_t)), len(t) - 1)
                other = _other_landmark(lm, xd[k], mode)
                if other != mode:
                    new_seq += [mode, other, mode]
                    split += [d / 3, d / 3, d / 3]
                    inserted += 1
                    continue
            new_seq.append(mode)
            split.append(float(d))
        if inserted == 0:
            record["action"] = "no change"
            rounds.append(record)
            break
        seq, dur = merge_identical(new_seq, split)
        record["action"] = f"inserted {inserted} mode(s)"
        last_action = "inserted"
        rounds.append(record)
    assert res is not None and best is not None
    seq, dur = best[1], best[2]
    seq, dur = drop_collapsed(seq, dur, COLLAPSED * (tf - t0))
    tau = t0 + np.cumsum(dur)[:-1]
    final = evaluate_switching_cost(
        modes, seq, x0, t0, tf, tau, cost, order=0, steps=opt.steps
    ).cost
    return HeuristicResult(seq, tau, final, first_cost, rounds, results, initial[0], initial[1])


@dataclass(frozen=True)
class WindowedResult:
    """A schedule built window by window, each window's heuristic started from the state the
    previous window's schedule reached."""

    sequence: list[int]
    tau: NDArray[np.float64]
    windows: list[HeuristicResult]
    edges: NDArray[np.float64]

    @property
    def initial_schedule(self) -> tuple[list[int], NDArray[np.float64]]:
        """The windows' initial schedules joined (sequence, interior times)."""
        seq: list[int] = []
        dur: list[float] = []
        for w, (a, b) in zip(
            self.windows, zip(self.edges[:-1], self.edges[1:], strict=True), strict=True
        ):
            seq += w.initial_sequence
            dur += list(np.diff(np.concatenate([[a], w.initial_tau, [b]])))
        merged, d = merge_identical(seq, dur)
        return merged, float(self.edges[0]) + np.cumsum(d)[:-1]

    @property
    def initial_cost(self) -> float:
        """Sum of the windows' initial costs."""
        return float(sum(w.initial_cost for w in self.windows))

    @property
    def iterations(self) -> int:
        """Newton iterations over all windows and rounds."""
        return sum(w.iterations for w in self.windows)

    @property
    def evaluations(self) -> int:
        """Trajectory simulations over all windows and rounds."""
        return sum(w.evaluations for w in self.windows)


def run_windowed_heuristic(
    modes: Sequence[Mode],
    landmarks: ArrayLike,
    desired_t: ArrayLike,
    desired_x: ArrayLike,
    x0: ArrayLike,
    cost: QuadraticTracking,
    window: float,
    options: HeuristicOptions | None = None,
    on_window: Callable[[int, int], None] | None = None,
) -> WindowedResult:
    """:func:`run_heuristic` over consecutive windows of ``window`` seconds.

    Long horizons (a dozen loops) would need hundreds of modes at once; the dense Newton method
    scales with the cube of their number. Windows keep each problem small; the state is carried
    from one window to the next.
    """
    opt = options or HeuristicOptions()
    t = np.asarray(desired_t, dtype=float)
    xd = np.asarray(desired_x, dtype=float)
    t0, tf = float(t[0]), float(t[-1])
    n = max(1, round((tf - t0) / window))
    edges = np.linspace(t0, tf, n + 1)
    state = np.asarray(x0, dtype=float)
    seq: list[int] = []
    durations: list[float] = []
    results = []
    for a, b in itertools.pairwise(edges):
        inside = (t > a) & (t < b)
        tw = np.concatenate([[a], t[inside], [b]])
        xw = np.stack([np.interp(tw, t, xd[:, j]) for j in range(xd.shape[1])], axis=1)
        res = run_heuristic(modes, landmarks, tw, xw, state, cost, opt)
        results.append(res)
        seq += res.sequence
        durations += list(np.diff(np.concatenate([[a], res.tau, [b]])))
        state = evaluate_switching_cost(
            modes, res.sequence, state, float(a), float(b), res.tau, cost, order=0, steps=opt.steps
        ).final_state
    seq, dur = drop_collapsed(seq, np.asarray(durations), COLLAPSED * (tf - t0))
    return WindowedResult(seq, t0 + np.cumsum(dur)[:-1], results, edges)
