"""numba's cache directory is named by every module with compiled code; the modules that compile
configure it, importing the package does not."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from pipeline import COMPILED_MODULES
from pipeline.numba_cache import ROOT, numba_cache_dir

from .conftest import REPO

#: The compiled modules in an order in which each is imported after the ones it imports.
IMPORT_ORDER = (
    "pipeline.switching.compiled_linalg",
    "pipeline.switching.trust_region",
    "pipeline.switching.faces",
    "pipeline.switching.kernels",
    "pipeline.switching.forward_pass",
    "pipeline.switching.adjoint",
    "pipeline.estimation.markov_kernels",
    "pipeline.estimation.particle_kernels",
    "pipeline.sim.epuck.formulas",
    "pipeline.sim.epuck.compiled_turn",
    "pipeline.sim.epuck.compiled_step",
)

#: For each module of IMPORT_ORDER: forget the cache configuration (numba's, the environment's
#: and use_numba_cache's), import the module, and list where its cached compiled functions (and
#: kernel_formulas' compiled forms, first) store their cache.
WHERE_EACH_MODULE_CACHES = """
import importlib, json, os, sys
import numba
from numba.core.dispatcher import Dispatcher
from pipeline import numba_cache

def reset():
    os.environ.pop("NUMBA_CACHE_DIR", None)
    numba.config.CACHE_DIR = ""
    numba_cache.use_numba_cache.cache_clear()

def cache_paths(module):
    return sorted(
        v._cache._cache_path
        for v in vars(module).values()
        if isinstance(v, Dispatcher)
        and getattr(v._cache, "_cache_path", None)  # not the NullCache of an uncached function
        and v.__module__ == module.__name__
    )

out = {}
from pipeline.estimation import kernel_formulas
reset()
first = kernel_formulas.sensor_position_jit
out["pipeline.estimation.kernel_formulas"] = [first._cache._cache_path]
for name in json.loads(sys.argv[1]):
    reset()
    out[name] = cache_paths(importlib.import_module(name))
print(json.dumps(out))
"""


def env_without_cache_dir() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}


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
    # kernel_formulas and the filters' modules compile their formulas on first use; kernels
    # compiles the filters' definitions; user_modes compiles (and caches) the user's kernels
    # when asked: none has a cached function of its own at import
    assert {m.removeprefix("pipeline.").replace(".", "/") + ".py" for m in IMPORT_ORDER} | {
        "estimation/kernel_formulas.py",
        "estimation/filter_definition.py",
        "estimation/pose_filters.py",
        "estimation/self_calibrating.py",
        "estimation/kernels.py",
        "switching/user_modes.py",
    } == set(COMPILED_MODULES)


def test_importing_the_package_the_parser_or_the_command_line_changes_nothing() -> None:
    """No environment variable set, no directory made, numba not even imported."""
    code = (
        "import os, pathlib, json, sys\n"
        "made = []\n"
        "mkdir, os_mkdir = pathlib.Path.mkdir, os.mkdir\n"
        "pathlib.Path.mkdir = lambda p, *a, **k: (made.append(str(p)), mkdir(p, *a, **k))\n"
        "os.mkdir = lambda p, *a, **k: (made.append(str(p)), os_mkdir(p, *a, **k))\n"
        "import pipeline, pipeline.io.scenario, pipeline.io.sweep_file, cli.main\n"
        "print(json.dumps([made, os.environ.get('NUMBA_CACHE_DIR'), 'numba' in sys.modules]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=REPO,
        env=env_without_cache_dir(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert json.loads(out) == [[], None, False]


def test_each_compiled_module_points_its_functions_at_the_named_directory() -> None:
    """Whichever compiled module a process imports first, its cached functions (and every one
    after) store their cache under :func:`numba_cache_dir`, which is exported to subprocesses."""
    out = subprocess.run(
        [sys.executable, "-c", WHERE_EACH_MODULE_CACHES, json.dumps(IMPORT_ORDER)],
        cwd=REPO,
        env=env_without_cache_dir(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    paths = json.loads(out.splitlines()[-1])
    assert set(paths) == {"pipeline.estimation.kernel_formulas", *IMPORT_ORDER}
    for module, where in paths.items():
        assert where, f"{module}: no cached compiled function found"
        assert all(Path(p).parent == numba_cache_dir() for p in where), (module, where)
    assert numba_cache_dir().name.startswith("numba-") and numba_cache_dir().is_dir()


def test_the_exported_directory_reaches_subprocesses() -> None:
    code = (
        "import os, subprocess, sys\n"
        "import pipeline.switching.kernels\n"
        "print(os.environ['NUMBA_CACHE_DIR'])\n"
        "child = 'import numba; print(numba.config.CACHE_DIR)'\n"
        "print(subprocess.run([sys.executable, '-c', child],"
        " capture_output=True, text=True, check=True).stdout.strip())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=REPO,
        env=env_without_cache_dir(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert out == [str(numba_cache_dir())] * 2


def test_a_directory_the_user_sets_is_kept(tmp_path: Path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    code = (
        "import os, numba, pipeline.switching.kernels as k\n"
        "print(numba.config.CACHE_DIR, os.environ['NUMBA_CACHE_DIR'])\n"
        "print(os.path.dirname(k.chase_kernel._cache._cache_path))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == [str(tmp_path)] * 3
