"""The relaxed lower bound: the fishing problem's known relaxed optimum, the symbolic chase
field against the compiled one, and the bound below every schedule the planner finds."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.control import ChaseParameters, chase_modes
from pipeline.io.scenario import parse_scenario
from pipeline.planning import plan_schedule
from pipeline.scenario_numerics import desired_trajectory
from pipeline.stages.optimize import given_schedule
from pipeline.switching import QuadraticTracking, SwitchingProblem, optimize_switching_times
from pipeline.switching.relaxed import check_relaxed, relaxed_bound
from pipeline.switching.relaxed_collocation import schedule_start, solve_relaxed
from pipeline.switching.relaxed_problem import RelaxedProblem
from pipeline.switching.symbolic_chase import chase_bearings, chase_guard, symbolic_fields

from ..conftest import SMALL
from .test_cost import fishing_modes
from .test_optimize import FISH_RELAXED, FISH_TAU


def fishing_fields() -> tuple:  # type: ignore[type-arg]
    """The fishing modes (u = 0, 1) as CasADi expressions (the branch is not used)."""

    def make(u: float):  # type: ignore[no-untyped-def]
        return lambda x, b: ca.vertcat(
            x[0] - x[0] * x[1] - 0.4 * x[0] * u, -x[1] + x[0] * x[1] - 0.2 * x[1] * u
        )

    return (make(0.0), make(1.0))


def fishing_relaxed() -> RelaxedProblem:
    cost = QuadraticTracking(np.eye(2), lambda t: np.ones(2))
    return RelaxedProblem(fishing_fields(), np.array([0.5, 0.7]), 0.0, 12.0, cost)


@pytest.mark.slow  # a full collocation solve
def test_fishing_relaxed_optimum_is_the_known_value() -> None:
    b = relaxed_bound(fishing_relaxed(), 120, rtol=1e-4, refinements=3)
    costs = [s.cost for s in b.solutions]
    assert all(s.success for s in b.solutions)
    # the mesh optimum decreases to the known relaxed optimum as the mesh is refined
    assert costs[-1] == pytest.approx(FISH_RELAXED, abs=5e-5)
    assert b.accuracy == pytest.approx(abs(costs[-1] - costs[-2]))
    assert b.bound <= FISH_RELAXED + 1e-6
    assert b.bound >= FISH_RELAXED - 1e-4
    # the optimum's weights, integrated from x0, give the optimum's J; its intervals match
    assert b.validated
    assert b.simulated == pytest.approx(costs[-1], rel=1e-4)
    assert b.check is not None and b.check.defect < 1e-6
    # and it bounds the switched optimum (SwitchTimeOpt.jl's schedule, optimized)
    cost = QuadraticTracking(np.eye(2), lambda t: np.ones(2))
    seq = [0, 1] * 4 + [0]
    sw = optimize_switching_times(
        SwitchingProblem(fishing_modes(), seq, [0.5, 0.7], 0.0, 12.0, cost), FISH_TAU, steps=120
    )
    assert b.bound < sw.cost


def test_fishing_relaxed_weights_are_on_the_simplex() -> None:
    s = solve_relaxed(fishing_relaxed(), 60)
    assert s.success
    assert np.all(s.weights >= -1e-8) and np.all(s.weights <= 1 + 1e-8)
    assert np.allclose(s.weights.sum(axis=1), 1.0, atol=1e-8)
    assert s.states.shape == (61, 2) and np.allclose(s.states[0], [0.5, 0.7])


def test_check_flags_a_collocated_trajectory_that_is_not_one() -> None:
    s = solve_relaxed(fishing_relaxed(), 60)
    good = check_relaxed(fishing_relaxed(), s)
    # the collocated states are the trajectory of the weights: small defects, the same J
    assert good.defect < 1e-4
    assert good.cost == pytest.approx(s.cost, rel=1e-3)
    # the same weights with states moved off the trajectory in one interval
    states = s.states.copy()
    states[30] += [0.01, -0.02]
    bad = check_relaxed(fishing_relaxed(), replace(s, states=states))
    assert bad.defect == pytest.approx(0.02, rel=0.2)
    # the weights of another mode: the J integrated from x0 is not the optimum's
    other = check_relaxed(fishing_relaxed(), replace(s, weights=s.weights[:, ::-1]))
    assert abs(other.cost - s.cost) > 0.1 and other.defect > 1e-2


LANDMARKS = np.array([[1.0, 0.5], [-0.7, 1.2], [0.2, -1.0]])
state = st.tuples(
    st.floats(-2, 2), st.floats(-2, 2), st.floats(-10, 10), st.floats(-1, 1), st.floats(-1, 1)
)


def compiled_and_symbolic(cos_power: float) -> tuple:  # type: ignore[type-arg]
    modes = chase_modes(LANDMARKS, ChaseParameters(q=(0.1, 1, 1, 1), cos_power=cos_power))
    sym = ca.SX.sym("x", 5)
    b = ca.SX.sym("b")
    fields = [ca.Function("f", [sym, b], [f(sym, b)]) for f in symbolic_fields(modes)]
    return modes, fields


FIELDS = {k: compiled_and_symbolic(k) for k in (0.0, 2.0)}


@pytest.mark.parametrize("cos_power", [0.0, 2.0])
@settings(deadline=None, max_examples=40)
@given(x=state)
def test_symbolic_chase_field_is_the_compiled_one(cos_power: float, x: tuple) -> None:  # type: ignore[type-arg]
    modes, fields = FIELDS[cos_power]
    xs = np.array(x)
    bearings = chase_bearings(LANDMARKS)(xs[None, :])[:, 0]
    for i, f in enumerate(fields):
        if abs(abs(bearings[i]) - math.pi) < 1e-6:
            continue  # straight behind: the branch is a matter of rounding
        expected = modes[i].f(xs)
        # at the true bearing, and continued from a nearby branch value
        for branch in (bearings[i], bearings[i] + 0.3, bearings[i] - 2.0):
            got = np.asarray(f(xs, branch), dtype=float).ravel()
            np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)


def test_bearings_are_wrapped_and_non_chase_modes_are_refused() -> None:
    x = np.array([[0.0, 0.0, 7.0, 0.0, 0.0], [1.0, 0.0, -3.0, 0.0, 0.0]])
    phi = chase_bearings(LANDMARKS)(x)
    assert phi.shape == (3, 2)
    assert np.all(np.abs(phi) <= math.pi)
    beta = math.atan2(0.5, 1.0)
    assert phi[0, 0] == pytest.approx(math.remainder(beta - 7.0, 2 * math.pi))
    with pytest.raises(ValueError, match="not a chase mode"):
        symbolic_fields(fishing_modes())


def test_schedule_start_is_the_indicator_of_the_active_mode() -> None:
    grid = np.linspace(0.0, 4.0, 5)
    s = schedule_start(grid, np.zeros((5, 2)), [1, 0, 1], [1.2, 2.2], 2)
    assert s.weights.tolist() == [[0, 1], [1, 0], [0, 1], [0, 1]]


def test_check_integrates_each_field_on_the_branch_the_nlp_used() -> None:
    # the landmark straight behind the robot: its chase field is discontinuous there (φ = ±π)
    lm = np.array([[-1.0, 0.0]])
    modes = chase_modes(lm, ChaseParameters(q=(0.1, 1, 1, 1), cos_power=2.0))
    x0 = np.array([0.0, 0.0, 0.0, 0.2, 0.0])
    xd = lambda t: np.array([0.2 * t, 0.1 * t, 0.0, 0.0, 0.0])  # noqa: E731
    cost = QuadraticTracking(np.diag([1.0, 1.0, 0.0, 0.0, 0.0]), xd)
    p = RelaxedProblem(
        symbolic_fields(modes), x0, 0.0, 4.0, cost, chase_bearings(lm), chase_guard(lm)
    )
    s = solve_relaxed(p, 40)
    assert s.success and s.branches is not None and s.branches.shape == (40, 1)
    c = check_relaxed(p, s)
    assert c.defect < 1e-6 and c.guard <= 0.0
    assert c.cost == pytest.approx(s.cost, rel=1e-6)
    # on the other side of the cut the robot turns the other way: not the collocated path
    other = check_relaxed(p, replace(s, branches=-s.branches))
    assert other.defect > 0.1 and abs(other.cost - s.cost) > 0.1


def small(method: str) -> tuple:  # type: ignore[type-arg]
    doc = tomllib.loads(SMALL)
    doc["optimize"] = {"method": method, "bound": True}
    if method == "heuristic":
        doc["optimize"] |= {"rounding": True, "rounding_step": 0.25}
    sc = parse_scenario(doc, "small.toml", "small")
    return sc, desired_trajectory(sc).desired


@pytest.mark.parametrize("method", ["given", "times", "heuristic"])
def test_bound_is_below_every_schedule_found(method: str) -> None:
    sc, desired = small(method)
    plan = plan_schedule(sc, desired, given_schedule(sc, "small.toml"))
    assert plan.bound is not None and plan.bound_accuracy is not None
    assert 0.0 <= plan.bound <= plan.cost
    for cost in plan.route_costs.values():
        assert plan.bound <= cost
    assert plan.gap is not None and plan.gap >= 0.0
    assert isinstance(plan.bound_validated, bool) and plan.bound_simulated is not None
    if method == "heuristic":
        assert set(plan.route_costs) == {"heuristic", "rounding"}
        assert plan.route in plan.route_costs
        assert plan.cost == min(plan.route_costs.values())
