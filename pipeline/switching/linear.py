"""Linear modes ``ẋ = A x`` and the closed-form switching cost by matrix exponentials.

For a segment of length h under ``ẋ = A x`` starting at y, ``∫_0^h xᵀ W x dt = yᵀ M(h) y`` with
``M(h) = F₂₂ᵀ F₁₂`` from ``exp([[−Aᵀ, W], [0, A]] h) = [[F₁₁, F₁₂], [0, F₂₂]]`` (Van Loan), and
``y ↦ F₂₂ y = e^{Ah} y``. Chaining segments gives J(τ) exactly (to rounding), the closed form
against which the sensitivity derivatives are checked.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .kernels import CompiledMode, affine_kernel, affine_parameters_row
from .modes import Mode


def linear_mode(a: ArrayLike, name: str = "") -> Mode:
    """The mode ``ẋ = A x`` (Jacobian A, zero second derivative)."""
    A = np.asarray(a, dtype=float)
    n = A.shape[0]
    zero = np.zeros((n, n, n))
    compiled = CompiledMode(affine_kernel, affine_parameters_row(A, np.zeros(n)))
    return Mode(lambda x: A @ x, lambda x: A, lambda x: zero, name, compiled=compiled)


def linear_segment(a: ArrayLike, w: ArrayLike, h: complex) -> tuple[NDArray[Any], NDArray[Any]]:
    """``(e^{Ah}, M(h))`` with ``∫_0^h (e^{As}y)ᵀ W e^{As}y ds = yᵀ M(h) y``.

    ``h`` may be complex (for complex-step differentiation in the tests).
    """
    A = np.asarray(a, dtype=float)
    W = np.asarray(w, dtype=float)
    n = A.shape[0]
    big = np.zeros((2 * n, 2 * n), dtype=np.result_type(h, float))
    big[:n, :n] = -A.T
    big[:n, n:] = W
    big[n:, n:] = A
    F = scipy.linalg.expm(big * h)
    f12, f22 = F[:n, n:], F[n:, n:]
    M = f22.T @ f12
    return f22, 0.5 * (M + M.T)


def linear_switching_cost(
    matrices: Sequence[ArrayLike],
    sequence: Sequence[int],
    x0: ArrayLike,
    t0: float,
    tf: float,
    tau: ArrayLike,
    weight: ArrayLike,
) -> Any:
    """Closed-form ``J(τ) = ∫ xᵀ W x dt`` for linear modes (desired x_d = 0).

    Real for real ``tau``; complex ``tau`` gives the complex-step extension (J is analytic in τ).
    """
    tt = np.asarray(tau).reshape(-1)
    bounds = np.concatenate([np.array([t0], dtype=tt.dtype), tt, np.array([tf], dtype=tt.dtype)])
    x = np.asarray(x0, dtype=np.result_type(tt, float))
    W = np.asarray(weight, dtype=float)
    total = x.dtype.type(0)
    for seg, idx in enumerate(sequence):
        h = bounds[seg + 1] - bounds[seg]
        E, M = linear_segment(matrices[idx], W, h)
        total += x @ M @ x
        x = E @ x
    return total.item() if hasattr(total, "item") else total
