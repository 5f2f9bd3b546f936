"""The re-planner: nothing to correct on the optimal trajectory, a lower cost after a
disturbance, switching times that are never in the past or out of order, floors that keep modes
open, and a sequence that changes only where the cost says it pays."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipeline.control import ChaseParameters, chase_modes
from pipeline.control.chase import BodyKinematics
from pipeline.control.replanning import Replan, ReplanOptions, Schedule, replan
from pipeline.switching import (
    QuadraticTracking,
    SwitchingProblem,
    evaluate_switching_cost,
    optimize_switching_times,
)

# Its module-scoped fixtures are computed once: every test of the module on one worker.
pytestmark = pytest.mark.xdist_group("control.test_replanning")

LMS = np.array([[-1.0, 2.0], [2.0, 2.5], [1.5, -0.5]])
MODES = chase_modes(LMS, ChaseParameters(q=(0.05, 1.0, 1.0, 1.0), cos_power=2.0))
T = 30.0
SEQ = [0, 1, 2, 0, 1, 2, 0]


def circle_cost() -> QuadraticTracking:
    t = np.linspace(0.0, T, 3001)
    xd = np.zeros((t.size, 5))
    xd[:, 0] = 0.5 + 0.4 * np.cos(t / 4)
    xd[:, 1] = 0.8 + 0.4 * np.sin(t / 4)
    return QuadraticTracking.sampled([1.0, 1.0, 0.0, 0.0, 0.0], t, xd)


COST = circle_cost()
X0 = np.array([0.9, 0.8, np.pi / 2, 0.0, 0.0])


@pytest.fixture(scope="module")
def optimal() -> np.ndarray:
    tau0 = np.linspace(0, T, len(SEQ) + 1)[1:-1]
    res = optimize_switching_times(
        SwitchingProblem(MODES, SEQ, X0, 0.0, T, COST), tau0, steps=40, max_iter=200
    )
    assert res.converged
    return res.tau


def state_at(tau: np.ndarray, t: float) -> np.ndarray:
    """x(t) under the schedule, by the optimizer's own integration."""
    k = int(np.searchsorted(tau, t))
    ev = evaluate_switching_cost(
        SwitchingProblem(MODES, SEQ[: k + 1], X0, 0.0, t, COST), tau[:k], order=0, steps=40
    )
    return ev.final_state


def durations(tau: np.ndarray) -> np.ndarray:
    return np.diff(np.concatenate([[0.0], tau, [T]]))


@pytest.mark.parametrize("floored", [False, True])
def test_on_the_optimal_trajectory_nothing_changes(optimal: np.ndarray, floored: bool) -> None:
    t_now = float(optimal[1] + 0.3)
    x_now = state_at(optimal, t_now)
    floor = 0.5 * durations(optimal) if floored else None
    opts = ReplanOptions(horizon=1e9, tail=0.0, max_iter=20, steps=40)
    res = replan(MODES, Schedule(SEQ, optimal, T, floor), t_now, x_now, COST, options=opts)
    assert res.free == len(SEQ) - 3
    assert res.change == "" and res.schedule.sequence.tolist() == SEQ  # no revision pays either
    # the tail of the optimal schedule is optimal for the tail problem (Bellman)
    assert np.abs(res.schedule.times - optimal).max() < 2e-3
    assert res.cost_after == pytest.approx(res.cost_before, rel=1e-6)
    assert np.array_equal(res.schedule.times[:2], optimal[:2])


def replan_optimal(
    optimal: np.ndarray, t_now: float, x_now: np.ndarray, *, horizon: float, tail: float
) -> Replan:
    """A re-plan of the optimal schedule from ``x_now`` at ``t_now`` (5 iterations, 40 steps)."""
    opts = ReplanOptions(horizon=horizon, tail=tail, max_iter=5, steps=40)
    return replan(MODES, Schedule(SEQ, optimal, T), t_now, x_now, COST, options=opts)


def test_after_a_disturbance_the_replan_lowers_the_cost(optimal: np.ndarray) -> None:
    # the robot runs 1.5 s late: its state is where the plan had it 1.5 s ago
    t_now = float(optimal[1] + 0.3)
    x_now = state_at(optimal, t_now - 1.5)
    res = replan_optimal(optimal, t_now, x_now, horizon=10.0, tail=10.0)
    assert res.cost_after < 0.8 * res.cost_before
    tail = SwitchingProblem(MODES, SEQ[2:], x_now, t_now, T, COST)
    times = res.schedule.times
    open_loop = evaluate_switching_cost(tail, optimal[2:], order=0, steps=40)
    closed = evaluate_switching_cost(tail, times[2:], order=0, steps=40)
    assert closed.cost < 0.8 * open_loop.cost  # measured 6.93 against 9.32
    assert np.all(times[2:4] > optimal[2:4] + 1.0)  # the next switches wait for the robot


def test_a_myopic_window_is_what_the_tail_prevents(optimal: np.ndarray) -> None:
    t_now = float(optimal[1] + 0.3)
    x_now = state_at(optimal, t_now) + np.array([0.15, -0.1, 0.3, 0.0, 0.0])
    tail = SwitchingProblem(MODES, SEQ[2:], x_now, t_now, T, COST)
    totals = []
    for extra in (0.0, 10.0):
        res = replan_optimal(optimal, t_now, x_now, horizon=15.0, tail=extra)
        assert res.cost_after < res.cost_before  # each lowers what it sees
        totals.append(evaluate_switching_cost(tail, res.schedule.times[2:], order=0, steps=40).cost)
    open_loop = evaluate_switching_cost(tail, optimal[2:], order=0, steps=40)
    assert totals[0] > 1.2 * open_loop.cost  # without a tail the run's cost rises (10.2 vs 6.6)
    assert totals[1] <= open_loop.cost


def test_no_switch_in_the_window_means_no_replan(optimal: np.ndarray) -> None:
    t_now = float(optimal[-1] + 0.1)
    res = replan(MODES, Schedule(SEQ, optimal, T), t_now, X0, COST)
    assert res.free == 0 and np.array_equal(res.schedule.times, optimal)


@given(
    st.lists(st.floats(0.0, T), min_size=len(SEQ) - 1, max_size=len(SEQ) - 1),
    st.floats(0.0, T - 0.1),
    st.floats(0.5, 20.0),
    st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
    st.booleans(),
)
def test_replanned_times_are_ordered_and_never_in_the_past(
    raw: list[float], t_now: float, horizon: float, dx: list[float], floored: bool
) -> None:
    tau = np.sort(np.array(raw))
    x_now = X0 + np.array([*dx, 0.0, 0.0])
    floor = 0.5 * durations(tau) if floored else None
    opts = ReplanOptions(horizon=horizon, tail=5.0, max_iter=3, steps=10)
    res = replan(MODES, Schedule(SEQ, tau, T, floor), t_now, x_now, COST, options=opts)
    new = res.schedule.times
    assert new.size == res.schedule.sequence.size - 1
    assert np.all(np.diff(new) >= 0.0)
    past = tau <= t_now
    n_past = int(past.sum())
    assert np.array_equal(new[:n_past], tau[past])  # the past is not rewritten
    assert np.array_equal(res.schedule.sequence[: n_past + 1], SEQ[: n_past + 1])
    assert np.all(new[n_past:] >= t_now)
    later = tau > t_now + horizon
    assert np.array_equal(new[new.size - later.sum() :], tau[later])
    assert not res.free or res.cost_after <= res.cost_before
    if floored and res.change == "":  # no mode gets shorter than its floor (or than it was)
        assert res.schedule.floor is not None
        d_new, d_old = durations(new), durations(tau)
        short = np.minimum(res.schedule.floor, d_old)[n_past + 1 :]
        assert np.all(d_new[n_past + 1 :] >= short - 1e-9)


def test_switches_at_the_end_of_the_horizon_stay(optimal: np.ndarray) -> None:
    tau = np.concatenate([optimal[:-1], [T]])  # the last mode has collapsed onto t_final
    t_now = float(tau[-2] - 1.0)
    res = replan(
        MODES,
        Schedule(SEQ, tau, T),
        t_now,
        X0,
        COST,
        options=ReplanOptions(horizon=10.0, tail=10.0, max_iter=3, steps=10),
    )
    assert res.schedule.times[-1] == T and res.free == 1


@pytest.fixture(scope="module")
def detour(optimal: np.ndarray) -> tuple[list[int], np.ndarray, float, np.ndarray]:
    """The optimal schedule with a pointless 0.4 s chase of landmark 1 inside its third mode,
    and the state it leads to 0.3 s into that mode."""
    seq = [*SEQ[:3], 1, 2, *SEQ[3:]]
    tau = np.concatenate([optimal[:2], [9.0, 9.4], optimal[2:]])
    t_now = float(optimal[1] + 0.3)
    x_now = evaluate_switching_cost(
        SwitchingProblem(MODES, seq[:3], X0, 0.0, t_now, COST), tau[:2], order=0, steps=40
    )
    return seq, tau, t_now, x_now.final_state


Detour = tuple[list[int], np.ndarray, float, np.ndarray]


def replan_detour(
    detour: Detour, *, revise: bool = True, floor: np.ndarray | None = None
) -> Replan:
    """:func:`replan` of the detour schedule over a 10 s window (5 iterations, 40 steps)."""
    seq, tau, t_now, x_now = detour
    opts = ReplanOptions(horizon=10.0, tail=10.0, max_iter=5, steps=40, revise=revise)
    return replan(MODES, Schedule(seq, tau, T, floor), t_now, x_now, COST, options=opts)


def test_without_floors_a_replan_closes_a_mode_for_good(detour: Detour) -> None:
    seq, tau, t_now, _x_now = detour
    res = replan_detour(detour)
    d = durations(res.schedule.times)
    assert d[3] == 0.0  # the detour is closed: a zero-length mode
    assert d[2] == pytest.approx(t_now - tau[1])  # and so is the rest of the running mode
    assert res.schedule.sequence.tolist() == seq and res.change == ""


def test_floors_keep_every_mode_open(detour: Detour) -> None:
    seq, tau, _t_now, _x_now = detour
    floor = 0.5 * durations(tau)
    res = replan_detour(detour, revise=False, floor=floor)
    closed = replan_detour(detour)
    d = durations(res.schedule.times)
    assert res.schedule.sequence.tolist() == seq and res.change == ""
    assert np.all(d[2:] >= floor[2:] - 1e-9)  # the running mode counts the time it has run
    assert d[3] == pytest.approx(floor[3], abs=1e-9)  # the detour is pressed against its floor
    assert res.cost_after < res.cost_before
    assert res.cost_after > closed.cost_after  # the floor costs what closing it would save


def test_a_revision_removes_a_mode_where_the_cost_says_it_pays(detour: Detour) -> None:
    _seq, tau, t_now, _x_now = detour
    floor = 0.5 * durations(tau)
    kept = replan_detour(detour, revise=False, floor=floor)
    res = replan_detour(detour, floor=floor)
    assert res.change == "removed"
    assert res.schedule.sequence.tolist() == SEQ  # the detour removed, its neighbours merged
    assert res.cost_after < kept.cost_after  # measured 5.84 against 6.09
    new = res.schedule
    assert new.floor is not None and new.floor.size == len(SEQ)
    assert new.floor[2] == pytest.approx(floor[2] + floor[4])  # the merged mode's floors add
    assert np.all(np.diff(new.times) >= 0.0) and np.all(new.times[2:] >= t_now)


def test_on_a_calibrated_robots_optimal_trajectory_only_its_own_modes_change_nothing() -> None:
    """Modes on the cited robot's kinematics (wheel ratios 1.0146, 0.9854, axle ratio 1.0566 on
    L = 53 mm): on their optimal trajectory a re-plan with them changes nothing (Bellman), while
    one with eq. (1)'s nominal modes mispredicts the motion and moves the switches."""
    kin = BodyKinematics.from_ratios(1.0146, 0.9854, 1.0566, 0.053)
    modes = chase_modes(LMS, ChaseParameters(q=(0.05, 1.0, 1.0, 1.0), cos_power=2.0), None, kin)
    tau0 = np.linspace(0, T, len(SEQ) + 1)[1:-1]
    res = optimize_switching_times(
        SwitchingProblem(modes, SEQ, X0, 0.0, T, COST), tau0, steps=40, max_iter=200
    )
    assert res.converged
    t_now = float(res.tau[1] + 0.3)
    x_now = evaluate_switching_cost(
        SwitchingProblem(modes, SEQ[:3], X0, 0.0, t_now, COST), res.tau[:2], order=0, steps=40
    )
    opts = ReplanOptions(horizon=1e9, tail=0.0, max_iter=20, steps=40)
    own = replan(modes, Schedule(SEQ, res.tau, T), t_now, x_now.final_state, COST, options=opts)
    nominal = replan(MODES, Schedule(SEQ, res.tau, T), t_now, x_now.final_state, COST, options=opts)
    assert np.abs(own.schedule.times - res.tau).max() < 2e-3
    assert own.cost_after == pytest.approx(own.cost_before, rel=1e-6)
    assert np.abs(nominal.schedule.times - res.tau).max() > 0.1


def test_a_schedule_checks_its_lengths() -> None:
    with pytest.raises(ValueError, match="need 3 modes"):
        Schedule([0, 1], [1.0, 2.0], T)
    with pytest.raises(ValueError, match="floor needs one duration per mode"):
        Schedule([0, 1, 2], [1.0, 2.0], T, floor=[0.1, 0.1])
