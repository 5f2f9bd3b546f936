"""Plain JSON values from the nested dictionaries, lists and tuples the specs and results are
made of (one function for scenario, dataset and sweep files and for stage results)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def jsonable(value: Any, *, null_nonfinite: bool = False) -> Any:
    """``value`` with dictionary keys as strings, tuples as lists and numpy scalars as Python
    numbers; with ``null_nonfinite``, NaN and infinities become None (JSON has no such
    numbers). Anything else is returned as it is."""
    if isinstance(value, dict):
        return {str(k): jsonable(v, null_nonfinite=null_nonfinite) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v, null_nonfinite=null_nonfinite) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if null_nonfinite and isinstance(value, float) and not math.isfinite(value):
        return None
    return value
