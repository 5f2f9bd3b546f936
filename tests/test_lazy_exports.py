"""Packages whose names are imported on first use give the same objects as their submodules."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from pipeline.lazy_exports import lazy_exports

from .conftest import REPO

LAZY_PACKAGES = ("pipeline.switching", "pipeline.stages")


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_every_public_name_is_its_submodules_object(package: str) -> None:
    module = importlib.import_module(package)
    for name in module.__all__:
        value = getattr(module, name)
        assert value is getattr(sys.modules[value.__module__], name), name
        assert value.__module__.startswith(f"{package}."), name


def test_an_unknown_name_is_an_attribute_error() -> None:
    get = lazy_exports("pipeline.switching", {"Mode": "modes"})
    assert get("Mode").__name__ == "Mode"
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        get("nope")
    with pytest.raises(AttributeError):
        importlib.import_module("pipeline.stages").nope  # noqa: B018


def test_a_light_submodule_loads_alone() -> None:
    code = (
        "import sys\n"
        "import pipeline.switching.defaults, pipeline.stages.defaults\n"
        "print(sorted(m for m in sys.modules if m.startswith('pipeline.')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.strip()
    assert out == str(
        sorted(
            [
                "pipeline.lazy_exports",
                "pipeline.stages",
                "pipeline.stages.defaults",
                "pipeline.switching",
                "pipeline.switching.defaults",
            ]
        )
    )
