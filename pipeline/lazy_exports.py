"""Package attributes imported from their submodule on first use (PEP 562).

A package whose ``__init__`` imported every submodule would load all of them (numba, the stage
modules' pandas and matplotlib) for any one of them, light ones included: the scenario parser
reads :mod:`pipeline.switching.defaults`, the command line's help
:mod:`pipeline.stages.defaults`. Such a package lists its public names with their submodules and
sets ``__getattr__ = lazy_exports(__name__, NAMES)``; ``from pipeline.switching import
optimize_switching_times`` then imports :mod:`pipeline.switching.optimize` only.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(package: str, names: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package``: the attribute ``name`` of the submodule
    ``names[name]`` (relative to ``package``), imported on first access and kept.

    Raises
    ------
    AttributeError
        (from the returned function) For a name not in ``names``.
    """

    def __getattr__(name: str) -> Any:
        try:
            submodule = names[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(f"{package}.{submodule}"), name)
        setattr(sys.modules[package], name, value)
        return value

    return __getattr__
