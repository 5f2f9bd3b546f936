"""Python modes on the costate route (pipeline.switching.user_modes): exact derivatives against
finite differences, the forward sensitivities, the compiled family route and the closed form;
the forward route with a warning where numba does not compile them; the on-disk cache key; array
literals built from tuples."""

from __future__ import annotations

import glob
import os
import types
import warnings

import numba
import numpy as np
import pytest
from numba.core import ir
from numba.core.compiler import run_frontend

from pipeline.switching import (
    Mode,
    QuadraticTracking,
    SwitchingProblem,
    evaluate_switching_cost,
    linear_switching_cost,
)
from pipeline.switching.kernels import CompiledMode, kernel_callables
from pipeline.switching.user_modes import (
    ArrayLiteralsAsTuples,
    UserModeWarning,
    _jit,
    cache_key,
    python_family,
)

from .python_modes import python_linear_mode
from .test_adjoint import fishing_kernel
from .test_cost import A1, A2, complex_step_gradient, fishing_modes

# Its module-scoped fixtures are computed once: every test of the module on one worker.
pytestmark = pytest.mark.xdist_group("switching.test_user_modes")

SEQ = [0, 1] * 4 + [0]
TAU = np.array([2.4, 4.2, 4.8, 5.2, 6.6, 6.8, 9.4, 9.5])
FISH_COST = QuadraticTracking.constant(np.eye(2), np.ones(2))


def fishing(modes: list[Mode]) -> SwitchingProblem:
    return SwitchingProblem(modes, SEQ, [0.5, 0.7], 0.0, 12.0, FISH_COST)


def compiled_fishing() -> list[Mode]:
    modes = []
    for u in (0.0, 1.0):
        c = CompiledMode(fishing_kernel, np.array([u]))
        f, jac, hess, both = kernel_callables(c, 2)
        modes.append(Mode(f, jac, hess, f"u={u}", both, compiled=c))
    return modes


@pytest.fixture(scope="module")
def python_fishing() -> SwitchingProblem:
    problem = fishing(fishing_modes())
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserModeWarning)  # compiled: no fall-back
        assert python_family(tuple(problem.modes), 2) is not None
    return problem


@pytest.mark.slow  # compiles a family of Python modes
def test_python_modes_match_finite_differences(python_fishing: SwitchingProblem) -> None:
    steps = 200

    def ev(t: np.ndarray, order: int):  # type: ignore[no-untyped-def]
        return evaluate_switching_cost(
            python_fishing, t, order=order, steps=steps, method="adjoint"
        )

    e0 = ev(TAU, 2)
    eps = 1e-5
    E = np.eye(TAU.size)
    g_fd = np.array(
        [(ev(TAU + eps * e, 0).cost - ev(TAU - eps * e, 0).cost) / (2 * eps) for e in E]
    )
    H_fd = np.array(
        [(ev(TAU + eps * e, 1).gradient - ev(TAU - eps * e, 1).gradient) / (2 * eps) for e in E]
    )
    assert np.abs(e0.gradient - g_fd).max() < 1e-7 * max(1.0, np.abs(g_fd).max())
    assert np.abs(e0.hessian - H_fd).max() < 1e-6 * max(1.0, np.abs(H_fd).max())
    assert np.array_equal(e0.hessian, e0.hessian.T)


@pytest.mark.slow  # compiles a family of Python modes
def test_python_modes_agree_with_the_other_routes(python_fishing: SwitchingProblem) -> None:
    steps = 400
    new = evaluate_switching_cost(python_fishing, TAU, steps=steps, method="adjoint")
    fwd = evaluate_switching_cost(python_fishing, TAU, steps=steps, method="forward")
    fam = evaluate_switching_cost(fishing(compiled_fishing()), TAU, steps=steps, method="adjoint")
    # the compiled family route: the same mathematics on the same field, to rounding
    assert new.cost == pytest.approx(fam.cost, rel=1e-13)
    assert np.abs(new.gradient - fam.gradient).max() < 1e-12 * np.abs(fam.gradient).max()
    assert np.abs(new.hessian - fam.hessian).max() < 1e-12 * np.abs(fam.hessian).max()
    # the forward sensitivities: J to rounding, the derivatives to the integration error
    assert new.cost == pytest.approx(fwd.cost, rel=1e-12)
    assert np.allclose(new.final_state, fwd.final_state, rtol=1e-12, atol=1e-14)
    assert np.abs(new.gradient - fwd.gradient).max() < 1e-8
    assert np.abs(new.hessian - fwd.hessian).max() < 1e-7
    # auto takes the new route for Python modes and a sampled x_d
    auto = evaluate_switching_cost(python_fishing, TAU, steps=steps)
    assert np.array_equal(auto.hessian, new.hessian)


@pytest.mark.slow  # compiles a family of Python modes
@pytest.mark.parametrize("tau", [[0.3], [0.1, 0.3, 0.35, 0.7]])
def test_python_linear_modes_match_the_closed_form(tau: list[float]) -> None:
    seq = [i % 2 for i in range(len(tau) + 1)]
    cost = QuadraticTracking.constant(np.eye(2), np.zeros(2))
    modes = [python_linear_mode(A1), python_linear_mode(A2)]
    problem = SwitchingProblem(modes, seq, [1, 1], 0.0, 1.0, cost)
    ev = evaluate_switching_cost(problem, tau, order=2, steps=300, method="adjoint")
    assert ev.cost == pytest.approx(
        linear_switching_cost([A1, A2], seq, [1.0, 1.0], 0.0, 1.0, tau, np.eye(2)), rel=1e-11
    )
    gc = complex_step_gradient(seq, tau)
    assert np.abs(ev.gradient - gc).max() < 1e-9 * max(1.0, np.abs(gc).max())
    eps = 1e-5
    Hc = np.array(
        [
            (
                complex_step_gradient(seq, np.add(tau, eps * e))
                - complex_step_gradient(seq, np.add(tau, -eps * e))
            )
            / (2 * eps)
            for e in np.eye(len(tau))
        ]
    )
    assert np.abs(ev.hessian - Hc).max() < 1e-6 * max(1.0, np.abs(Hc).max())


class _Gain:
    """An object numba cannot compile a call of."""

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return -x


def test_modes_numba_rejects_take_the_forward_route_with_a_warning() -> None:
    gain = _Gain()
    zero = np.zeros((2, 2, 2))
    rejected = [
        Mode(lambda x: gain(x), lambda x: -np.eye(2), lambda x: zero, "object"),
        Mode(lambda x: gain(x) + 1.0, lambda x: -np.eye(2), lambda x: zero, "object"),
    ]
    problem = SwitchingProblem(rejected, [0, 1, 0], [1.0, 0.5], 0.0, 2.0, FISH_COST)
    with pytest.warns(UserModeWarning, match="forward-sensitivity route"):
        ev = evaluate_switching_cost(problem, [0.5, 1.2], steps=50)
    fwd = evaluate_switching_cost(problem, [0.5, 1.2], steps=50, method="forward")
    assert ev.cost == fwd.cost and np.array_equal(ev.hessian, fwd.hessian)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserModeWarning)  # said once, not at every evaluation
        evaluate_switching_cost(problem, [0.5, 1.2], steps=50)
    with pytest.raises(ValueError, match="adjoint path needs"):
        evaluate_switching_cost(problem, [0.5, 1.2], steps=50, method="adjoint")


def _scaled(c: float):  # type: ignore[no-untyped-def]
    return lambda x: c * x


GAIN = _Gain()


def test_the_cache_key_follows_the_code_and_its_values() -> None:
    a, b, c = _scaled(2.0), _scaled(2.0), _scaled(3.0)
    assert cache_key([a]) == cache_key([b]) != cache_key([c])
    assert cache_key([a]) != cache_key([np.array([2.0]), a])
    assert cache_key([fishing_kernel]) == cache_key([fishing_kernel])
    assert cache_key([lambda x: GAIN(x)]) is not None  # a global: described by its type
    assert cache_key([_scaled(GAIN)]) is None  # a closure value it cannot describe


@pytest.mark.slow  # compiles a family of Python modes
def test_a_user_cost_kernel_is_cached_on_disk(python_fishing: SwitchingProblem) -> None:
    modes = python_fishing.modes
    key = cache_key([(m.f, m.jac, m.hess) for m in modes])
    assert key is not None
    root = numba.config.CACHE_DIR or os.path.dirname(numba.__file__)
    found = glob.glob(
        os.path.join(root, "**", f"*switching_cost_kernel_{key}*.nbi"), recursive=True
    )
    local = glob.glob(
        os.path.join(os.path.dirname(__file__), "..", "..", "pipeline", "**", f"*{key}*.nbi"),
        recursive=True,
    )
    assert found or local


def _ops(fn) -> list[str]:  # type: ignore[no-untyped-def]
    """The expression ops of ``fn``'s numba IR after :class:`ArrayLiteralsAsTuples`, and
    whether the pass changed it (appended)."""
    state = types.SimpleNamespace(func_ir=run_frontend(fn))
    changed = ArrayLiteralsAsTuples().run_pass(state)
    ops = [
        stmt.value.op
        for block in state.func_ir.blocks.values()
        for stmt in block.body
        if isinstance(stmt, ir.Assign) and isinstance(stmt.value, ir.Expr)
    ]
    return [*ops, f"changed={changed}"]


def _rows_twice(x: np.ndarray) -> np.ndarray:
    rows = [x[0], 1.0] if x[0] > 0 else [2.0, x[1]]
    return np.array(rows)


def _list_appended(x: np.ndarray) -> np.ndarray:
    rows = [x[0], 1]
    rows.append(3.0)
    return np.array(rows)


def test_array_literals_are_built_from_tuples_where_only_np_array_takes_them() -> None:
    nested = _ops(lambda x: np.array([[1 - x[1], -x[0]], [x[1], -1 + x[0]]]))
    assert "build_list" not in nested and nested.count("build_tuple") == 3
    assert nested[-1] == "changed=True"
    # a list assigned in two places, or used again, stays a list
    for fn in (_rows_twice, _list_appended):
        ops = _ops(fn)
        assert "build_list" in ops and "build_tuple" not in ops and ops[-1] == "changed=False"


@pytest.mark.parametrize(
    "fn",
    [
        lambda x: np.array([[1 - x[1] - 0.4 * x[0], -x[0]], [x[1], -1 + x[0]]]),
        lambda x: np.array([[1, x[0]], [x[1], 2]]),  # ints and floats: float64
        lambda x: np.array([1, 2]),  # ints: int64
        lambda x: np.array([x[0] > 0, True]),
        lambda x: np.array([x[0], 2], dtype=np.float32),
        _rows_twice,
        _list_appended,
    ],
)
def test_compiled_callables_return_what_python_returns(fn) -> None:  # type: ignore[no-untyped-def]
    x = np.array([0.5, -0.7])
    got, want = _jit(fn, "test")(x), fn(x)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert np.array_equal(got, want)
