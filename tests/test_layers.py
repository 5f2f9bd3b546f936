"""The core imports nothing from the shell: numpy in, numpy or frozen dataclasses out.

The core is the domain model (``pipeline.specs``) and the packages that compute; the shell reads
and writes files (``io``, ``artifacts``), runs stages (``stages``), draws (``plots``) and talks
to the user (``cli``). A core module that imports from the shell fails here, naming the line;
so does a package or top-level module of ``pipeline`` that is in neither list, and a module
of ``pipeline`` or ``cli`` over 400 lines (one job per module).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pipeline

ROOT = Path(pipeline.__file__).resolve().parent
CORE = (
    "geometry",
    "control",
    "switching",
    "estimation",
    "robots",
    "sim",
    "sweeps",
    "claims",
    "design",
    "replay",
    "trajectories.py",
    "specs.py",
    "scenario_numerics.py",
    "planning.py",
    "errors.py",
    "jsonable.py",
    "fields.py",
    "lazy_exports.py",
    "numba_cache.py",
    "__init__.py",
)
#: The shell's packages of ``pipeline`` (``cli`` is outside it, and shell too).
SHELL_PACKAGES = ("io", "artifacts", "stages", "plots")
SHELL = (*(f"pipeline.{name}" for name in SHELL_PACKAGES), "cli", "pipeline.robots.registry")


#: Shell modules inside a core package (in :data:`SHELL` too, so the core may not import them):
#: the robot models' registry, which names their readers, engines and report sections.
SHELL_MODULES = ("robots/registry.py",)


def _modules() -> list[Path]:
    out: list[Path] = []
    for name in CORE:
        path = ROOT / name
        out += sorted(path.rglob("*.py")) if path.is_dir() else [path]
    return [p for p in out if p.relative_to(ROOT).as_posix() not in SHELL_MODULES]


def _imported(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in ``path``."""
    package = ".".join(("pipeline", *path.relative_to(ROOT).with_suffix("").parts[:-1]))
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            found.append((node.lineno, module))
    return found


def test_the_core_imports_nothing_from_the_shell() -> None:
    bad = [
        f"{path.relative_to(ROOT.parent)}:{line}: imports {module}"
        for path in _modules()
        for line, module in _imported(path)
        if any(module == s or module.startswith(s + ".") for s in SHELL)
    ]
    assert bad == []


def test_the_checker_sees_relative_imports() -> None:
    """The resolution above turns ``from ..io.scenario import X`` in ``pipeline/sim/x.py`` into
    ``pipeline.io.scenario`` (so the rule cannot pass by not understanding the imports)."""
    found = _imported(ROOT / "stages" / "sweep.py")
    assert any(m == "pipeline.io.sweep_file" for _, m in found)
    assert any(m == "pipeline.artifacts" for _, m in found)


def test_every_package_and_module_of_pipeline_is_core_or_shell() -> None:
    """Each sub-package and top-level module is in exactly one of the two lists."""
    found = {
        p.name
        for p in ROOT.iterdir()
        if (p.is_dir() and (p / "__init__.py").exists()) or p.suffix == ".py"
    }
    listed = [*CORE, *SHELL_PACKAGES]
    assert sorted(found - set(listed)) == []
    assert sorted(set(listed) - found) == []
    assert len(listed) == len(set(listed))


#: Lines a module of ``pipeline`` or ``cli`` may have at most: more is a module with more than one
#: job, to be split by what its parts do.
MAX_MODULE_LINES = 400


def _line_counts() -> dict[str, int]:
    """Lines of every module of ``pipeline`` and ``cli``, by path relative to the repository."""
    repo = ROOT.parent
    return {
        path.relative_to(repo).as_posix(): len(path.read_text(encoding="utf-8").splitlines())
        for package in (ROOT, repo / "cli")
        for path in sorted(package.rglob("*.py"))
    }


def test_no_module_is_over_the_line_limit() -> None:
    """Every module of ``pipeline`` and ``cli`` has at most :data:`MAX_MODULE_LINES` lines."""
    counts = _line_counts()
    assert any(p.startswith("cli/") for p in counts)  # the rule sees both packages
    over = sorted(p for p, n in counts.items() if n > MAX_MODULE_LINES)
    assert over == []
