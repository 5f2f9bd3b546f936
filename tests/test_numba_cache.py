"""numba's cache directory is named by every module with compiled code."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pipeline
from pipeline import COMPILED_MODULES, numba_cache_dir

ROOT = Path(pipeline.__file__).resolve().parent


def test_every_module_with_compiled_code_names_the_cache() -> None:
    """A module that imports numba, or defines formulas for it (``@formula``,
    :mod:`pipeline.estimation.kernel_formulas`), but is missing from the list could be loaded
    stale."""
    using = {
        str(p.relative_to(ROOT))
        for p in ROOT.rglob("*.py")
        if any(s in p.read_text(encoding="utf-8") for s in ("import numba", "@formula"))
    }
    assert using == set(COMPILED_MODULES)


def test_importing_the_package_points_numba_at_the_named_directory() -> None:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    code = (
        "import pipeline, numba, os; print(os.environ['NUMBA_CACHE_DIR'], numba.config.CACHE_DIR)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == [str(numba_cache_dir())] * 2
    assert numba_cache_dir().name.startswith("numba-") and numba_cache_dir().is_dir()


def test_a_directory_the_user_sets_is_kept(tmp_path: Path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    code = "import pipeline, numba; print(numba.config.CACHE_DIR)"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.strip()
    assert out == str(tmp_path)
