"""Compiled loops (numba) of the Markov grid's motion and sensor updates,
:func:`pipeline.estimation.markov_grid.move` and :func:`~pipeline.estimation.markov_grid.observe`.

:mod:`pipeline.estimation.markov_grid` builds their inputs (the kernels' weights and the order of
their terms) and imports this module when it first updates a grid, so importing the grid, the
replay or the command line does not import numba.

The motion update runs row by row: for position row ``j`` it blurs row ``j`` of every heading's
layer along x (rows ``j + o`` of the layer, one per kernel term) and then along y (within the
row), and then mixes the headings (W.3); a row of every heading fits in the first-level cache,
and nothing the size of the grid is written but the result. Every output element is a sum over
the kernel's terms in the order the term arrays list them, so the caller decides the rounding
(:func:`pipeline.estimation.markov_grid.correlation_terms`). The loops allocate only a few rows
and follow numpy's floating-point error model; no multiply and add is fused (numba does not
contract them unless asked to).
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from ..numba_cache import use_numba_cache

Array = NDArray[np.float64]
Index = NDArray[np.int64]

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

_inline = numba.njit(cache=True, inline="always", error_model="numpy")


@_inline
def _x_row(
    layer: Array,
    j: int,
    off: Index,
    w: Array,
    count: int,
    symmetric: bool,
    dst: Array,
) -> None:
    """Row ``j`` of ``layer`` (nx, ny) blurred along x into ``dst`` (ny).

    Terms ``t < count``: source row ``j + off[t]`` with weight ``w[t]``, summed in order from
    zero; rows off the grid read zero. When ``symmetric``, term 0 is the centre (the sum starts
    at ``layer[j] w[0]``) and term ``t ≥ 1`` the pair of rows ``j ± off[t]``, added first:
    ``(layer[j + o] + layer[j − o]) w[t]``.
    """
    nx, ny = layer.shape
    if symmetric:
        c = w[0]
        src = layer[j]
        for k in range(ny):
            dst[k] = src[k] * c
        for t in range(1, count):
            a = j + off[t]
            b = j - off[t]
            f = w[t]
            if 0 <= a < nx and 0 <= b < nx:
                lo, hi = layer[a], layer[b]
                for k in range(ny):
                    dst[k] += (lo[k] + hi[k]) * f
            elif 0 <= a < nx or 0 <= b < nx:  # the other row is off the grid: (x + 0) w
                src = layer[a] if 0 <= a < nx else layer[b]
                for k in range(ny):
                    dst[k] += src[k] * f
    else:
        first = True  # the sum starts from zero: 0 + f x for the first term on the grid
        for t in range(count):
            a = j + off[t]
            if 0 <= a < nx:
                f = w[t]
                src = layer[a]
                if first:
                    for k in range(ny):
                        dst[k] = 0.0 + f * src[k]
                    first = False
                else:
                    for k in range(ny):
                        dst[k] += f * src[k]
        if first:  # every term off the grid
            for k in range(ny):
                dst[k] = 0.0


@_inline
def _y_row(
    row: Array, pad: int, off: Index, w: Array, count: int, symmetric: bool, dst: Array
) -> None:
    """``row[pad : pad + ny]`` blurred along y into ``dst`` (ny): element ``k`` sums the terms
    ``row[pad + k + off[t]] w[t]`` as :func:`_x_row` sums rows; ``row``'s margins of ``pad``
    zeros stand for the cells off the grid."""
    ny = dst.shape[0]
    if symmetric:
        c = w[0]
        src = row[pad : pad + ny]
        for k in range(ny):
            dst[k] = src[k] * c
        for t in range(1, count):
            o = off[t]
            f = w[t]
            lo = row[pad + o : pad + o + ny]
            hi = row[pad - o : pad - o + ny]
            for k in range(ny):
                dst[k] += (lo[k] + hi[k]) * f
    else:
        for t in range(count):
            o = off[t]
            f = w[t]
            src = row[pad + o : pad + o + ny]
            if t == 0:  # the sum starts from zero
                for k in range(ny):
                    dst[k] = 0.0 + f * src[k]
            else:
                for k in range(ny):
                    dst[k] += f * src[k]


@numba.njit(cache=True, error_model="numpy")
def move_grid(
    P: Array,
    x_off: Index,
    x_w: Array,
    x_count: Index,
    x_symmetric: NDArray[np.bool_],
    y_off: Index,
    y_w: Array,
    y_count: Index,
    y_symmetric: NDArray[np.bool_],
    pad: int,
    h_shift: Index,
    h_w: Array,
    out: Array,
) -> None:
    """The motion update (W.2)-(W.4) of ``P`` (H, nx, ny) into ``out`` (H, nx, ny).

    Parameters
    ----------
    P
        The grid before the step, C-contiguous.
    x_off, x_w, x_count, x_symmetric
        Heading ``i``'s kernel along x: (H, T) source offsets (cells) and weights, (H,) the
        number of terms and whether the first is the centre of symmetric pairs (:func:`_x_row`).
    y_off, y_w, y_count, y_symmetric
        The same along y.
    pad
        At least the largest ``|y_off|`` of a term in use (cells).
    h_shift, h_w
        (M,) the heading kernel: layer ``o`` of ``out`` is ``Σ_m h_w[m] moved[(o − h_shift[m])
        mod H]``, summed in order of ``m`` from zero (``moved``: the layers blurred along x
        and y).
    out
        The result, written.
    """
    H, nx, ny = P.shape
    row = np.zeros(ny + 2 * pad)  # margins of pad zeros: the cells off the grid along y
    inner = row[pad : pad + ny]
    block = np.empty((H, ny))
    M = h_w.shape[0]
    for j in range(nx):
        for i in range(H):
            _x_row(P[i], j, x_off[i], x_w[i], x_count[i], x_symmetric[i], inner)
            _y_row(row, pad, y_off[i], y_w[i], y_count[i], y_symmetric[i], block[i])
        for o in range(H):
            dst = out[o, j]
            src = block[(o - h_shift[0]) % H]
            f = h_w[0]
            for k in range(ny):
                dst[k] = f * src[k]
            for m in range(1, M):
                src = block[(o - h_shift[m]) % H]
                f = h_w[m]
                for k in range(ny):
                    dst[k] += f * src[k]


@numba.njit(cache=True, error_model="numpy")
def weigh(P: Array, joint: Array, index: NDArray[np.unsignedinteger[Any]], out: Array) -> None:
    """``out = P · joint[index]`` elementwise (all (H, nx, ny), C-contiguous): the grid times
    the sensors' joint likelihood of each cell (W.5)."""
    p = P.ravel()
    q = index.ravel()
    o = out.ravel()
    for c in range(p.shape[0]):
        o[c] = p[c] * joint[q[c]]


@numba.njit(cache=True, error_model="numpy")
def scale_shift(a: Array, scale: float, shift: float) -> None:
    """``a ← a · scale + shift`` in place (C-contiguous; the product rounded, then the sum)."""
    v = a.ravel()
    for c in range(v.shape[0]):
        v[c] = v[c] * scale + shift
