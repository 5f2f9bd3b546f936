"""The e-puck experiment of sec. V compiled with numba: one seed's whole run in a fused step
loop, for the estimators that have a compiled kernel (:data:`pipeline.estimation.kernels.KERNELS`).

It runs the model of :func:`pipeline.sim.epuck_engine.run_epuck` (the documented reference: see
its module docstring) and returns the same :class:`~pipeline.sim.epuck_engine.EpuckRun`; the
tests hold both to 1e-9 and to identical counts and event logs. Per control step, in one compiled
loop: the chase law (eq. 17) from the estimate, integrated and saturated into wheel speeds
(:func:`~pipeline.robots.wheel_speeds`); the true motion with its random and systematic wheel
errors (:func:`~pipeline.sim.epuck_engine.true_travel`); the estimator's prediction; the ground
sensors against every marking (lines, segments, rays; entry thresholds, debounce, misses, false
detections); the association of anonymous detections
(:func:`~pipeline.sim.epuck_engine.associate`); the edge measurement at the detecting sensor
(eqs. 5-7, :func:`~pipeline.sim.epuck_engine.edge_measurement`); the update; and the errors
and NEES (:func:`~pipeline.estimation.batched.nees_of`) at the step.

The random numbers are the draws of :class:`~pipeline.sim.epuck_config.SeedStreams`, bit for bit:
the same per-seed generators, drawn in Python a chunk of steps at a time (:class:`_SeedDraws`).
The entry normals are consumed as the run goes (a refill redraws all of a seed's columns); the
next block is always drawn ahead, and the loop stops after a step that used it so that Python
draws the one after. Seeds run one after the other (single-threaded: sweeps parallelize across
processes), each over all its steps, so small batches are as fast per robot-step as large ones.

The loop compiles once (about 7-10 s) into numba's on-disk cache; a fresh process then loads it
in a fraction of a second (the cache directory is named by the content of every module with
compiled code, :func:`pipeline.numba_cache_dir`, so an edit of the kernels recompiles it). Every
size (steps, markings, sensors, state) reaches it as an array shape and every parameter as an
array entry, so no scenario or estimator recompiles it.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from ..estimation.kernels import KERNELS, EstimatorKernel, model_array, predict, update
from ..estimation.registry import estimator
from . import epuck_config
from .epuck_config import (
    ENTRY_CLIP,
    ENTRY_DEPTH_MAX,
    EpuckConfig,
    substream,
)
from .epuck_engine import (
    GRAZING_SIGMAS,
    STATE_PERIOD,
    EpuckRun,
    initial_estimate,
)

#: Steps of random numbers drawn per chunk (any value gives the same draws).
CHUNK_STEPS = 2048
#: Rows of a seed's event log between two drains.
EVENT_LOG = 1024

# entries of the parameter array (:func:`_parameters`)
(
    _DT,
    _AXLE,
    _VMAX,
    _WHEEL_VAR,
    _COS_POWER,
    _FADE,
    _WIDTH,
    _DEBOUNCE,
    _MISS,
    _FALSE_RATE,
    _SIGMA,
    _REACH,
    _GATE,
    _GRAZING,
    _CLIP,
    _DEPTH_MAX,
) = range(16)
# entries of the flag array
_LABELLED, _UPDATES, _CODE, _RECORD = range(4)
# the true pose and commanded speeds of a seed (tx, ty, tθ, v_c, ω_c)
_TX, _TY, _TTH, _VC, _WC = range(5)
# counters of a seed
_DETECTED, _MISSED, _FALSE, _MISASSOCIATED, _REJECTED, _GRAZED = range(6)
# columns of the event log
_EV_STEP, _EV_MARK, _EV_FALSE, _EV_SENSOR, _EV_USED, _EV_GRAZING, _EV_UPDATED = range(7)
# why the step loop returned (bits)
_REFILL, _LOG_FULL = 1, 2
_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, inline="always", error_model="numpy")
def _edge(
    x: NDArray[np.float64],
    theta_var: float,
    a: float,
    b: float,
    cc: float,
    f: float,
    lat: float,
    width: float,
    ds: float,
    dth: float,
    k_graze: float,
) -> tuple[float, float, float, float, float, float, bool]:
    """:func:`~pipeline.sim.epuck_engine.edge_measurement` for one seed: the sensor at
    ``(f, lat)`` (m, robot frame) entered the marking ``a x + b y + cc = 0`` (unit normal).

    Returns ``(z, h, H₀, H₁, H₂, ΔR, grazing)``: the measurement ``∓w/2 + n·δ/2`` (m; 0 when
    grazing), ``h = a s_x + b s_y + c`` at the estimated sensor position (eqs. 5-6 at the
    sensor), its Jacobian on ``(x, y, θ)``, the variance to add (m²: ``(n·δ)²/12``, plus
    ``w²/4`` when grazing) and whether the side of entry was ambiguous
    (``|n·δ| ≤ k σ_θ |t·δ|``).
    """
    th = x[2]
    c, s = np.cos(th), np.sin(th)
    sx = x[0] + f * c - lat * s
    sy = x[1] + f * s + lat * c
    h = a * sx + b * sy + cc
    H2 = a * (-f * s - lat * c) + b * (f * c - lat * s)
    thb = th - dth
    cb, sb = np.cos(thb), np.sin(thb)
    cm, sm = np.cos(th - 0.5 * dth), np.sin(th - 0.5 * dth)
    dx = ds * cm + f * (c - cb) - lat * (s - sb)
    dy = ds * sm + f * (s - sb) + lat * (c - cb)
    across = a * dx + b * dy
    along = a * dy - b * dx
    grazing = abs(across) <= k_graze * np.sqrt(theta_var) * abs(along)
    half = 0.5 * width
    extra = across * across / 12.0
    if grazing:
        return 0.0, h, a, b, H2, extra + half * half, True
    z = (-half if across > 0.0 else half) + 0.5 * across
    return z, h, a, b, H2, extra, False


@numba.njit(cache=True, inline="always", error_model="numpy")
def _log(
    k: int,
    flags: NDArray[np.int64],
    desired: NDArray[np.float64],
    x: NDArray[np.float64],
    P: NDArray[np.float64],
    tx: float,
    ty: float,
    tth: float,
    slot: NDArray[np.int64],
    pos_err: NDArray[np.float64],
    head_err: NDArray[np.float64],
    track_err: NDArray[np.float64],
    nees: NDArray[np.float64],
    st_out: NDArray[np.float64],
    sv_out: NDArray[np.float64],
    rec_truth: NDArray[np.float64],
    rec_est: NDArray[np.float64],
    rec_cov: NDArray[np.float64],
) -> None:
    """Errors (m, rad; heading error wrapped to [−π, π]), tracking error (m) and NEES at step
    boundary ``k`` (:func:`~pipeline.estimation.batched.nees_of`, adjugate form), the full state
    at the sampled steps, and the recorded trajectory."""
    ex, ey, et = x[0] - tx, x[1] - ty, x[2] - tth
    et -= _TWO_PI * np.rint(et / _TWO_PI)
    pos_err[k] = np.sqrt(ex * ex + ey * ey)
    head_err[k] = abs(et)
    a, b, c, d, e, f = P[0, 0], P[0, 1], P[0, 2], P[1, 1], P[1, 2], P[2, 2]
    A = d * f - e * e
    B = c * e - b * f
    C = b * e - c * d
    D = a * f - c * c
    E = b * c - a * e
    F = a * d - b * b
    det = a * A + b * B + c * C
    q = A * ex * ex + D * ey * ey + F * et * et + 2.0 * (B * ex * ey + C * ex * et + E * ey * et)
    nees[k] = q / det
    dx = tx - desired[k, 0]
    dy = ty - desired[k, 1]
    track_err[k] = np.sqrt(dx * dx + dy * dy)
    i = slot[k]
    if i >= 0:
        for j in range(x.size):
            st_out[i, j] = x[j]
            sv_out[i, j] = P[j, j]
    if flags[_RECORD]:
        rec_truth[k, 0], rec_truth[k, 1], rec_truth[k, 2] = tx, ty, tth
        rec_est[k, 0], rec_est[k, 1], rec_est[k, 2] = x[0], x[1], x[2]
        rec_cov[k, 0], rec_cov[k, 1], rec_cov[k, 2] = a, b, c
        rec_cov[k, 3], rec_cov[k, 4], rec_cov[k, 5] = d, e, f


# numba's type stubs do not list its `_nrt` flag
@numba.njit(cache=True, _nrt=False, error_model="numpy")  # type: ignore[call-overload, untyped-decorator]
def _advance(
    k0: int,
    k1: int,
    par: NDArray[np.float64],
    flags: NDArray[np.int64],
    landmarks: NDArray[np.float64],
    gain: NDArray[np.float64],
    mode_of_step: NDArray[np.int64],
    desired: NDArray[np.float64],
    lines: NDArray[np.float64],
    mkind: NDArray[np.int64],
    mstart: NDArray[np.float64],
    mdir: NDArray[np.float64],
    mlen: NDArray[np.float64],
    offsets: NDArray[np.float64],
    model: NDArray[np.float64],
    ratios: NDArray[np.float64],
    normals: NDArray[np.float64],
    uniforms: NDArray[np.float64],
    c0: int,
    x: NDArray[np.float64],
    P: NDArray[np.float64],
    motion: NDArray[np.float64],
    dyn: NDArray[np.float64],
    prev_on: NDArray[np.bool_],
    thr: NDArray[np.float64],
    last_det: NDArray[np.float64],
    ebuf: NDArray[np.float64],
    enext: NDArray[np.int64],
    enew: NDArray[np.float64],
    cnt: NDArray[np.int64],
    ev_i: NDArray[np.int64],
    ev_f: NDArray[np.float64],
    ev_n: NDArray[np.int64],
    slot: NDArray[np.int64],
    pos_err: NDArray[np.float64],
    head_err: NDArray[np.float64],
    track_err: NDArray[np.float64],
    nees: NDArray[np.float64],
    st_out: NDArray[np.float64],
    sv_out: NDArray[np.float64],
    rec_truth: NDArray[np.float64],
    rec_est: NDArray[np.float64],
    rec_cov: NDArray[np.float64],
    sens: NDArray[np.float64],
    evs: NDArray[np.int64],
    left: NDArray[np.bool_],
    Hn: NDArray[np.float64],
    work: NDArray[np.float64],
) -> tuple[int, int]:
    """Advance one seed over steps ``k0 … k1 − 1`` (the step's random numbers at rows
    ``k − c0`` of ``normals`` (·, 2) and ``uniforms`` (·, M + 3)); step boundary 0 is logged
    when ``k0 == 0``. Returns ``(next step, reason)``: the loop stops early, after a whole step,
    when it used the pre-drawn entry block (reason :data:`_REFILL`) or when the event log may
    not hold another step (:data:`_LOG_FULL`). All state is carried in the arrays; ``sens``,
    ``evs``, ``left``, ``Hn`` and ``work`` are scratch. Compiled without numba's reference
    counting (``_nrt=False``: it allocates nothing), which would otherwise cost two atomic
    operations per array argument of every call in the step loop."""
    dt, L, vmax, q = par[_DT], par[_AXLE], par[_VMAX], par[_WHEEL_VAR]
    kpow, fade = par[_COS_POWER], par[_FADE]
    width, debounce, miss, false_rate = par[_WIDTH], par[_DEBOUNCE], par[_MISS], par[_FALSE_RATE]
    sigma, reach, gate, k_graze = par[_SIGMA], par[_REACH], par[_GATE], par[_GRAZING]
    clip, depth_max = par[_CLIP], par[_DEPTH_MAX]
    labelled, updates, code = flags[_LABELLED] != 0, flags[_UPDATES] != 0, flags[_CODE]
    M, ns = lines.shape[0], offsets.shape[0]
    kl, kr, kb = ratios[0], ratios[1], ratios[2]
    r_sensor = sigma * sigma
    half = 0.5 * width
    sx, sy, ah = sens[0], sens[1], sens[2]
    ev_mark, ev_sensor, ev_false = evs[0], evs[1], evs[2]
    tx, ty, tth, vc, wc = dyn[_TX], dyn[_TY], dyn[_TTH], dyn[_VC], dyn[_WC]
    if k0 == 0:
        _log(
            0,
            flags,
            desired,
            x,
            P,
            tx,
            ty,
            tth,
            slot,
            pos_err,
            head_err,
            track_err,
            nees,
            st_out,
            sv_out,
            rec_truth,
            rec_est,
            rec_cov,
        )
    for k in range(k0, k1):
        status = 0
        row = k - c0
        # the chase law (eq. 17) on the estimate, integrated and saturated
        lm = mode_of_step[k]
        rx = landmarks[lm, 0] - x[0]
        ry = landmarks[lm, 1] - x[1]
        c, s = np.cos(x[2]), np.sin(x[2])
        along = rx * c + ry * s
        across = ry * c - rx * s
        d2 = rx * rx + ry * ry
        d = np.sqrt(d2)
        phi = np.arctan2(across, along)
        if kpow == 0.0:
            z0 = d
        elif kpow == 2.0:
            z0 = along * along / d if d > 0 else 0.0
        else:
            z0 = d * abs(along / d if d > 0 else 1.0) ** kpow
        z2 = d2 / (d2 + fade * fade) * phi
        u0 = -(gain[0, 0] * z0 + gain[0, 1] * vc + gain[0, 2] * z2 + gain[0, 3] * wc)
        u1 = -(gain[1, 0] * z0 + gain[1, 1] * vc + gain[1, 2] * z2 + gain[1, 3] * wc)
        v, w = vc + u0 * dt, wc + u1 * dt
        vl = v - 0.5 * L * w
        vr = v + 0.5 * L * w
        scale = max(1.0, max(abs(vl), abs(vr)) / vmax)
        vl, vr = vl / scale, vr / scale
        dl, dr = vl * dt, vr * dt
        vc, wc = 0.5 * (vl + vr), (vr - vl) / L
        # the true motion (true_travel), midpoint rule
        dl_t = (dl + np.sqrt(q * abs(dl)) * normals[row, 0]) * kl
        dr_t = (dr + np.sqrt(q * abs(dr)) * normals[row, 1]) * kr
        ds_t, dth_t = 0.5 * (dl_t + dr_t), (dr_t - dl_t) / (L * kb)
        th_t = tth + 0.5 * dth_t
        tx = tx + ds_t * np.cos(th_t)
        ty = ty + ds_t * np.sin(th_t)
        tth = tth + dth_t
        predict(code, model, x, P, dl, dr, motion)
        # the ground sensors against every marking
        t_now = (k + 1) * dt
        ct, st = np.cos(tth), np.sin(tth)
        for i in range(ns):
            sx[i] = tx + offsets[i, 0] * ct - offsets[i, 1] * st
            sy[i] = ty + offsets[i, 0] * st + offsets[i, 1] * ct
        n_ev = 0
        refill = False
        for j in range(M):
            closest = np.inf
            for i in range(ns):
                hv = abs(lines[j, 0] * sx[i] + lines[j, 1] * sy[i] + lines[j, 2])
                if mkind[j] != 0:  # off a segment's or ray's extent is off the marking
                    ext = (sx[i] - mstart[j, 0]) * mdir[j, 0] + (sy[i] - mstart[j, 1]) * mdir[j, 1]
                    if not (ext >= 0.0 and ext <= mlen[j]):
                        hv = np.inf
                ah[i] = hv
                closest = min(closest, hv)
            on = closest <= thr[j]
            fire = on and not prev_on[j] and last_det[j] <= t_now - debounce
            passing = (prev_on[j] or on) and closest <= reach
            left[j] = prev_on[j] and not passing
            refill = refill or (left[j] and enext[j] >= ebuf.shape[0])
            prev_on[j] = passing
            if fire:
                last_det[j] = t_now
                if miss > 0.0 and not uniforms[row, j] >= miss:
                    cnt[_MISSED] += 1
                else:
                    cnt[_DETECTED] += 1
                    first = 0
                    while not ah[first] <= thr[j]:
                        first += 1
                    ev_mark[n_ev], ev_sensor[n_ev], ev_false[n_ev] = j, first, 0
                    n_ev += 1
        if refill:  # SeedStreams.entry_normals: a used-up column redraws the seed's block
            for i in range(ebuf.shape[0]):
                for j in range(M):
                    ebuf[i, j] = enew[i, j]
            enext[:] = 0
            status |= _REFILL
        for j in range(M):
            if left[j]:  # the next entry into marking j gets a new entry point
                eps = sigma * min(max(ebuf[enext[j], j], -clip), clip)
                thr[j] = half - min(eps, depth_max * half)
                enext[j] += 1
        if false_rate > 0.0 and uniforms[row, M] < false_rate * dt:
            cnt[_FALSE] += 1
            ev_mark[n_ev] = min(int(uniforms[row, M + 1] * M), M - 1)
            ev_sensor[n_ev] = min(int(uniforms[row, M + 2] * ns), ns - 1)
            ev_false[n_ev] = 1
            n_ev += 1
        for e in range(n_ev):
            j, sensor, is_false = ev_mark[e], ev_sensor[e], ev_false[e] != 0
            r = ev_n[0]
            ev_n[0] += 1
            ev_i[r, _EV_STEP], ev_i[r, _EV_MARK] = k + 1, j
            ev_i[r, _EV_FALSE], ev_i[r, _EV_SENSOR] = is_false, sensor
            ev_i[r, _EV_USED], ev_i[r, _EV_GRAZING], ev_i[r, _EV_UPDATED] = -1, 0, 0
            ev_f[r] = np.nan
            if not updates:
                continue
            f, lat = offsets[sensor, 0], offsets[sensor, 1]
            mds, mdth = motion[0], motion[1]
            used = j
            if not labelled:  # associate: the smallest Mahalanobis distance, χ² gate
                best_d2 = np.inf
                for m in range(M):
                    z, h, H0, H1, H2, extra, _ = _edge(
                        x,
                        P[2, 2],
                        lines[m, 0],
                        lines[m, 1],
                        lines[m, 2],
                        f,
                        lat,
                        width,
                        mds,
                        mdth,
                        k_graze,
                    )
                    hph = (
                        H0 * (P[0, 0] * H0 + P[0, 1] * H1 + P[0, 2] * H2)
                        + H1 * (P[1, 0] * H0 + P[1, 1] * H1 + P[1, 2] * H2)
                        + H2 * (P[2, 0] * H0 + P[2, 1] * H1 + P[2, 2] * H2)
                    )
                    dm = (z - h) ** 2 / (hph + r_sensor + extra)
                    if m == 0 or dm < best_d2:
                        used, best_d2 = m, dm
                if not best_d2 <= gate:
                    cnt[_REJECTED] += 1
                    continue
                if not is_false and used != j:
                    cnt[_MISASSOCIATED] += 1
            z, h, H0, H1, H2, extra, grazing = _edge(
                x,
                P[2, 2],
                lines[used, 0],
                lines[used, 1],
                lines[used, 2],
                f,
                lat,
                width,
                mds,
                mdth,
                k_graze,
            )
            cnt[_GRAZED] += grazing
            Hn[0], Hn[1], Hn[2] = H0, H1, H2
            nu, var = update(code, x, P, z, h, Hn, r_sensor + extra, work)
            ev_i[r, _EV_USED], ev_i[r, _EV_GRAZING], ev_i[r, _EV_UPDATED] = used, grazing, 1
            ev_f[r] = nu * nu / var
        _log(
            k + 1,
            flags,
            desired,
            x,
            P,
            tx,
            ty,
            tth,
            slot,
            pos_err,
            head_err,
            track_err,
            nees,
            st_out,
            sv_out,
            rec_truth,
            rec_est,
            rec_cov,
        )
        if ev_n[0] + M + 1 > ev_i.shape[0]:
            status |= _LOG_FULL
        if status:
            dyn[_TX], dyn[_TY], dyn[_TTH], dyn[_VC], dyn[_WC] = tx, ty, tth, vc, wc
            return k + 1, status
    dyn[_TX], dyn[_TY], dyn[_TTH], dyn[_VC], dyn[_WC] = tx, ty, tth, vc, wc
    return k1, 0


class _SeedDraws:
    """One seed's streams of :class:`~pipeline.sim.epuck_config.SeedStreams`, drawn in the same
    order: the motion stream (child 0: 3 initial normals, then 2 wheel normals per step), the
    sensing stream (child 1: M + 3 uniforms per step), the robot stream (child 2: 3 ratio normals,
    for a population) and the entry stream (child 3: blocks of ``ENTRY_BLOCK × M`` normals, the
    first two drawn here). Without misses and false detections (``sensing`` False) the uniforms
    are never read, and the sensing stream is not drawn at all."""

    def __init__(
        self, seed: np.random.SeedSequence, n_markings: int, population: bool, sensing: bool
    ) -> None:
        self.motion = np.random.default_rng(substream(seed, 0))
        self.sensing = np.random.default_rng(substream(seed, 1)) if sensing else None
        self.initial = self.motion.standard_normal(3)
        self.ratio_normals = (
            np.random.default_rng(substream(seed, 2)).standard_normal(3)
            if population
            else np.zeros(3)
        )
        self.entry = np.random.default_rng(substream(seed, 3))
        self.m = n_markings
        self.first_entries = self.entry_block()
        self.next_entries = self.entry_block()

    def steps(self, normals: NDArray[np.float64], uniforms: NDArray[np.float64]) -> None:
        """Fill ``normals`` (n, 2) and ``uniforms`` (n, M + 3) with the next n steps' draws."""
        self.motion.standard_normal(out=normals)
        if self.sensing is not None:
            self.sensing.random(out=uniforms)

    def entry_block(self) -> NDArray[np.float64]:
        """The next block of entry normals (ENTRY_BLOCK, M); the block size is read when drawn,
        as :class:`SeedStreams` reads it."""
        return self.entry.standard_normal((epuck_config.ENTRY_BLOCK, self.m))


def has_kernel(condition: str) -> bool:
    """Whether ``condition`` (a registry name) has a compiled kernel for the estimator the
    registry names (a condition registered anew with another class has none)."""
    kernel = KERNELS.get(condition)
    return kernel is not None and estimator(condition).batched is kernel.estimator


def _parameters(cfg: EpuckConfig) -> NDArray[np.float64]:
    """The scalars of the model, in the order of the ``_DT …`` indices."""
    prm = cfg.params
    return np.array(
        [
            cfg.dt,
            prm.axle_length,
            prm.max_wheel_speed,
            cfg.wheel_variance,
            cfg.cos_power,
            cfg.fade,
            cfg.width,
            cfg.debounce,
            cfg.miss_probability,
            cfg.false_rate,
            cfg.sensor_sigma,
            cfg.entry_reach(),
            cfg.gate,
            GRAZING_SIGMAS,
            ENTRY_CLIP,
            ENTRY_DEPTH_MAX,
        ],
        dtype=np.float64,
    )


def _rows(values: list[NDArray[np.float64]], n: int) -> NDArray[np.float64]:
    """Per-seed vectors as rows of an (S, n) array (also for no seeds)."""
    return np.array(values, dtype=np.float64).reshape(-1, n)


def _flags(labelled: bool, updates: bool, code: int, record: bool) -> NDArray[np.int64]:
    """The flag array of :func:`_advance`."""
    out = np.zeros(4, dtype=np.int64)
    out[_LABELLED], out[_UPDATES], out[_CODE], out[_RECORD] = labelled, updates, code, record
    return out


def _f64(a: Any) -> NDArray[np.float64]:
    """A writable C-contiguous copy (one compiled signature whatever the input's flags)."""
    return np.array(a, dtype=np.float64, order="C")


def _i64(a: Any) -> NDArray[np.int64]:
    """A writable C-contiguous copy, of integers."""
    return np.array(a, dtype=np.int64, order="C")


def run_epuck_compiled(
    cfg: EpuckConfig,
    seeds: list[np.random.SeedSequence],
    condition: str,
    record: tuple[int, ...] = (),
) -> EpuckRun:
    """Run the estimator called ``condition`` on every seed, compiled; the same result as
    :func:`~pipeline.sim.epuck_engine.run_epuck` (to rounding: the tests hold it to 1e-9).

    Parameters
    ----------
    cfg
        The world, robot, noise, sensor, estimator model and schedule.
    seeds
        One seed sequence per trial (its own random streams, as :class:`SeedStreams` draws them).
    condition
        An estimator with a compiled kernel (:func:`has_kernel`).
    record
        Positions in ``seeds`` whose whole trajectories and events are kept.

    Raises
    ------
    ValueError
        For an unknown condition or one without a compiled kernel.
    """
    entry = estimator(condition)
    if not has_kernel(condition):
        raise ValueError(
            f"condition {condition!r} has no compiled kernel (compiled: {', '.join(KERNELS)}); "
            "run it on the numpy engine"
        )
    kernel: EstimatorKernel = KERNELS[condition]
    S, N, M = len(seeds), cfg.n_steps, cfg.n_markings
    dt = cfg.dt
    offsets = _f64(cfg.params.sensor_offsets())
    model = cfg.estimator_model()
    marks = cfg.markings
    par = _parameters(cfg)
    static = (
        _f64(cfg.landmarks),
        _f64(cfg.gain),
        _i64(cfg.mode_of_step[:N]),
        _f64(cfg.desired[: N + 1]),
        _f64(marks.lines),
        _i64(marks.kind),
        _f64(marks.start),
        _f64(marks.direction),
        _f64(marks.length),
        offsets,
        _f64(model_array(model)),
    )
    names = entry.batched.state_names
    n = len(names)
    stride = max(1, round(STATE_PERIOD / dt))
    state_steps = np.unique(np.append(np.arange(0, N + 1, stride), N)).astype(np.int64)
    slot = np.full(N + 1, -1, dtype=np.int64)
    slot[state_steps] = np.arange(state_steps.size)
    pos_err = np.empty((S, N + 1))
    head_err = np.empty((S, N + 1))
    track_err = np.empty((S, N + 1))
    nees = np.empty((S, N + 1))
    state = np.empty((S, state_steps.size, n))
    state_var = np.empty((S, state_steps.size, n))
    counts = np.zeros((S, 6), dtype=np.int64)
    chunk = min(CHUNK_STEPS, max(N, 1))
    normals = np.empty((chunk, 2))
    uniforms = np.empty((chunk, M + 3))
    ev_i = np.empty((EVENT_LOG + M + 1, 7), dtype=np.int64)
    ev_f = np.empty(EVENT_LOG + M + 1)
    ev_n = np.zeros(1, dtype=np.int64)
    no_rec = np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 6))
    ns = offsets.shape[0]
    scratch = (
        np.empty((3, ns)),
        np.empty((3, M + 1), dtype=np.int64),
        np.zeros(M, dtype=np.bool_),
        np.zeros(n),
        np.empty((3, n, n)),
    )
    logs: list[tuple[int, NDArray[np.int64], NDArray[np.float64]]] = []
    recorded: dict[int, dict[str, Any]] = {}
    wanted = set(record)
    # every seed's streams, their first draws and initial state at once (as run_epuck does)
    sensing = cfg.miss_probability > 0.0 or cfg.false_rate > 0.0
    draws = [_SeedDraws(seed, M, cfg.population, sensing) for seed in seeds]
    ratios = np.stack(cfg.robot_ratios(_rows([d.ratio_normals for d in draws], 3)), axis=1)
    est0, p0 = initial_estimate(cfg, _rows([d.initial for d in draws], 3))
    s0, P0 = kernel.initial(model, est0, p0)
    first = np.array([d.first_entries for d in draws]).reshape(S, epuck_config.ENTRY_BLOCK, M)
    thr0 = cfg.entry_thresholds(first[:, 0]).reshape(S, M)
    for si, d in enumerate(draws):
        x, P = _f64(s0[si]), _f64(P0)  # advanced in place
        motion = np.zeros(2)
        dyn = np.array([*map(float, cfg.x0), cfg.v0, cfg.w0])
        ebuf, enew, thr = _f64(first[si]), _f64(d.next_entries), _f64(thr0[si])
        enext = np.ones(M, dtype=np.int64)
        prev_on = np.zeros(M, dtype=np.bool_)
        last_det = np.full(M, -np.inf)
        rec = si in wanted
        rec_arrays = (
            (np.empty((N + 1, 3)), np.empty((N + 1, 3)), np.empty((N + 1, 6))) if rec else no_rec
        )
        flags = _flags(cfg.labelled, entry.batched.uses_detections, kernel.code, rec)
        out = (pos_err[si], head_err[si], track_err[si], nees[si], state[si], state_var[si])
        k, end, c0 = 0, 0, 0
        while True:
            if k == end and k < N:  # the next chunk of the seed's step draws
                c0, end = k, min(k + chunk, N)
                d.steps(normals[: end - k], uniforms[: end - k])
            k, why = _advance(
                k,
                end,
                par,
                flags,
                *static,
                ratios[si],
                normals,
                uniforms,
                c0,
                x,
                P,
                motion,
                dyn,
                prev_on,
                thr,
                last_det,
                ebuf,
                enext,
                enew,
                counts[si],
                ev_i,
                ev_f,
                ev_n,
                slot,
                *out,
                *rec_arrays,
                *scratch,
            )
            if why & _REFILL:  # the loop used the block drawn ahead: draw the next one
                enew[:] = d.entry_block()
            if ev_n[0] and (why & _LOG_FULL or k >= N):
                logs.append((si, ev_i[: ev_n[0]].copy(), ev_f[: ev_n[0]].copy()))
                ev_n[0] = 0
            if k >= N:
                break
        if rec:
            recorded[si] = dict(zip(("truth", "estimate", "covariance"), rec_arrays, strict=True))
    nis_seed, nis_step, nis = _nis(logs, M)
    events = _events(logs, wanted, dt)
    run = EpuckRun(
        condition,
        np.arange(N + 1, dtype=np.float64) * dt,
        pos_err,
        head_err,
        track_err,
        counts[:, _DETECTED].copy(),
        counts[:, _MISSED].copy(),
        counts[:, _FALSE].copy(),
        counts[:, _MISASSOCIATED].copy(),
        counts[:, _REJECTED].copy(),
        grazing=counts[:, _GRAZED].copy(),
        replans=np.zeros(S, dtype=np.int64),
        ratios=ratios,
        nees=nees,
        nis=nis,
        nis_seed=nis_seed,
        nis_step=nis_step,
        state_names=names,
        state_steps=state_steps,
        state=state,
        state_variance=state_var,
    )
    for i, data in recorded.items():
        run.recorded[i] = {**data, "events": events.get(i, [])}
    return run


def _nis(
    logs: list[tuple[int, NDArray[np.int64], NDArray[np.float64]]], M: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """``(nis_seed, nis_step, nis)`` of every update, in the numpy engine's order: by step, then
    by event (detections by marking, then false detections by marking), then by seed."""
    if not logs:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
    seed = np.concatenate([np.full(len(f), s, dtype=np.int64) for s, _, f in logs])
    ints = np.concatenate([i for _, i, _ in logs])
    vals = np.concatenate([f for _, _, f in logs])
    up = ints[:, _EV_UPDATED] == 1
    seed, ints, vals = seed[up], ints[up], vals[up]
    key = ints[:, _EV_MARK] + M * ints[:, _EV_FALSE]
    order = np.lexsort((seed, key, ints[:, _EV_STEP]))
    return seed[order], ints[order, _EV_STEP].copy(), vals[order]


def _events(
    logs: list[tuple[int, NDArray[np.int64], NDArray[np.float64]]], wanted: set[int], dt: float
) -> dict[int, list[dict[str, Any]]]:
    """The detection logs of the recorded seeds (``EpuckRun.recorded[i]["events"]``)."""
    out: dict[int, list[dict[str, Any]]] = {}
    for s, ints, vals in logs:
        if s not in wanted:
            continue
        rows = out.setdefault(s, [])
        for row, nis in zip(ints, vals, strict=True):
            ev: dict[str, Any] = {
                "time": int(row[_EV_STEP]) * dt,
                "marking": int(row[_EV_MARK]),
                "false": bool(row[_EV_FALSE]),
                "sensor": int(row[_EV_SENSOR]),
            }
            if row[_EV_UPDATED]:
                ev.update(used=int(row[_EV_USED]), grazing=bool(row[_EV_GRAZING]), nis=float(nis))
            rows.append(ev)
    return out
