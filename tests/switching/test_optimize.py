"""Switching-time optimization against published optima, with active bounds and quadratic
convergence."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pipeline.io.scenario import load_scenario
from pipeline.scenario_numerics import (
    desired_trajectory,
    initial_state,
    scenario_modes,
    sequence_indices,
)
from pipeline.switching import (
    QuadraticTracking,
    SwitchingProblem,
    linear_mode,
    optimize_switching_times,
)
from pipeline.trajectories import desired_function

from ..conftest import SCENARIOS
from .test_cost import A1, A2, ZERO, fishing_modes

# SwitchTimeOpt.jl, test/linsys.jl: one switch, x0 = (1, 1), t in [0, 1], Q = I.
LINSYS_TAU = 0.26486646235103123
LINSYS_J = 5.2545429449272145
# SwitchTimeOpt.jl, test/nonlinsys.jl (fishing): its reported optimum, and mintOC's relaxed
# (lower-bound) optimum of the same problem.
FISH_TAU = [
    2.421870213176088,
    4.226321109572359,
    4.849789536945512,
    5.22645871837055,
    6.664835285791575,
    6.788656479899535,
    9.380548521585313,
    9.404064767859301,
]
FISH_RELAXED = 1.34408


def test_linear_benchmark_reproduces_switchtimeopt() -> None:
    r = optimize_switching_times(
        SwitchingProblem([linear_mode(A1), linear_mode(A2)], [0, 1], [1, 1], 0.0, 1.0, ZERO),
        [0.5],
        steps=200,
    )
    assert r.converged
    assert r.tau[0] == pytest.approx(LINSYS_TAU, abs=1e-6)
    assert r.cost == pytest.approx(LINSYS_J, abs=1e-8)
    assert r.iterations <= 10


def test_quadratic_convergence_near_the_optimum() -> None:
    r = optimize_switching_times(
        SwitchingProblem([linear_mode(A1), linear_mode(A2)], [0, 1, 0, 1], [1, 1], 0.0, 1.0, ZERO),
        [0.2, 0.5, 0.8],
        steps=200,
        gtol=1e-11,
    )
    g = [h["gradient_norm"] for h in r.history]
    assert r.converged
    tail = [(a, b) for a, b in itertools.pairwise(g) if 1e-10 < b and a < 1e-1]
    assert tail, g
    for a, b in tail:  # ‖g_{k+1}‖ ≤ C ‖g_k‖²
        assert b <= 50.0 * a * a, g


def test_fishing_problem_from_the_published_switching_times() -> None:
    modes = fishing_modes()
    seq = [0, 1] * 4 + [0]
    cost = QuadraticTracking(np.eye(2), lambda t: np.ones(2))
    r = optimize_switching_times(
        SwitchingProblem(modes, seq, [0.5, 0.7], 0.0, 12.0, cost), FISH_TAU, steps=120
    )
    assert r.converged
    # we find a KKT point at least as good as the published one, above the relaxed optimum
    assert r.cost <= r.initial_cost
    assert FISH_RELAXED - 1e-4 <= r.cost <= 1.3454
    assert np.all(np.diff(r.tau) >= 0)


@pytest.mark.slow  # compiles the Python fishing family: about a minute in a fresh clone
@pytest.mark.parametrize("steps", [20, 40, 60])
def test_fishing_from_equal_spacing_reaches_the_optimum_on_any_grid(steps: int) -> None:
    """At 20 to 40 steps the optimizer meets a corner (modes 6 and 7 closed, J = 1.34632) where
    the gradient on the face with both open is rounding (1e-12); the second-order test and the
    step after it take it as zero and open both, whatever the rounding (a 1e-12 change of the
    cost weight here), and go on to the optimum (docs/guide/user-modes.md)."""
    seq = [0, 1] * 4 + [0]
    found = []
    for scale in (1.0, 1.0 + 1e-12):
        cost = QuadraticTracking.constant(scale * np.eye(2), np.ones(2))
        problem = SwitchingProblem(fishing_modes(), seq, [0.5, 0.7], 0.0, 12.0, cost)
        r = optimize_switching_times(problem, np.linspace(0.0, 12.0, 10)[1:-1], steps=steps)
        assert r.converged
        assert r.active == ()
        found.append((r.cost / scale, r.tau))
    (j, tau), (j_perturbed, tau_perturbed) = found
    assert FISH_RELAXED - 1e-4 <= j <= 1.3454  # 1.34530 (the corner: 1.34632)
    assert j_perturbed == pytest.approx(j, rel=1e-10)
    assert np.abs(tau_perturbed - tau).max() <= 1e-8


def test_a_useless_mode_collapses_to_an_exact_active_bound() -> None:
    decay, grow = linear_mode(-np.eye(2)), linear_mode(np.eye(2))
    r = optimize_switching_times(
        SwitchingProblem([decay, grow], [0, 1, 0], [1, 0.5], 0.0, 2.0, ZERO), [0.5, 1.0], steps=100
    )
    assert r.converged
    assert r.durations[1] == 0.0  # exactly, not clipped to a small number
    assert 1 in r.active
    assert any("collapsed" in h.get("event", "") for h in r.history)


def test_the_trust_radius_after_a_cut_step_is_at_most_twice_the_step() -> None:
    """Eq. (N.10a): the model was tried only as far as the cut, and a radius left far beyond the
    steps taken makes every step follow the lowest eigenvectors (docs/method/trust-region.md)."""
    decay, grow = linear_mode(-np.eye(2)), linear_mode(np.eye(2))
    seq = [0, 1, 0, 1, 0]  # the growing modes are useless: both collapse, each cutting a step
    T = 2.0
    r = optimize_switching_times(
        SwitchingProblem([decay, grow], seq, [1, 0.5], 0.0, T, ZERO),
        [0.3, 0.8, 1.2, 1.7],
        cut_radius=True,
    )
    assert r.converged and r.active == (1, 3)
    cut = [
        (h, after)
        for h, after in itertools.pairwise(r.history)
        if h["accepted"] and h["event"].endswith("collapsed")
    ]
    assert any(2.0 * h["step"] < h["radius"] for h, _ in cut)  # a cut well inside the region
    for h, after in cut:
        assert after["radius"] <= max(2.0 * h["step"], 1e-3 * T)


def test_a_collapsed_mode_is_released_when_it_pays() -> None:
    decay, grow = linear_mode(-np.eye(2)), linear_mode(np.eye(2))
    # start with the decaying mode collapsed: reopening it lowers the cost
    r = optimize_switching_times(
        SwitchingProblem([grow, decay], [0, 1], [1, 0.5], 0.0, 2.0, ZERO), [0.0], steps=100
    )
    assert r.converged and r.durations[0] == 0.0  # grow is useless: stays at zero length
    r = optimize_switching_times(
        SwitchingProblem([decay, grow], [1, 0, 1], [1, 0.5], 0.0, 2.0, ZERO), [0.0, 0.0], steps=100
    )
    assert r.converged
    assert r.durations[1] > 1.9  # the decaying mode was reopened and takes the horizon


def test_fig3_switching_times_are_recovered_in_few_iterations() -> None:
    sc = load_scenario(SCENARIOS / "fig3.toml")
    _traj, desired = desired_trajectory(sc)
    cost = QuadraticTracking(np.array(sc.optimize.weight), desired_function(desired))
    assert sc.schedule is not None
    r = optimize_switching_times(
        SwitchingProblem(
            scenario_modes(sc),
            sequence_indices(sc, sc.schedule.sequence),
            initial_state(sc),
            0.0,
            sc.simulation.duration,
            cost,
        ),
        sc.schedule.times,
        steps=30,
    )
    assert r.converged and r.iterations <= 15
    assert np.abs(r.tau - np.array(sc.trajectory.times)).max() < 1e-4
    assert r.cost < 1e-3 * r.initial_cost
