"""The compiled implementation's step loop (:func:`advance`, numba): one seed over a range of steps,
each phase an inlined helper (``inline="always"``: one compiled loop, as fast as one piece).
The per-step formulas it shares with the numpy implementation are :mod:`pipeline.sim.epuck.formulas`
and :mod:`pipeline.estimation.kernel_formulas`.
"""

from __future__ import annotations

import functools
import math
import types
from typing import Any, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from ...estimation.filter_definition import FilterDefinition, KernelArrays
from ...estimation.kernel_formulas import (
    edge_geometry_jit,
    grazing_test_jit,
    nees_adjugate_jit,
    sensor_position_jit,
)
from ...estimation.kernels import BUILT_IN, definitions_key, dispatchers, predict, update
from ...numba_cache import use_numba_cache
from .compiled_turn import turned_midpoint_step
from .formulas import chase_features_jit, chase_law_jit, wheel_travel_jit

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

# entries of the parameter array (compiled_layout._parameters)
DT, AXLE, VMAX, WHEEL_VAR, COS_POWER, FADE, WIDTH, DEBOUNCE = range(8)
MISS, FALSE_RATE, SIGMA, REACH, GATE, GRAZING, CLIP, DEPTH_MAX = range(8, 16)
# entries of the flag array
LABELLED, UPDATES, CODE, RECORD = range(4)
# the true pose and commanded speeds of a seed (tx, ty, tθ, v_c, ω_c)
TX, TY, TTH, VC, WC = range(5)
# counters of a seed
DETECTED, MISSED, FALSE, MISASSOCIATED, REJECTED, GRAZED = range(6)
# columns of the event log
EV_STEP, EV_MARK, EV_FALSE, EV_SENSOR, EV_USED, EV_GRAZING, EV_UPDATED = range(7)
# why the step loop returned (bits)
REFILL, LOG_FULL = 1, 2
_TWO_PI = 2.0 * math.pi

#: How the step loop's phases are compiled: inlined into :func:`advance`.
_inline = numba.njit(cache=True, inline="always", error_model="numpy")


class Loop(NamedTuple):
    """Everything :func:`advance` reads and writes for one seed (the tuples' entries by
    position, as listed).

    Attributes
    ----------
    par
        The model's scalars (``DT …``).
    flags
        The run's switches (``LABELLED …``).
    world
        The run's fixed arrays: (landmarks, gain, landmark chased at each step, desired path,
        lines, marking kinds, starts, directions, lengths, sensor offsets).
    draws
        (ratios, normals (·, 2), uniforms (·, M + 3)): the step's random numbers at rows
        ``k − c0``.
    kernel
        The estimator's arrays, advanced in place.
    seed
        The rest of the seed's state, advanced in place: (true pose and speeds (``TX …``),
        prev_on, entry thresholds, last_det, entry block, its next entries, the block drawn
        ahead, counts (``DETECTED …``)).
    log
        The event log: (event ints (·, 7: ``EV_STEP …``), event NIS, event count (1,)).
    out
        (state slot of each step, position, heading and tracking errors, NEES, state, state
        variance, recorded truth, estimate and covariance).
    scratch
        (sensor positions and distances (3, n_s), the step's detections (3, M + 1: marking,
        sensor, false), passes ended (M,), H (n,)).
    """

    par: NDArray[np.float64]
    flags: NDArray[np.int64]
    world: tuple[Any, ...]
    draws: tuple[Any, ...]
    kernel: KernelArrays
    seed: tuple[Any, ...]
    log: tuple[Any, ...]
    out: tuple[Any, ...]
    scratch: tuple[Any, ...]


@_inline
def _edge(
    loop: Loop, line: NDArray[np.float64], sensor: int
) -> tuple[float, float, float, float, float, float, bool]:
    """:func:`~pipeline.sim.epuck.sensing.edge_measurement` for one seed: the sensor ``sensor``
    entered the marking ``line`` = ``(a, b, c)`` of ``a x + b y + c = 0`` (unit normal).

    Returns ``(z, h, H₀, H₁, H₂, ΔR, grazing)``: the measurement ``∓w/2 + n·δ/2`` (m; 0 when
    grazing), ``h = a s_x + b s_y + c`` at the estimated sensor position (eqs. 5-6 at the
    sensor), its Jacobian on ``(x, y, θ)``, the variance to add (m²: ``(n·δ)²/12``, plus
    ``w²/4`` when grazing) and whether the side of entry was ambiguous
    (``|n·δ| ≤ k σ_θ |t·δ|``).
    """
    x, P, motion, par = loop.kernel.x, loop.kernel.P, loop.kernel.motion, loop.par
    offsets = loop.world[9]
    f, lat = offsets[sensor, 0], offsets[sensor, 1]
    ds, dth = motion[0], motion[1]
    a, b = line[0], line[1]
    h, H2, across, along = edge_geometry_jit(x[0], x[1], x[2], a, b, line[2], f, lat, ds, dth)
    grazing = grazing_test_jit(across, along, P[2, 2], par[GRAZING])
    half = 0.5 * par[WIDTH]
    extra = across * across / 12.0
    if grazing:
        return 0.0, h, a, b, H2, extra + half * half, True
    z = (-half if across > 0.0 else half) + 0.5 * across
    return z, h, a, b, H2, extra, False


@_inline
def _log(k: int, loop: Loop, tx: float, ty: float, tth: float) -> None:
    """Errors (m, rad; heading error wrapped to [−π, π]), tracking error (m) and NEES at step
    boundary ``k`` (:func:`~pipeline.estimation.batched.nees_of`, adjugate form), the full state
    at the sampled steps (with its covariance and the pose error, for the full-state NEES), and
    the recorded trajectory."""
    (slot, pos_err, head_err, track_err, nees) = loop.out[0:5]
    (st_out, sv_out, sc_out, se_out, rec_truth, rec_est, rec_cov) = loop.out[5:12]
    x, P, desired = loop.kernel.x, loop.kernel.P, loop.world[3]
    ex, ey, et = x[0] - tx, x[1] - ty, x[2] - tth
    et -= _TWO_PI * np.rint(et / _TWO_PI)
    pos_err[k] = np.sqrt(ex * ex + ey * ey)
    head_err[k] = abs(et)
    a, b, c, d, e, f = P[0, 0], P[0, 1], P[0, 2], P[1, 1], P[1, 2], P[2, 2]
    nees[k] = nees_adjugate_jit(ex, ey, et, a, b, c, d, e, f)
    dx = tx - desired[k, 0]
    dy = ty - desired[k, 1]
    track_err[k] = np.sqrt(dx * dx + dy * dy)
    i = slot[k]
    if i >= 0:
        for j in range(x.size):
            st_out[i, j] = x[j]
            sv_out[i, j] = P[j, j]
            for m in range(x.size):
                sc_out[i, j, m] = P[j, m]
        se_out[i, 0], se_out[i, 1], se_out[i, 2] = ex, ey, et
    if loop.flags[RECORD]:
        rec_truth[k, 0], rec_truth[k, 1], rec_truth[k, 2] = tx, ty, tth
        rec_est[k, 0], rec_est[k, 1], rec_est[k, 2] = x[0], x[1], x[2]
        rec_cov[k, 0], rec_cov[k, 1], rec_cov[k, 2] = a, b, c
        rec_cov[k, 3], rec_cov[k, 4], rec_cov[k, 5] = d, e, f


@_inline
def _command(loop: Loop, k: int, vc: float, wc: float) -> tuple[float, float, float, float]:
    """The chase law (eq. 17) at step ``k`` on the estimate, integrated and saturated
    (:func:`~pipeline.sim.epuck.batched.command_step`): ``(d_l, d_r, v_c, ω_c)``."""
    par, x, world = loop.par, loop.kernel.x, loop.world
    landmark = world[0][world[2][k]]
    dt, L, vmax, kpow, fade = par[DT], par[AXLE], par[VMAX], par[COS_POWER], par[FADE]
    rx = landmark[0] - x[0]
    ry = landmark[1] - x[1]
    along, _, d2, d, phi = chase_features_jit(rx, ry, np.cos(x[2]), np.sin(x[2]))
    if kpow == 0.0:
        z0 = d
    elif kpow == 2.0:
        z0 = along * along / d if d > 0 else 0.0
    else:
        z0 = d * abs(along / d if d > 0 else 1.0) ** kpow
    z2 = d2 / (d2 + fade * fade) * phi
    u0, u1 = chase_law_jit(world[1], z0, vc, z2, wc)
    v, w = vc + u0 * dt, wc + u1 * dt
    vl = v - 0.5 * L * w
    vr = v + 0.5 * L * w
    scale = max(1.0, max(abs(vl), abs(vr)) / vmax)
    if scale != 1.0:  # saturated (dividing by 1 changes no bit: skipped off the critical path)
        vl, vr = vl / scale, vr / scale
    dl, dr = vl * dt, vr * dt
    return dl, dr, 0.5 * (vl + vr), (vr - vl) / L


@_inline
def _marking_distances(j: int, loop: Loop) -> float:
    """Each sensor's distance (m) to marking ``j`` into ``scratch[0]`` row 2 (∞ off a segment's
    or ray's extent), from the sensor positions in rows 0-1; returns the smallest."""
    world, sens = loop.world, loop.scratch[0]
    lines, mkind, mstart, mdir, mlen = world[4], world[5], world[6], world[7], world[8]
    sx, sy, ah = sens[0], sens[1], sens[2]
    closest = np.inf
    for i in range(sx.shape[0]):
        hv = abs(lines[j, 0] * sx[i] + lines[j, 1] * sy[i] + lines[j, 2])
        if mkind[j] != 0:  # off a segment's or ray's extent is off the marking
            ext = (sx[i] - mstart[j, 0]) * mdir[j, 0] + (sy[i] - mstart[j, 1]) * mdir[j, 1]
            if not (ext >= 0.0 and ext <= mlen[j]):
                hv = np.inf
        ah[i] = hv
        closest = min(closest, hv)
    return closest


@_inline
def _sense(loop: Loop, t_now: float, u_row: NDArray[np.float64]) -> tuple[int, bool]:
    """The ground sensors (at the true pose, ``scratch[0]`` rows 0-1) against every marking at
    time ``t_now`` (s): passes, debounce and misses (the step's uniforms ``u_row``); the
    detections go to ``scratch[1]`` (marking, sensor, false). Returns ``(detections, whether a
    pass that ended needs the next entry block)``."""
    seed, scratch, par = loop.seed, loop.scratch, loop.par
    prev_on, thr, last_det, ebuf, enext, cnt = seed[1], seed[2], seed[3], seed[4], seed[5], seed[7]
    ah = scratch[0][2]
    ev_mark, ev_sensor, ev_false = scratch[1][0], scratch[1][1], scratch[1][2]
    left = scratch[2]
    n_ev = 0
    refill = False
    for j in range(thr.shape[0]):
        closest = _marking_distances(j, loop)
        on = closest <= thr[j]
        fire = on and not prev_on[j] and last_det[j] <= t_now - par[DEBOUNCE]
        passing = (prev_on[j] or on) and closest <= par[REACH]
        left[j] = prev_on[j] and not passing
        refill = refill or (left[j] and enext[j] >= ebuf.shape[0])
        prev_on[j] = passing
        if fire:
            last_det[j] = t_now
            if par[MISS] > 0.0 and not u_row[j] >= par[MISS]:
                cnt[MISSED] += 1
            else:
                cnt[DETECTED] += 1
                first = 0
                while not ah[first] <= thr[j]:
                    first += 1
                ev_mark[n_ev], ev_sensor[n_ev], ev_false[n_ev] = j, first, 0
                n_ev += 1
    return n_ev, refill


@_inline
def _new_entries(loop: Loop, refill: bool) -> None:
    """The next entry depth of every marking whose pass ended (``scratch[2]``), from the entry
    normals (:meth:`SeedStreams.entry_normals
    <pipeline.sim.epuck.config.SeedStreams.entry_normals>`: a used-up column redraws the seed's
    block, ``refill``)."""
    seed, par, left = loop.seed, loop.par, loop.scratch[2]
    thr, ebuf, enext, enew = seed[2], seed[4], seed[5], seed[6]
    sigma, clip, depth_max, half = par[SIGMA], par[CLIP], par[DEPTH_MAX], 0.5 * par[WIDTH]
    M = thr.shape[0]
    if refill:
        for i in range(ebuf.shape[0]):
            for j in range(M):
                ebuf[i, j] = enew[i, j]
        enext[:] = 0
    for j in range(M):
        if left[j]:  # the next entry into marking j gets a new entry point
            eps = sigma * min(max(ebuf[enext[j], j], -clip), clip)
            thr[j] = half - min(eps, depth_max * half)
            enext[j] += 1


@_inline
def _false_detection(loop: Loop, n_ev: int, u_row: NDArray[np.float64]) -> int:
    """A false detection at the step (at the rate ``par[FALSE_RATE]``), on a random marking and
    sensor; returns the step's number of detections."""
    par, cnt, evs = loop.par, loop.seed[7], loop.scratch[1]
    M, ns = loop.seed[2].shape[0], loop.scratch[0].shape[1]
    if par[FALSE_RATE] > 0.0 and u_row[M] < par[FALSE_RATE] * par[DT]:
        cnt[FALSE] += 1
        evs[0, n_ev] = min(int(u_row[M + 1] * M), M - 1)
        evs[1, n_ev] = min(int(u_row[M + 2] * ns), ns - 1)
        evs[2, n_ev] = 1
        n_ev += 1
    return n_ev


@_inline
def _associate(loop: Loop, sensor: int) -> tuple[int, float]:
    """The marking with the smallest Mahalanobis distance of the edge innovation at ``sensor``
    (:func:`~pipeline.sim.epuck.sensing.associate`) and that distance."""
    P, lines, par = loop.kernel.P, loop.world[4], loop.par
    r_sensor = par[SIGMA] * par[SIGMA]
    used, best_d2 = 0, np.inf
    for m in range(lines.shape[0]):
        z, h, H0, H1, H2, extra, _ = _edge(loop, lines[m], sensor)
        hph = (
            H0 * (P[0, 0] * H0 + P[0, 1] * H1 + P[0, 2] * H2)
            + H1 * (P[1, 0] * H0 + P[1, 1] * H1 + P[1, 2] * H2)
            + H2 * (P[2, 0] * H0 + P[2, 1] * H1 + P[2, 2] * H2)
        )
        dm = (z - h) ** 2 / (hph + r_sensor + extra)
        if m == 0 or dm < best_d2:
            used, best_d2 = m, dm
    return used, best_d2


@_inline
def _apply_events(loop: Loop, n_ev: int, step: int) -> None:
    """Log the step's detections (at step boundary ``step``) and update the estimator by each
    (associated when the markings are anonymous; rejected beyond the χ² gate)."""
    par, flags, lines, cnt = loop.par, loop.flags, loop.world[4], loop.seed[7]
    code = flags[CODE]
    ev_i, ev_f, ev_n = loop.log
    evs, Hn = loop.scratch[1], loop.scratch[3]
    r_sensor = par[SIGMA] * par[SIGMA]
    for e in range(n_ev):
        j, sensor, is_false = evs[0, e], evs[1, e], evs[2, e] != 0
        r = ev_n[0]
        ev_n[0] += 1
        ev_i[r, EV_STEP], ev_i[r, EV_MARK] = step, j
        ev_i[r, EV_FALSE], ev_i[r, EV_SENSOR] = is_false, sensor
        ev_i[r, EV_USED], ev_i[r, EV_GRAZING], ev_i[r, EV_UPDATED] = -1, 0, 0
        ev_f[r] = np.nan
        if flags[UPDATES] == 0:
            continue
        used = j
        if flags[LABELLED] == 0:  # associate: the smallest Mahalanobis distance, χ² gate
            used, best_d2 = _associate(loop, sensor)
            if not best_d2 <= par[GATE]:
                cnt[REJECTED] += 1
                continue
            if not is_false and used != j:
                cnt[MISASSOCIATED] += 1
        z, h, H0, H1, H2, extra, grazing = _edge(loop, lines[used], sensor)
        cnt[GRAZED] += grazing
        Hn[0], Hn[1], Hn[2] = H0, H1, H2
        nu, var = update(code, loop.kernel, z, h, Hn, r_sensor + extra)
        ev_i[r, EV_USED], ev_i[r, EV_GRAZING], ev_i[r, EV_UPDATED] = used, grazing, 1
        ev_f[r] = nu * nu / var


# numba's type stubs do not list its `_nrt` flag
@numba.njit(cache=True, nogil=True, _nrt=False, error_model="numpy")  # type: ignore[call-overload, untyped-decorator]
def advance(k0: int, k1: int, c0: int, loop: Loop) -> tuple[int, int]:
    """Advance the seed of ``loop`` over steps ``k0 … k1 − 1`` (its draws at rows ``k − c0``);
    step boundary 0 is logged when ``k0 == 0``.

    Returns ``(next step, reason)``: the loop stops early, after a whole step, when it used the
    pre-drawn entry block (reason :data:`REFILL`) or when the event log may not hold another
    step (:data:`LOG_FULL`). Compiled without numba's runtime (``_nrt=False``: it
    allocates nothing), which would otherwise cost two atomic operations per array argument of
    every call in the step loop.
    """
    par, offsets, kernel, dyn = loop.par, loop.world[9], loop.kernel, loop.seed[0]
    ratios, normals, uniforms = loop.draws
    sens = loop.scratch[0]
    q, L, M = par[WHEEL_VAR], par[AXLE], loop.seed[2].shape[0]
    tx, ty, tth, vc, wc = dyn[TX], dyn[TY], dyn[TTH], dyn[VC], dyn[WC]
    if k0 == 0:
        _log(0, loop, tx, ty, tth)
    for k in range(k0, k1):
        row = k - c0
        dl, dr, vc, wc = _command(loop, k, vc, wc)
        ds_t, dth_t = wheel_travel_jit(
            dl, dr, normals[row, 0], normals[row, 1], q, ratios[0], ratios[1], ratios[2], L
        )
        tx, ty, tth, ct, st = turned_midpoint_step(tx, ty, tth, ds_t, dth_t)
        predict(loop.flags[CODE], kernel, dl, dr)
        for i in range(offsets.shape[0]):
            sens[0, i], sens[1, i] = sensor_position_jit(
                tx, ty, ct, st, offsets[i, 0], offsets[i, 1]
            )
        n_ev, refill = _sense(loop, (k + 1) * par[DT], uniforms[row])
        _new_entries(loop, refill)
        n_ev = _false_detection(loop, n_ev, uniforms[row])
        _apply_events(loop, n_ev, k + 1)
        _log(k + 1, loop, tx, ty, tth)
        status = REFILL if refill else 0
        if loop.log[2][0] + M + 1 > loop.log[0].shape[0]:
            status |= LOG_FULL
        if status:
            dyn[TX], dyn[TY], dyn[TTH], dyn[VC], dyn[WC] = tx, ty, tth, vc, wc
            return k + 1, status
    dyn[TX], dyn[TY], dyn[TTH], dyn[VC], dyn[WC] = tx, ty, tth, vc, wc
    return k1, 0


#: The functions that call a filter's kernels (:func:`advance_for` compiles them anew).
_CALLERS = ("_apply_events", "advance")


@functools.cache
def advance_for(definitions: tuple[FilterDefinition, ...]) -> Any:
    """:func:`advance` for the filters ``definitions`` (a seed's kernel code is a position in
    it): :func:`advance` itself for :data:`~pipeline.estimation.kernels.BUILT_IN`; else the
    kernels' callers compiled anew with its dispatchers, the loop cached on disk under a name
    carrying :func:`~pipeline.estimation.kernels.definitions_key` (numba files a cached
    function by source file and qualified name, which it shares with :func:`advance`)."""
    if definitions == BUILT_IN:
        return advance
    names = dict(globals())
    names["predict"], names["update"] = dispatchers(definitions)
    key = definitions_key(definitions)
    for name in _CALLERS:
        original = globals()[name]
        rebuilt = types.FunctionType(original.py_func.__code__, names, name)
        options = {k: v for k, v in original.targetoptions.items() if k != "nopython"}
        if name == "advance":  # the loop (its callees are inlined into it)
            rebuilt.__qualname__ = f"{name}_{key}"
            options["cache"] = True
        names[name] = numba.njit(**options)(rebuilt)
    return names["advance"]
