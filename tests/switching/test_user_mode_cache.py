"""Cost kernels of different Python mode families, each compiled in its own process and cached
on disk, keep their own code when one process loads them all: no compiled function of one
family stands in for the same-named function of another."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.switching.linear import linear_switching_cost

from ..conftest import SCENARIOS

#: Two families of two linear modes each, (A1, A2) and (A3, A4).
FAMILIES = {
    "first": ([[0.0, 1.0], [-1.0, 0.0]], [[-0.5, 0.0], [0.0, -1.0]]),
    "second": ([[0.2, -1.5], [1.0, -0.3]], [[0.0, 2.0], [-0.5, -0.1]]),
}

#: Evaluate the named families in order (a JSON list of names in argv[1]); prints their costs.
SCRIPT = """
import json, sys
import numpy as np
sys.path.insert(0, '.')
from pipeline.switching import QuadraticTracking, SwitchingProblem, evaluate_switching_cost
from tests.switching.python_modes import python_linear_mode
from tests.switching.test_user_mode_cache import FAMILIES
costs = {}
for name in json.loads(sys.argv[1]):
    modes = [python_linear_mode(a) for a in FAMILIES[name]]
    cost = QuadraticTracking.constant(np.eye(2), np.zeros(2))
    problem = SwitchingProblem(modes, [0, 1, 0], [1.0, 1.0], 0.0, 1.0, cost)
    ev = evaluate_switching_cost(problem, [0.3, 0.6], order=2, steps=300, method="adjoint")
    costs[name] = ev.cost
print(json.dumps(costs))
"""


def _evaluate(names: list[str], cache: Path) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, json.dumps(names)],
        env=env,
        capture_output=True,
        text=True,
        cwd=SCENARIOS.parent,
        check=True,
    )
    return {k: float(v) for k, v in json.loads(out.stdout.strip().splitlines()[-1]).items()}


@pytest.mark.slow  # three processes, two of which compile a family
def test_families_cached_by_separate_processes_load_side_by_side(tmp_path: Path) -> None:
    exact = {
        name: linear_switching_cost(
            [np.array(a) for a in mats], [0, 1, 0], [1.0, 1.0], 0.0, 1.0, [0.3, 0.6], np.eye(2)
        )
        for name, mats in FAMILIES.items()
    }
    # Each family compiled (and cached) by a fresh process: the same compile order in each.
    for name in FAMILIES:
        assert _evaluate([name], tmp_path)[name] == pytest.approx(exact[name], rel=1e-10)
    # One process loading both from the cache, in both orders.
    for order in (["first", "second"], ["second", "first"]):
        loaded = _evaluate(order, tmp_path)
        for name in order:
            assert loaded[name] == pytest.approx(exact[name], rel=1e-10), (order, name)
