"""The compiled step loop's pose step with the sensors' heading turned from the midpoint's
(:func:`turned_midpoint_step`, numba, inlined into
:func:`pipeline.sim.epuck.compiled_step.advance`): eq. (C.5)'s midpoint rule with one
``sincos`` call fewer a step."""

from __future__ import annotations

import numba
import numpy as np

from ...numba_cache import use_numba_cache

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

#: Half-turns (rad) up to which :func:`turned_midpoint_step` turns the midpoint heading's
#: cosine and sine by its series (larger ones call the cosine and sine).
_SERIES_TURN = 0.125


@numba.njit(cache=True, inline="always", error_model="numpy")
def turned_midpoint_step(
    x: float, y: float, th: float, ds: float, dth: float
) -> tuple[float, float, float, float, float]:
    """:func:`~pipeline.sim.epuck.formulas.midpoint_step` (the same operations: the same bits
    of the pose) and the cosine and sine of the new heading for the sensors, turned from those
    of the midpoint heading ``θ_m = θ + Δθ/2`` by the half-turn ``h = Δθ/2``:
    ``cos θ' = c_m cos h − s_m sin h``, ``sin θ' = s_m cos h + c_m sin h``, with ``cos h`` and
    ``sin h`` by their Taylor series to ``h¹²`` and ``h¹¹`` (truncation below ``h¹³/13! <
    1e-21`` for ``|h| ≤`` :data:`_SERIES_TURN`; larger turns call the cosine and sine).

    This saves one of a step's four ``sincos`` calls. The pair is the cosine and sine of the
    exact sum ``θ_m + h``, not of its rounding ``θ'``, so it differs from ``cos θ'``, ``sin θ'``
    by up to half a unit in the last place of ``θ'`` (about 3e-15 at headings of tens of
    radians) and a few units in its own last place: the sensors' world positions move by less
    than 1e-16 m (offsets of a few cm). They enter the run only through comparisons with the
    entry thresholds and the reach, whose outcomes such a difference changes only for a sensor
    within 1e-16 m of one, so the runs' outputs keep their bits (the digest tests hold them)."""
    th_m = th + 0.5 * dth
    c, s = np.cos(th_m), np.sin(th_m)
    h = 0.5 * dth
    if abs(h) <= _SERIES_TURN:  # Horner: cos h = Σ (−1)ⁱ h²ⁱ/(2i)!, sin h = h Σ (−1)ⁱ h²ⁱ/(2i+1)!
        h2 = h * h
        ch = 1.0 / 479001600.0
        for coef in (-1.0 / 3628800.0, 1.0 / 40320.0, -1.0 / 720.0, 1.0 / 24.0, -0.5, 1.0):
            ch = ch * h2 + coef
        sh = -1.0 / 39916800.0
        for coef in (1.0 / 362880.0, -1.0 / 5040.0, 1.0 / 120.0, -1.0 / 6.0, 1.0):
            sh = sh * h2 + coef
        sh = sh * h
    else:
        ch, sh = np.cos(h), np.sin(h)
    return x + ds * c, y + ds * s, th + dth, c * ch - s * sh, s * ch + c * sh
