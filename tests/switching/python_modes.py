"""Modes written as plain Python callables, as a user would (shared by the tests and the
benchmarks, so that their compiled cost kernels share one on-disk cache entry)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pipeline.switching import Mode


def python_linear_mode(a: ArrayLike) -> Mode:
    """``ẋ = A x`` written as Python callables (no compiled form)."""
    A = np.array(a, dtype=float)
    zero = np.zeros((A.shape[0],) * 3)
    return Mode(lambda x: A @ x, lambda x: A, lambda x: zero, "linear")
