"""Compile the numba kernels the tests use into the on-disk cache, once, before the test processes
start (``tests/conftest.py`` runs both parts side by side when the suite runs on several
workers; on a warm cache they only load it):

``python -m tests.warm_numba_cache switching``: the switching-cost kernels (forward pass,
costates, derivatives) through the optimize stage, heuristic and given schedules;
``python -m tests.warm_numba_cache engine``: the compiled e-puck implementation and the estimators'
kernels, both conditions it compiles differently for, and the Markov grid's loops.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from pipeline.numba_cache import use_numba_cache

from .conftest import SMALL, TINYPUCK

PARTS = ("switching", "engine")


def warm_switching(directory: Path) -> None:
    """Optimize a unicycle scenario by the heuristic (every kernel of the ``times`` method runs
    inside it) and an e-puck scenario's given schedule."""
    from pipeline.artifacts import ArtifactStore
    from pipeline.stages.context import StageContext
    from pipeline.stages.runner import run_through

    heuristic = SMALL.replace('method = "given"', 'method = "heuristic"')
    ctx = StageContext(ArtifactStore(directory / "results"), echo=lambda _: None)
    for name, text in (("small", heuristic), ("tinypuck", TINYPUCK)):
        path = directory / f"{name}.toml"
        path.write_text(text)
        run_through(ctx, path, "optimize")


def warm_engine() -> None:
    """The compiled implementation's step loop with each estimator kernel (as the e-puck
    bench does)."""
    from pipeline.sim.epuck.compiled import run_epuck_compiled

    from .sim.epuck.test_batched import loop_config

    cfg = loop_config(steps=10)
    for condition in ("beam-updates", "self-calibrating"):
        run_epuck_compiled(cfg, np.random.SeedSequence(0).spawn(1), condition)
    warm_grid()


def warm_grid() -> None:
    """One motion and one sensor update of a small Markov grid."""
    from pipeline.estimation import markov_grid as mg

    model = mg.MarkovModel(headings=4)
    tables = mg.sensor_tables(np.eye(3), np.array([[0.01, 0.0]]), model)
    moved = mg.move(mg.uniform(model, (3, 3)), 0.01, 0.0, 0.1, model)
    mg.observe(moved, tables, np.array([0.5]), model)


def main(part: str) -> None:
    """Warm one part of :data:`PARTS`."""
    use_numba_cache()
    if part == "switching":
        with tempfile.TemporaryDirectory() as d:
            warm_switching(Path(d))
    elif part == "engine":
        warm_engine()
    else:
        raise SystemExit(f"unknown part {part!r} (known: {', '.join(PARTS)})")


if __name__ == "__main__":
    main(sys.argv[1])
