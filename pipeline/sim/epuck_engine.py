"""The e-puck experiment of sec. V, advanced for many seeds at once (batched numpy), with any
registered estimator (:mod:`pipeline.estimation.registry`).

Per control step (period dt), for every seed:

1. the controller chases the scheduled landmark *of its map* from its *estimate*: the chase
   law of eq. (17) gives accelerations, integrated into commanded body speeds (v, ω), turned into
   wheel speeds and saturated (:func:`pipeline.robots.wheel_speeds`);
2. odometry reports the commanded wheel travel (the step counter counts commanded steps); the
   true motion adds to each wheel's travel a random error whose variance is proportional to the
   distance travelled (so its statistics do not depend on dt) and applies the systematic
   wheel-radius and axle ratios, invisible to odometry — the ratios of the one cited robot, or
   of each seed's own robot drawn from a population;
3. the estimator predicts from every seed's odometry
   (:meth:`~pipeline.estimation.batched.BatchEstimator.predict`);
4. the three ground sensors sample the floor at the true pose; a marking is detected when a
   sensor's footprint enters it, at an entry point spread about the edge by the sensor's σ and
   drawn afresh for each entry (:meth:`~pipeline.sim.epuck_config.EpuckConfig.entry_thresholds`;
   debounced per marking; a detection may be missed; false detections arrive at a given rate);
5. an estimator that uses detections is updated, for the seeds that detected, by the
   measurement that the detecting sensor is on the edge of the marking through which it entered
   (eqs. 5-7 at the sensor, :func:`edge_measurement`): the side it came from, known from the
   direction of its estimated motion across the line. Anonymous markings are associated to the
   marking with the smallest Mahalanobis distance, gated by χ² (:func:`associate`).

Besides the errors, the run keeps every seed's NEES of the pose at every step
(:func:`pipeline.estimation.batched.pose_nees`), the NIS of every update, and the estimator's
full state sampled about once a second (the self-calibrating filter's ratios).

The random numbers of each seed come from its own generator (:class:`SeedStreams`), so results
do not depend on how seeds are batched. :mod:`pipeline.sim.epuck_filterpy` runs the same model
one seed at a time on each estimator's single-run reference; the tests check that both agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..estimation.batched import nees_of
from ..estimation.pose_filters import wheel_noise_covariance
from ..estimation.registry import estimator
from ..robots import wheel_speeds
from .epuck_config import EpuckConfig, SeedStreams
from .epuck_replanning import Replanner

#: The estimator's full state is sampled every this many seconds (at least every step), and at
#: the last step.
STATE_PERIOD = 1.0
TWO_PI = 2.0 * np.pi


def _empty_int() -> NDArray[np.int64]:
    return np.zeros(0, dtype=np.int64)


def _empty_float() -> NDArray[np.float64]:
    return np.zeros(0)


@dataclass
class EpuckRun:
    """One condition over a batch of seeds.

    Arrays are (seeds, n_steps + 1) over the step boundaries ``t``; counts are (seeds,).
    ``grazing`` counts the updates whose side of the marking was ambiguous (see
    :func:`edge_measurement`); ``ratios`` (seeds, 3) are each seed's true wheel and axle ratios
    ``(k_l, k_r, k_b)``; ``replans`` (seeds,) counts the re-plans of the ``replanning``
    condition. ``nees`` is the pose's normalized estimation error squared at every
    step (χ², 3 dof, for a consistent filter); ``nis``, ``nis_seed``, ``nis_step`` the
    normalized innovation squared of every update with its seed (position in the batch) and
    step. ``state`` and ``state_variance`` (seeds, samples, n) are the estimator's full state
    and the diagonal of its covariance at steps ``state_steps``, entries named by
    ``state_names``. ``recorded`` maps a seed's position in the batch to its full truth and
    estimate (n + 1, 3), its pose covariance (n + 1, 6: entries 00, 01, 02, 11, 12, 22) and its
    detection log.
    """

    condition: str
    t: NDArray[np.float64]
    position_error: NDArray[np.float64]
    heading_error: NDArray[np.float64]
    tracking_error: NDArray[np.float64]
    detected: NDArray[np.int64]
    missed: NDArray[np.int64]
    false_detections: NDArray[np.int64]
    misassociated: NDArray[np.int64]
    rejected: NDArray[np.int64]
    recorded: dict[int, dict[str, Any]] = field(default_factory=dict)
    grazing: NDArray[np.int64] = field(default_factory=_empty_int)
    replans: NDArray[np.int64] = field(default_factory=_empty_int)
    ratios: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    nees: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    nis: NDArray[np.float64] = field(default_factory=_empty_float)
    nis_seed: NDArray[np.int64] = field(default_factory=_empty_int)
    nis_step: NDArray[np.int64] = field(default_factory=_empty_int)
    state_names: tuple[str, ...] = ()
    state_steps: NDArray[np.int64] = field(default_factory=_empty_int)
    state: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 0)))
    state_variance: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 0)))

    @property
    def seeds(self) -> int:
        """Number of seeds."""
        return int(self.position_error.shape[0])

    @property
    def updates(self) -> NDArray[np.int64]:
        """Number of updates of each seed (seeds,)."""
        return np.bincount(self.nis_seed, minlength=self.seeds).astype(np.int64)


def concat_runs(runs: list[EpuckRun]) -> EpuckRun:
    """Runs of one condition over consecutive batches of seeds, joined along the seeds (the
    batch positions of ``nis_seed`` and ``recorded`` are shifted to the joined batch)."""
    first = runs[0]
    if len(runs) == 1:
        return first
    offsets = np.cumsum([0] + [r.seeds for r in runs[:-1]])
    recorded = {
        int(o) + i: d for r, o in zip(runs, offsets, strict=True) for i, d in r.recorded.items()
    }

    def cat(name: str) -> Any:
        return np.concatenate([getattr(r, name) for r in runs])

    return EpuckRun(
        first.condition,
        first.t,
        cat("position_error"),
        cat("heading_error"),
        cat("tracking_error"),
        cat("detected"),
        cat("missed"),
        cat("false_detections"),
        cat("misassociated"),
        cat("rejected"),
        recorded=recorded,
        grazing=cat("grazing"),
        replans=cat("replans"),
        ratios=cat("ratios"),
        nees=cat("nees"),
        nis=cat("nis"),
        nis_seed=np.concatenate([r.nis_seed + o for r, o in zip(runs, offsets, strict=True)]),
        nis_step=cat("nis_step"),
        state_names=first.state_names,
        state_steps=first.state_steps,
        state=cat("state"),
        state_variance=cat("state_variance"),
    )


def chase_accelerations(
    cfg: EpuckConfig,
    landmark: NDArray[np.float64],
    est: NDArray[np.float64],
    vc: NDArray[np.float64],
    wc: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``u = −K z(x̂)`` (eq. 17) for estimates (S, 3) and commanded speeds (S,).

    Same features as :func:`pipeline.control.chase.chase_values`, with cos φ and sin φ taken
    from the relative position directly (one arctan per seed).
    """
    rx = landmark[0] - est[:, 0]
    ry = landmark[1] - est[:, 1]
    c, s = np.cos(est[:, 2]), np.sin(est[:, 2])
    along = rx * c + ry * s  # d cos φ
    across = ry * c - rx * s  # d sin φ
    d2 = rx * rx + ry * ry
    d = np.sqrt(d2)
    phi = np.arctan2(across, along)
    k = cfg.cos_power
    if k == 0.0:
        z0 = d
    elif k == 2.0:  # d cos²φ = (d cos φ)² / d
        z0 = np.divide(along * along, d, out=np.zeros_like(d), where=d > 0)
    else:
        cos_phi = np.divide(along, d, out=np.ones_like(d), where=d > 0)
        z0 = d * np.abs(cos_phi) ** k
    z2 = d2 / (d2 + cfg.fade * cfg.fade) * phi
    K = cfg.gain
    u0 = -(K[0, 0] * z0 + K[0, 1] * vc + K[0, 2] * z2 + K[0, 3] * wc)
    u1 = -(K[1, 0] * z0 + K[1, 1] * vc + K[1, 2] * z2 + K[1, 3] * wc)
    return u0, u1


def command_step(
    cfg: EpuckConfig,
    landmark: NDArray[np.float64],
    est: NDArray[np.float64],
    vc: NDArray[np.float64],
    wc: NDArray[np.float64],
) -> tuple[NDArray[np.float64], ...]:
    """One control period of the controller and odometry, shared by both engines.

    The chase law (eq. 17) on the estimate gives accelerations, integrated into commanded body
    speeds, turned into saturated wheel speeds; returns the realized commanded speeds
    ``(vc, wc)``, the commanded wheel travels ``(dl, dr)`` (m) and the odometry increments
    ``(ds, dth)`` with the nominal axle.
    """
    prm = cfg.params
    L, dt = prm.axle_length, cfg.dt
    u0, u1 = chase_accelerations(cfg, landmark, est, vc, wc)
    vl, vr = wheel_speeds(vc + u0 * dt, wc + u1 * dt, L, prm.max_wheel_speed)
    dl, dr = vl * dt, vr * dt
    return 0.5 * (vl + vr), (vr - vl) / L, dl, dr, 0.5 * (dl + dr), (dr - dl) / L


def true_travel(
    cfg: EpuckConfig,
    dl: NDArray[np.float64],
    dr: NDArray[np.float64],
    normal: NDArray[np.float64],
    ratios: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The true distance and turn ``(Δs, Δθ)`` (m, rad) for commanded wheel travels (m, (S,)).

    Each wheel's travel gets a random error of variance ``q·|d|`` (``q = cfg.wheel_variance``,
    m² per metre travelled; ``normal`` (S, 2) the step's standard normals) and the seed's
    systematic ratios ``(k_l, k_r, k_b)``, unseen by odometry::

        d_l' = k_l (d_l + √(q |d_l|) ε_l),   d_r' = k_r (d_r + √(q |d_r|) ε_r),
        Δs = (d_l' + d_r') / 2,               Δθ = (d_r' − d_l') / (k_b L).

    Summed over the steps of a path, the random part has variance ``q`` times the distance
    travelled, whatever the step length: halving dt leaves it unchanged.
    """
    q = cfg.wheel_variance
    kl, kr, kb = ratios
    dl_t = (dl + np.sqrt(q * np.abs(dl)) * normal[:, 0]) * kl
    dr_t = (dr + np.sqrt(q * np.abs(dr)) * normal[:, 1]) * kr
    return 0.5 * (dl_t + dr_t), (dr_t - dl_t) / (cfg.params.axle_length * kb)


def odometry_noise(
    cfg: EpuckConfig, dl: NDArray[np.float64], dr: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The pose filters' covariance (S, 2, 2) of (Δs, Δθ) for wheel travels ``dl``, ``dr`` (m).

    The filter's wheel model is the world's, with its own ``q_f = cfg.filter_wheel_variance``
    (m² per metre): independent wheel errors of variance ``q_l = q_f |d_l|``,
    ``q_r = q_f |d_r|``, so ``Var Δs = (q_l + q_r)/4``, ``Var Δθ = (q_l + q_r)/L²`` and
    ``Cov(Δs, Δθ) = (q_r − q_l)/(2L)``
    (:func:`pipeline.estimation.pose_filters.wheel_noise_covariance`).
    """
    return wheel_noise_covariance(dl, dr, cfg.params.axle_length, cfg.filter_wheel_variance)


def sensor_positions(
    pose: NDArray[np.float64], offsets: NDArray[np.float64]
) -> NDArray[np.float64]:
    """World positions (S, n_sensors, 2) of sensors at robot-frame ``offsets`` (n, 2)."""
    c, s = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]
    f, lat = offsets[:, 0][None, :], offsets[:, 1][None, :]
    return np.stack([pose[:, 0:1] + f * c - lat * s, pose[:, 1:2] + f * s + lat * c], axis=-1)


#: A crossing is *grazing* when the filter cannot tell at this many standard deviations of its
#: heading which side the detecting sensor came from (see :func:`edge_measurement`).
GRAZING_SIGMAS = 2.0


def edge_measurement(
    est: NDArray[np.float64],
    theta_var: NDArray[np.float64],
    line: NDArray[np.float64],
    offset: NDArray[np.float64],
    width: float,
    ds: NDArray[np.float64],
    dth: NDArray[np.float64],
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.bool_],
]:
    """``(z, h(x̂), H, ΔR, grazing)`` for seeds (S,): a sensor entered the marking ``line``.

    Parameters
    ----------
    est
        Estimates (S, 3) after the step's odometry prediction (m, m, rad; world frame).
    theta_var
        The estimate's heading variance P_θθ (rad², (S,)).
    line
        The marking's centre line ``a x + b y + c = 0`` with ``a² + b² = 1`` (S, 3).
    offset
        The detecting sensor in the robot frame, (forward f, left l) (m, (S, 2)).
    width
        Marking width w (m).
    ds, dth
        The step's odometry increments Δs (m) and Δθ (rad), (S,).

    Returns
    -------
    z, h, H
        The measurement (m), ``h(x̂) = a s_x + b s_y + c`` at the estimated sensor position
        ``s = (x, y) + R(θ)(f, l)`` and its Jacobian (S, 3).
    ΔR
        Variance (m²) to add to the sensor's own: the step sampling's ``(n·δ)²/12``, plus
        ``w²/4`` for grazing crossings.
    grazing
        Whether the side of entry was ambiguous.

    Notes
    -----
    The sensor enters the marking through the edge on the side it comes from, so the side is
    taken from its estimated motion across the line, not from where the estimate puts it (an
    estimate more than w/2 past the marking would otherwise be pulled to the wrong edge). Over
    the step the sensor moved, by the estimate, ``δ = Δs (cos θ_m, sin θ_m) + R(θ)o − R(θ − Δθ)o``
    (θ the heading after the step, θ_m = θ − Δθ/2, o = (f, l): the rotation about the axle
    moves a sensor 30 mm ahead of it). With the unit normal n = (a, b): ``n·δ > 0`` means it came
    from h < 0 and entered through the edge at ``h = −w/2``; ``n·δ < 0`` through ``h = +w/2``.

    The floor is sampled once per control step, so the detection fires at the first step that
    finds the sensor inside: it crossed the edge during that step and is now between 0 and
    ``|n·δ|`` past it, uniformly to first order. The measurement is that distribution's mean,
    ``z = ∓w/2 + n·δ/2``, with its variance ``(n·δ)²/12`` added to the sensor's spread (the
    edge alone, ``z = ∓w/2``, is half a step off on average: at fig6's pace 0.8 mm, against a
    sampling σ of 0.5 mm, enough to make the filter overconfident).

    Only the heading enters δ, and ``∂(n·δ)/∂θ = t·δ`` with t = (−b, a), so a heading error of
    σ_θ = √P_θθ shifts ``n·δ`` by about ``σ_θ |t·δ|``. When ``|n·δ| ≤ k σ_θ |t·δ|``
    (k = :data:`GRAZING_SIGMAS`; also when the sensor did not move) the crossing is grazing and
    the side unknown: the sensor is then on either edge, ±w/2 with about equal chances, a
    distribution of mean 0 and variance w²/4. The update then measures ``z = 0`` with
    ``R + w²/4``: the Gaussian of the same two moments (the Kalman update is the best linear one
    for it), so a grazing crossing still says that the sensor is on the marking.
    """
    th = est[:, 2]
    c, s = np.cos(th), np.sin(th)
    f, lat = offset[:, 0], offset[:, 1]
    sx = est[:, 0] + f * c - lat * s
    sy = est[:, 1] + f * s + lat * c
    a, b, cc = line[:, 0], line[:, 1], line[:, 2]
    h = a * sx + b * sy + cc
    H = np.stack([a, b, a * (-f * s - lat * c) + b * (f * c - lat * s)], axis=-1)
    thb = th - dth
    cb, sb = np.cos(thb), np.sin(thb)
    cm, sm = np.cos(th - 0.5 * dth), np.sin(th - 0.5 * dth)
    dx = ds * cm + f * (c - cb) - lat * (s - sb)
    dy = ds * sm + f * (s - sb) + lat * (c - cb)
    across = a * dx + b * dy
    along = a * dy - b * dx
    grazing = np.abs(across) <= GRAZING_SIGMAS * np.sqrt(theta_var) * np.abs(along)
    half = 0.5 * width
    z = np.where(grazing, 0.0, np.where(across > 0.0, -half, half) + 0.5 * across)
    extra = across * across / 12.0 + np.where(grazing, half * half, 0.0)
    return z, h, H, extra, grazing


def initial_estimate(
    cfg: EpuckConfig, initial: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The initial pose estimates (S, 3) from the seeds' initial normals (S, 3), and the pose
    covariance every estimator starts from (3, 3): the placement error's (at least 0.1 mm and
    1 mrad, so that an exact start still gives an invertible covariance)."""
    sig = np.array([cfg.init_position_sigma, cfg.init_position_sigma, cfg.init_heading_sigma])
    est = np.tile(cfg.x0, (initial.shape[0], 1)) + initial * sig
    p0 = np.diag(
        [max(cfg.init_position_sigma, 1e-4) ** 2] * 2 + [max(cfg.init_heading_sigma, 1e-3) ** 2]
    )
    return est, p0


def replanner(cfg: EpuckConfig, seeds: int) -> Replanner:
    """The re-planning controller of ``seeds`` seeds (the ``replanning`` condition)."""
    if cfg.replan is None:
        raise ValueError("the replanning condition needs the offline schedule (cfg.replan)")
    return Replanner(
        cfg.replan,
        cfg.landmarks,
        cfg.gain,
        cfg.cos_power,
        cfg.fade,
        seeds,
        cfg.dt,
        cfg.n_steps,
        cfg.params.axle_length,
    )


def run_epuck(
    cfg: EpuckConfig,
    seeds: list[np.random.SeedSequence],
    condition: str,
    record: tuple[int, ...] = (),
) -> EpuckRun:
    """Run the estimator called ``condition`` (a registry name) for every seed at once.

    Parameters
    ----------
    cfg
        The world, robot, noise, sensor, estimator model and schedule.
    seeds
        One seed sequence per trial (its own random streams, :class:`SeedStreams`).
    condition
        The estimator (:data:`pipeline.estimation.registry.ESTIMATORS`).
    record
        Positions in ``seeds`` whose whole trajectories are kept (``EpuckRun.recorded``).

    Raises
    ------
    ValueError
        For an unknown condition.
    """
    entry = estimator(condition)
    S, N, M = len(seeds), cfg.n_steps, cfg.n_markings
    prm = cfg.params
    dt = cfg.dt
    offsets = prm.sensor_offsets()
    streams = SeedStreams(seeds, M, population=cfg.population)
    ratios = cfg.robot_ratios(streams.ratio_normals)
    est0, p0 = initial_estimate(cfg, streams.initial)
    filt = entry.batched(cfg.estimator_model(), est0, p0)
    updates = filt.uses_detections
    planner = replanner(cfg, S) if entry.batched.replans else None
    # the true pose as three contiguous arrays (the hot path reads and writes them every step)
    tx, ty, tth = (np.full(S, float(v)) for v in cfg.x0)
    vc = np.full(S, cfg.v0)
    wc = np.full(S, cfg.w0)
    prev_on = np.zeros((S, M), dtype=bool)  # a pass over the marking is under way
    first = streams.entry_normals(np.ones((S, M), dtype=bool)).reshape(S, M)
    thr = cfg.entry_thresholds(first)  # (S, M): each marking's entry depth, per seed
    reach = cfg.entry_reach()  # |h| beyond which no sensor sees a marking
    detected_sm = np.zeros((S, M), dtype=np.int64)  # per seed and marking, summed at the end
    missed_sm = np.zeros((S, M), dtype=np.int64)
    last_det = np.full((S, M), -np.inf)
    t = np.arange(N + 1, dtype=np.float64) * dt
    # errors over time, time-major while running (rows written a block at a time)
    pos_err = np.empty((N + 1, S))
    head_err = np.empty((N + 1, S))
    track_err = np.empty((N + 1, S))
    nees = np.empty((N + 1, S))
    counts = {
        k: np.zeros(S, dtype=np.int64)
        for k in ("detected", "missed", "false", "misassociated", "rejected", "grazing")
    }
    nis_parts: list[tuple[NDArray[np.intp], int, NDArray[np.float64]]] = []
    stride = max(1, round(STATE_PERIOD / dt))
    state_steps = np.unique(np.append(np.arange(0, N + 1, stride), N)).astype(np.int64)
    slot = {int(k): i for i, k in enumerate(state_steps)}  # step → sample (the last included)
    n_state = len(entry.batched.state_names)
    state = np.empty((S, state_steps.size, n_state))
    state_var = np.empty((S, state_steps.size, n_state))
    rec_truth = {i: np.empty((N + 1, 3)) for i in record}
    rec_est = {i: np.empty((N + 1, 3)) for i in record}
    rec_cov = {i: np.empty((N + 1, 6)) for i in record}
    rec_events: dict[int, list[dict[str, Any]]] = {i: [] for i in record}
    marks = cfg.markings
    off_f, off_l = offsets[:, 0][None, :], offsets[:, 1][None, :]
    la, lb, lc = (marks.lines[:, i][:, None, None] for i in range(3))
    has_extent = bool(np.any(marks.kind != 0))
    ex0, ey0 = marks.start[:, 0][:, None, None], marks.start[:, 1][:, None, None]
    edx, edy = marks.direction[:, 0][:, None, None], marks.direction[:, 1][:, None, None]
    elen = marks.length[:, None, None]

    block = 128
    buf_truth = np.empty((3, block, S))  # component, step, seed
    buf_est = np.empty((3, block, S))
    buf_cov = np.empty((6, block, S))
    buf_k: list[int] = []

    def flush() -> None:
        if not buf_k:
            return
        n = len(buf_k)
        ks = slice(buf_k[0], buf_k[0] + n)  # consecutive steps
        ex = buf_est[0, :n] - buf_truth[0, :n]  # (n, S)
        ey = buf_est[1, :n] - buf_truth[1, :n]
        et = buf_est[2, :n] - buf_truth[2, :n]
        et -= TWO_PI * np.rint(et / TWO_PI)  # wrapped to [−π, π]
        pos_err[ks] = np.sqrt(ex * ex + ey * ey)
        head_err[ks] = np.abs(et)
        nees[ks] = nees_of(ex, ey, et, buf_cov[:, :n])
        dx = buf_truth[0, :n] - cfg.desired[ks, 0][:, None]
        dy = buf_truth[1, :n] - cfg.desired[ks, 1][:, None]
        track_err[ks] = np.sqrt(dx * dx + dy * dy)
        for i in record:
            rec_truth[i][ks] = buf_truth[:, :n, i].T
            rec_est[i][ks] = buf_est[:, :n, i].T
            rec_cov[i][ks] = buf_cov[:, :n, i].T
        buf_k.clear()

    def log(k: int) -> None:
        j = len(buf_k)
        buf_truth[0, j], buf_truth[1, j], buf_truth[2, j] = tx, ty, tth
        buf_est[:, j] = filt.pose.T
        buf_cov[:, j] = filt.packed_pose_covariance()
        buf_k.append(k)
        if k in slot:
            state[:, slot[k]] = filt.state
            state_var[:, slot[k]] = filt.state_variance
        if len(buf_k) == block:
            flush()

    log(0)
    for k in range(N):
        goal = (
            cfg.landmarks[cfg.mode_of_step[k]]
            if planner is None
            else cfg.landmarks[planner.table[:, k]].T  # each seed's own plan
        )
        vc, wc, dl, dr, _, _ = command_step(cfg, goal, filt.pose, vc, wc)
        updated: list[NDArray[np.intp]] = []
        normal, uni = streams.step(k)
        ds_t, dth_t = true_travel(cfg, dl, dr, normal, ratios)
        th_t = tth + 0.5 * dth_t
        tx = tx + ds_t * np.cos(th_t)
        ty = ty + ds_t * np.sin(th_t)
        tth = tth + dth_t
        filt.predict(dl, dr)
        t_now = (k + 1) * dt
        ct, st = np.cos(tth)[:, None], np.sin(tth)[:, None]
        sx = tx[:, None] + off_f * ct - off_l * st  # (S, n_sensors)
        sy = ty[:, None] + off_f * st + off_l * ct
        events: list[tuple[NDArray[np.bool_], int, NDArray[np.int64], bool]] = []
        # all markings at once: (M, S, n_sensors)
        ah = np.abs(la * sx[None] + lb * sy[None] + lc)  # each sensor's distance to each line
        if has_extent:  # off a segment's or ray's extent is off the marking
            along = (sx[None] - ex0) * edx + (sy[None] - ey0) * edy
            ah = np.where((along >= 0.0) & (along <= elen), ah, np.inf)
        closest = ah[:, :, 0]  # (M, S): the sensor nearest each line (elementwise: fast)
        for i in range(1, ah.shape[2]):
            closest = np.minimum(closest, ah[:, :, i])
        closest = closest.T  # (S, M)
        on = closest <= thr  # a sensor past this entry's detection depth
        fire = on & ~prev_on & (last_det <= t_now - cfg.debounce)
        passing = (prev_on | on) & (closest <= reach)  # a pass lasts until every sensor is off
        left = prev_on & ~passing
        if left.any():  # the next entry into these markings gets a new entry point
            thr[left] = cfg.entry_thresholds(streams.entry_normals(left))
        prev_on = passing
        np.putmask(last_det, fire, t_now)
        if cfg.miss_probability > 0.0:
            reported = fire & (uni[:, :M] >= cfg.miss_probability)
            missed_sm += fire & ~reported
        else:
            reported = fire
        detected_sm += reported
        if reported.any():
            for jj in np.flatnonzero(reported.any(axis=0)):
                first_on = np.argmax(ah[jj] <= thr[:, jj, None], axis=1)  # the detecting sensor
                events.append((reported[:, jj], int(jj), first_on, False))
        if cfg.false_rate > 0.0:
            fd = uni[:, M] < cfg.false_rate * dt
            if fd.any():
                counts["false"] += fd
                jf = np.minimum((uni[:, M + 1] * M).astype(np.int64), M - 1)
                sf = np.minimum((uni[:, M + 2] * len(offsets)).astype(np.int64), len(offsets) - 1)
                for jm in range(M):
                    sel = fd & (jf == jm)
                    if sel.any():
                        events.append((sel, jm, sf, True))
        for mask, j, sensor_idx, is_false in events:
            idx = np.flatnonzero(mask)
            for i in record:
                if mask[i]:
                    rec_events[i].append(
                        {
                            "time": t_now,
                            "marking": j,
                            "false": is_false,
                            "sensor": int(sensor_idx[i]),
                        }
                    )
            if not updates:
                continue
            est = filt.pose
            off = offsets[sensor_idx[idx]]
            R = np.full(idx.size, cfg.sensor_sigma**2)
            mds, mdth = filt.motion(idx)
            if cfg.labelled:
                used = np.full(idx.size, j)
                ok = np.ones(idx.size, dtype=bool)
            else:
                used, ok = associate(cfg, est[idx], filt.pose_covariance(idx), off, R, mds, mdth)
                if not is_false:
                    counts["misassociated"][idx] += ok & (used != j)
                counts["rejected"][idx] += ~ok
            if not ok.any():
                continue
            sel = idx[ok]
            z, h_e, H, extra, grazing = edge_measurement(
                est[sel],
                filt.pose_covariance(sel)[:, 2, 2],
                marks.lines[used[ok]],
                off[ok],
                cfg.width,
                mds[ok],
                mdth[ok],
            )
            counts["grazing"][sel] += grazing
            nu, var = filt.update(sel, z, h_e, H, R[ok] + extra)
            nis_parts.append((sel, k + 1, nu * nu / var))
            updated.append(sel)
            for i in record:
                if i in sel:
                    at = np.flatnonzero(sel == i)[0]
                    rec_events[i][-1].update(
                        used=int(used[ok][at]),
                        grazing=bool(grazing[at]),
                        nis=float(nu[at] ** 2 / var[at]),
                    )
        if planner is not None and updated:
            planner.after_updates(np.concatenate(updated), k, filt.state, vc, wc)
        log(k + 1)
    flush()
    counts["detected"] = detected_sm.sum(axis=1)
    counts["missed"] = missed_sm.sum(axis=1)
    if nis_parts:
        nis_seed = np.concatenate([p[0] for p in nis_parts]).astype(np.int64)
        nis_step = np.concatenate([np.full(p[0].size, p[1], dtype=np.int64) for p in nis_parts])
        nis = np.concatenate([p[2] for p in nis_parts])
    else:
        nis_seed, nis_step, nis = _empty_int(), _empty_int(), _empty_float()
    run = EpuckRun(
        condition,
        t,
        pos_err.T,
        head_err.T,
        track_err.T,
        counts["detected"],
        counts["missed"],
        counts["false"],
        counts["misassociated"],
        counts["rejected"],
        grazing=counts["grazing"],
        replans=planner.count if planner is not None else np.zeros(S, dtype=np.int64),
        ratios=np.stack(ratios, axis=1),
        nees=nees.T,
        nis=nis,
        nis_seed=nis_seed,
        nis_step=nis_step,
        state_names=entry.batched.state_names,
        state_steps=state_steps,
        state=state,
        state_variance=state_var,
    )
    for i in record:
        run.recorded[i] = {
            "truth": rec_truth[i],
            "estimate": rec_est[i],
            "covariance": rec_cov[i],
            "events": rec_events[i],
        }
    return run


def associate(
    cfg: EpuckConfig,
    est: NDArray[np.float64],
    P: NDArray[np.float64],
    offset: NDArray[np.float64],
    R: NDArray[np.float64],
    ds: NDArray[np.float64],
    dth: NDArray[np.float64],
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Most likely marking for anonymous detections: the smallest Mahalanobis distance of the
    edge innovation (each candidate's edge and noise from :func:`edge_measurement`), accepted
    when below the χ² gate. Returns (marking, accepted)."""
    n, M = est.shape[0], cfg.n_markings
    d2 = np.full((n, M), np.inf)
    for m in range(M):
        line = np.tile(cfg.markings.lines[m], (n, 1))
        z, h, H, extra, _ = edge_measurement(est, P[:, 2, 2], line, offset, cfg.width, ds, dth)
        S = np.einsum("ni,nij,nj->n", H, P, H) + R + extra
        d2[:, m] = (z - h) ** 2 / S
    best = np.argmin(d2, axis=1)
    return best.astype(np.int64), d2[np.arange(n), best] <= cfg.gate
