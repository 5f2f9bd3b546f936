"""The layout objective of a filter whose model is not the world's: the linearized covariance of
its *error* along the planned path, the filter's gains from its own covariance (a sensitivity,
or misspecified-filter, covariance analysis), without sampling.

The pose-only filter (``beam-updates``) books a robot's wheel and axle ratios, constants of the
robot, as a heading random walk; its covariance (:class:`~.objective.LayoutObjective`) is its
belief, not its error's. Its error ``e = x̂ − x`` about the nominal path obeys, to first order,

    e_{k+1} = F_k e_k − B_k δr − G_k w_k,      e⁺ = (I − K H) e + K v,

(eqs. (G.6)-(G.7) of docs/method/layout-design.md) with ``F_k`` the pose Jacobian of the
odometry (the same for filter and world about the nominal path), ``B_k`` the pose's Jacobian in
the ratios ``δr = (k_l, k_r, k_b) − 1``, ``w_k`` the world's random wheel error, ``v`` the
crossing's measurement error and ``K = P Hᵀ / (H P Hᵀ + R)`` the gain the filter computes from
*its* covariance ``P``. The world's linearized model is the self-calibrating filter's prediction
(its state holds the ratios, constant, with the prior the validation draws robots from, and the
cited random wheel error the world has), so the covariance ``C`` of ``z = (e, δr)`` is propagated
by that filter's own prediction (a sign of ``δr`` does not change ``C``'s pose block) and
updated in Joseph form with the pose-only filter's gain padded with zeros. The filter's ``P``
runs beside it and decides each crossing's gain and whether it is grazing, as in the filter.

The score is ``√(mean_t tr C_xy(t))`` (m; eq. (G.1) with ``C`` for ``P``): the expected RMS
position error of the filter over the run on robots from the prior, to first order, whatever
the filter believes. For a filter whose model is the world's the gain is optimal and ``C = P``.

Between crossings both covariances follow the affine maps (G.2) of their own filter, so the
closed form of :class:`~.objective.LayoutObjective` serves both; a layout costs its crossings.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..estimation.batched import POSE_NAMES
from ..estimation.registry import estimator
from ..sim.epuck.batched import initial_estimate
from ..sim.epuck.config import EpuckConfig
from ..sim.epuck.sensing import edge_measurement
from .crossings import Crossings
from .layouts import Layout
from .nominal import NominalPath
from .objective import LayoutObjective, LayoutScore

Array = NDArray[np.float64]

#: The registry filter whose prediction is the world's linearized model: its state holds the
#: ratios with the prior the validation's robots are drawn from, and the world's wheel error.
WORLD_MODEL = "self-calibrating"


def misspecified(condition: str) -> bool:
    """Whether the registered filter ``condition`` is scored by its error covariance: a filter
    that uses detections and whose state is the pose alone (the ratios it does not estimate
    make its covariance a belief, not its error's)."""
    entry = estimator(condition)
    return bool(entry.batched.uses_detections) and tuple(entry.batched.state_names) == POSE_NAMES


def error_update(C: Array, K: Array, H: Array, R: Array) -> Array:
    """The error covariance after a crossing, eq. (G.7): ``A C Aᵀ + R k kᵀ`` with
    ``k = (K, 0)`` and ``A = I − k (H, 0)``, for a batch.

    Parameters
    ----------
    C
        Joint covariances of the pose error and the ratios (k, m, m), pose first.
    K
        The filter's gains on the pose (k, 3) (m/m, m/m, rad/m).
    H, R
        The measurement's pose Jacobian (k, 3) and noise variance (k,) (m²).
    """
    k, m = C.shape[0], C.shape[1]
    Kf = np.zeros((k, m))
    Kf[:, :3] = K
    Hf = np.zeros((k, m))
    Hf[:, :3] = H
    A = np.eye(m)[None] - Kf[:, :, None] * Hf[:, None, :]
    out = np.einsum("lij,ljk,lmk->lim", A, C, A) + R[:, None, None] * (
        Kf[:, :, None] * Kf[:, None, :]
    )
    return np.asarray(0.5 * (out + out.transpose(0, 2, 1)))


def filter_gain(P: Array, H: Array, R: Array) -> Array:
    """``K = P Hᵀ / (H P Hᵀ + R)`` (k, 3) for pose covariances (k, 3, 3), Jacobians (k, 3) and
    noise variances (k,): the scalar Kalman gain the filter computes (eq. (C.12))."""
    PH = np.einsum("lij,lj->li", P, H)
    S = np.einsum("li,li->l", H, PH) + R
    return np.asarray(PH / S[:, None])


class ErrorObjective:
    """The error-covariance score of a pose-only filter for any layout (module docstring), with
    the interface of :class:`~.objective.LayoutObjective`.

    Parameters
    ----------
    cfg
        The scenario's e-puck configuration.
    path
        Its nominal path.
    condition
        The pose-only filter (a registry name that uses detections, its state the pose).
    world
        The registered filter whose prediction is the world's model (:data:`WORLD_MODEL`).
    """

    def __init__(
        self, cfg: EpuckConfig, path: NominalPath, condition: str, world: str = WORLD_MODEL
    ) -> None:
        if not misspecified(condition):
            raise ValueError(f"condition {condition!r} is not a pose-only filter with updates")
        self.cfg, self.path, self.condition, self.world = cfg, path, condition, world
        self.belief = LayoutObjective(cfg, path, condition)
        self.truth = LayoutObjective(cfg, path, world)

    def crossings(self, layout: Layout) -> Crossings:
        """The nominal path's detections of ``layout``."""
        return self.belief.crossings(layout)

    def evaluate(self, layout: Layout) -> LayoutScore:
        """The score of ``layout`` with its crossing counts."""
        return self.evaluate_many([layout])[0]

    def evaluate_many(self, layouts: Sequence[Layout]) -> list[LayoutScore]:
        """The score ``√(mean_t tr C_xy)`` (m) of each of ``layouts``, their i-th crossings
        updated together; between crossings eqs. (G.4)-(G.5) for both the filter's covariance
        (``b``) and the error's (``t``)."""
        cfg, b, t = self.cfg, self.belief, self.truth
        N, L = cfg.n_steps, len(layouts)
        crs = [self.crossings(lay) for lay in layouts]
        counts = np.array([cr.step.size for cr in crs], dtype=np.int64)
        yb = np.tile(b._v0, (L, 1))
        yt = np.tile(t._v0, (L, 1))
        s = t._s
        total = np.full(L, float(s @ t._v0))
        last = np.zeros(L, dtype=np.int64)
        grazing = np.zeros(L, dtype=np.int64)
        r_sensor = cfg.sensor_sigma**2
        _, p0 = initial_estimate(cfg, np.zeros((1, 3)))
        probe = estimator(self.condition).batched(
            cfg.estimator_model(), np.tile(self.path.pose[0], (L, 1)), p0
        )
        P_all = np.tile(np.eye(b.n), (L, 1, 1))
        for i in range(int(counts.max(initial=0))):
            act = np.flatnonzero(counts > i)
            k = np.array([crs[a].step[i] for a in act], dtype=np.int64)
            mark = [int(crs[a].marking[i]) for a in act]
            sensor = np.array([crs[a].sensor[i] for a in act], dtype=np.intp)
            gap = k > last[act] + 1
            if gap.any():
                g, kg = act[gap], k[gap]
                total[g] += np.einsum("li,li->l", t._R[kg - 1] - t._R[last[g]], yt[g])
                total[g] += t._c[kg - 1] - t._c[last[g]]
            P = _unpack(np.einsum("lij,lj->li", b._Psi[k], yb[act] + b._D[k]), b)
            C = _unpack(np.einsum("lij,lj->li", t._Psi[k], yt[act] + t._D[k]), t)
            lines = np.array([layouts[int(a)].lines[m] for a, m in zip(act, mark, strict=True)])
            m = edge_measurement(
                self.path.pose[k],
                P[:, 2, 2],
                lines.reshape(-1, 3),
                b._offsets[sensor],
                cfg.width,
                b.ds[k - 1],
                b.dth[k - 1],
            )
            R = r_sensor + m.extra
            C = error_update(C, filter_gain(P, m.H, R), m.H, R)
            P_all[act] = P
            probe.set_covariance(P_all)
            probe.update(act.astype(np.intp), m.h, m.h, m.H, R)
            grazing[act] += m.grazing
            vb = probe.covariance[act][:, b._iu, b._ju]
            vt = C[:, t._iu, t._ju]
            nxt = np.array(
                [crs[a].step[i + 1] if i + 1 < counts[a] else -1 for a in act], dtype=np.int64
            )
            logged = nxt != k
            total[act[logged]] += vt[logged] @ s
            yb[act] = np.linalg.solve(b._Psi[k], vb[..., None])[..., 0] - b._D[k]
            yt[act] = np.linalg.solve(t._Psi[k], vt[..., None])[..., 0] - t._D[k]
            last[act] = k
        tail = last < N
        total[tail] += np.einsum("li,li->l", t._R[N] - t._R[last[tail]], yt[tail])
        total[tail] += t._c[N] - t._c[last[tail]]
        trN = np.einsum("li,i->l", np.einsum("lij,lj->li", t._Psi[np.full(L, N)], yt + t._D[N]), s)
        tr0 = float(s @ t._v0)
        mean = (total - 0.5 * (tr0 + trN)) / N if N > 0 else np.full(L, tr0)
        score = np.sqrt(np.maximum(mean, 0.0))
        return [LayoutScore(float(score[a]), int(counts[a]), int(grazing[a])) for a in range(L)]

    def scores(self, layouts: Sequence[Layout]) -> Array:
        """The scores (m) of ``layouts``."""
        return np.array([x.score for x in self.evaluate_many(layouts)])


def _unpack(v: Array, obj: LayoutObjective) -> Array:
    """Covariances (k, n, n) from their upper triangles ``v`` (k, n_v) in ``obj``'s order."""
    P = np.zeros((v.shape[0], obj.n, obj.n))
    P[:, obj._iu, obj._ju] = v
    P[:, obj._ju, obj._iu] = v
    return P


class ErrorSeries(NamedTuple):
    """The error and belief of a pose-only filter along the path for L layouts, at every step
    boundary, (L, N + 1) each: ``error_trace`` ``tr C_xy`` (m²) and ``error_heading``
    ``C_θθ`` (rad²) of the error covariance (G.6)-(G.7), ``belief_trace`` ``tr P_xy`` (m²) of
    the filter's own covariance."""

    error_trace: Array
    error_heading: Array
    belief_trace: Array


def expected_error_stepwise(
    cfg: EpuckConfig,
    path: NominalPath,
    layouts: Sequence[Layout],
    condition: str,
    world: str = WORLD_MODEL,
) -> ErrorSeries:
    """The error and the belief of the pose-only filter ``condition`` along ``path`` for each
    of ``layouts``, step by step: both registered filters predict every step and each crossing
    (:meth:`ErrorObjective.crossings`) updates them, eqs. (G.6)-(G.7). The reference
    :class:`ErrorObjective` is held equal to, and the source of the series the design's
    figures show."""
    obj = ErrorObjective(cfg, path, condition, world)
    L, N = len(layouts), cfg.n_steps
    crs = [obj.crossings(lay) for lay in layouts]
    model = cfg.estimator_model()
    _, p0 = initial_estimate(cfg, np.zeros((1, 3)))
    filt = estimator(condition).batched(model, np.tile(path.pose[0], (L, 1)), p0)
    true = estimator(world).batched(model, np.tile(path.pose[0], (L, 1)), p0)
    err, head, bel = np.empty((L, N + 1)), np.empty((L, N + 1)), np.empty((L, N + 1))
    r_sensor = cfg.sensor_sigma**2
    offsets = cfg.params.sensor_offsets()
    dl, dr = np.empty(L), np.empty(L)

    def log(j: int) -> None:
        C, P = true.covariance, filt.covariance
        err[:, j] = C[:, 0, 0] + C[:, 1, 1]
        head[:, j] = C[:, 2, 2]
        bel[:, j] = P[:, 0, 0] + P[:, 1, 1]

    log(0)
    for k in range(N):
        dl.fill(path.dl[k])
        dr.fill(path.dr[k])
        filt.predict(dl, dr)
        true.predict(dl, dr)
        for a, cr in enumerate(crs):
            for j in np.flatnonzero(cr.step == k + 1):
                idx = np.array([a], dtype=np.intp)
                P = filt.covariance[idx]
                travel = filt.motion(idx)
                m = edge_measurement(
                    path.pose[k + 1 : k + 2],
                    P[:, 2, 2],
                    layouts[a].lines[cr.marking[j]].reshape(1, 3),
                    offsets[[cr.sensor[j]]],
                    cfg.width,
                    travel.ds,
                    travel.dth,
                )
                R = r_sensor + m.extra
                C = true.covariance
                C[idx] = error_update(C[idx], filter_gain(P, m.H, R), m.H, R)
                true.set_covariance(C)
                filt.update(idx, m.h, m.h, m.H, R)
        log(k + 1)
    return ErrorSeries(err, head, bel)
