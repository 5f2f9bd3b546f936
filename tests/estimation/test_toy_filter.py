"""A filter added in one module and one registry line (:mod:`tests.estimation.toy_filter`) runs
in the simulate stage, on the numpy and the compiled engine (the same run to rounding, and the
same as its filterpy cross-check), and a definition without a compiled form says so."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import warnings
from pathlib import Path
from typing import ClassVar

import numpy as np
import pandas as pd
import pytest

from pipeline.artifacts import ArtifactStore
from pipeline.estimation import registry
from pipeline.estimation.kernels import BUILT_IN, kernel_of
from pipeline.sim.epuck.batched import run_epuck
from pipeline.sim.epuck.compiled import has_kernel, run_epuck_compiled
from pipeline.sim.epuck.filterpy_form import run_filterpy_form
from pipeline.sim.montecarlo import NoCompiledFormWarning, implementation_for
from pipeline.stages.context import StageContext
from pipeline.stages.runner import run_through

from ..conftest import TINYPUCK
from ..sim.epuck.test_batched import loop_config
from ..sim.epuck.test_compiled import assert_same_run
from .toy_filter import TOY, ToyEKF, registered

NAME = ToyEKF.name

#: The first compilation of a filter's own step loop (tens of seconds), as for user-written
#: modes: these runs are left to ``make test-slow``.
first_compilation = pytest.mark.slow


@first_compilation
def test_the_toy_filter_runs_compiled_as_on_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """Its compiled form comes from its definition (a step loop of its own, after the shipped
    filters' codes); the compiled run is the numpy run to rounding, both are its filterpy
    cross-check, and the extra noise changes the run."""
    with registered(monkeypatch):
        kernel = kernel_of(NAME)
        assert kernel is not None and kernel.definitions == (*BUILT_IN, TOY)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert implementation_for(NAME) is run_epuck_compiled
        cfg = loop_config(steps=400)
        seeds = np.random.SeedSequence(11).spawn(3)
        ref = run_epuck(cfg, seeds, NAME, record=(0, 1, 2))
        assert_same_run(ref, run_epuck_compiled(cfg, seeds, NAME, record=(0, 1, 2), threads=1))
        for i, s in enumerate(seeds):
            single = run_filterpy_form(cfg, s, NAME)
            assert np.abs(single["estimate"] - ref.recorded[i]["estimate"]).max() < 1e-9
        plain = run_epuck(cfg, seeds, "beam-updates")
        assert np.array_equal(plain.detected, ref.detected)
        assert not np.allclose(plain.state_variance, ref.state_variance)


@first_compilation
def test_the_toy_filter_runs_in_the_simulate_stage(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A scenario names it among its conditions; the simulate stage runs it beside the others."""
    text = TINYPUCK.replace("seeds = 12", "seeds = 3") + (
        f'[estimator]\nconditions = ["beam-updates", "{NAME}"]\n'
    )
    path = tmp_path / "tinypuck.toml"
    path.write_text(text)
    with registered(monkeypatch):
        ctx = StageContext(ArtifactStore(tmp_path / "results"), echo=lambda _: None)
        sim = run_through(ctx, path, "simulate")[-1]
    runs = pd.read_csv(sim.path / "runs.csv")
    assert list(runs["condition"].unique()) == ["beam-updates", NAME]
    assert (runs.groupby("condition").size() == 3).all()


#: Register the toy filter, run it compiled, print the cache hits and misses of its step loop.
LOADS_THE_CACHE = """
import numpy as np
from pipeline.estimation import registry
from tests.estimation.toy_filter import ENTRY
registry.ENTRIES = (*registry.ENTRIES, ENTRY)
registry.ESTIMATORS[ENTRY.name] = ENTRY
from pipeline.estimation.kernels import kernel_of
from pipeline.sim.epuck import compiled_step as step
from pipeline.sim.epuck.compiled import run_epuck_compiled
from tests.sim.epuck.test_batched import loop_config
run_epuck_compiled(loop_config(steps=10), np.random.SeedSequence(0).spawn(2), ENTRY.name)
loop = step.advance_for(kernel_of(ENTRY.name).definitions)
print(len(loop.stats.cache_hits), len(loop.stats.cache_misses))
"""


@first_compilation
def test_a_second_process_loads_the_toy_filters_step_loop_from_the_cache() -> None:
    """The step loop compiled for a filter outside the shipped ones is cached on disk too."""
    root = Path(__file__).resolve().parents[2]
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    runs = [
        subprocess.run(
            [sys.executable, "-c", LOADS_THE_CACHE],
            cwd=root,
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        for _ in range(2)
    ]
    assert runs[1] == ["1", "0"]


class UncompiledToy(ToyEKF):
    """The toy filter with a definition that declares no compiled form."""

    name: ClassVar[str] = "toy-uncompiled"
    definition = dataclasses.replace(TOY, name="toy-uncompiled", compiled=False)


def test_a_definition_without_a_compiled_form_warns(monkeypatch: pytest.MonkeyPatch) -> None:
    entry = registry.Entry(UncompiledToy, registry.ESTIMATORS["beam-updates"].filterpy)
    monkeypatch.setitem(registry.ESTIMATORS, entry.name, entry)
    assert not has_kernel(entry.name)
    with pytest.warns(NoCompiledFormWarning, match="'toy-uncompiled' has no compiled kernel"):
        assert implementation_for(entry.name) is run_epuck
    with pytest.raises(ValueError, match="no compiled kernel"):
        implementation_for(entry.name, "compiled")
