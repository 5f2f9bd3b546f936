"""The layout objective: the filter's expected covariance along the planned path, without
sampling.

For a candidate layout the filter is run about the nominal path (:mod:`pipeline.design.nominal`)
with zero innovations: it predicts with the nominal odometry and its own noise model, and at
each crossing the nominal path makes it applies the update's covariance reduction with the
Jacobian and noise variance of the edge measurement at the detecting sensor
(:func:`pipeline.sim.epuck.sensing.edge_measurement`: the step's sampling variance, and the
larger variance of a grazing crossing whose side the filter cannot tell). The covariance of an
extended Kalman filter does not depend on the measured values, only on where it is
linearized, so this is the filter's covariance on a robot that drives the plan exactly: the
linearized expected covariance of a posterior Cramér-Rao bound. It includes everything the
filter's state holds: for the self-calibrating filter the wheel and axle ratios, whose
uncertainty feeds the pose's through the prediction until crossings in enough directions (and
turns) make them observable, so a layout that never reveals them scores badly.

Detections follow the engines' sensing model (:class:`pipeline.sim.epuck.sensing.FloorSensors`:
passes over a marking, debounce) at the marking's edge: the entry spread about the edge is a
zero-mean error of the world, not of the plan, so the nominal entry is at the edge itself. No
misses, no false detections, and anonymous markings associated correctly (the objective scores
what the layout can tell the filter, not the association's failures).

**The score** is ``√(mean_t tr P_xy(t))`` (m; eq. (G.1) of docs/method/layout-design.md): the
root of the time-average of the trace of the position covariance over the run. For a consistent
filter, ``tr P_xy(t)`` is the expected
squared position error at ``t``, so the score is the expected RMS position error over the whole
run, the quantity the Monte Carlo validation measures (``estimate_rms_m``); it weighs every
instant alike (a layout that is good late but poor early scores by its whole run).

**Per filter.** The objective is the covariance of the filter ``condition`` names, through its
registry entry (its prediction, update and state): the same code scores a layout for the
pose-only ``beam-updates`` (3 states, its heading random walk) and for ``self-calibrating``.
Grazing is decided by that filter's own heading variance before the crossing, so a filter with
a large heading random walk (fig7's q_θ = 1 rad²/m) has more crossings whose side it cannot
tell, each a weak update. For a filter whose model is not the world's (the pose-only filter on
robots with ratio errors) the covariance is the filter's belief, not its error's; such a
filter is designed for by its error covariance (:mod:`pipeline.design.error`), which runs this
class for the filter's gains.

Many layouts are scored in one pass: the batch dimension of the estimator is the layout, and
all layouts' markings are sensed together along the one path.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..estimation.registry import estimator
from ..sim.epuck.batched import initial_estimate
from ..sim.epuck.config import EpuckConfig, MarkingSet
from ..sim.epuck.sensing import FloorSensors, edge_measurement
from .crossings import Crossings, layout_crossings, sensor_tracks
from .layouts import Layout
from .nominal import NominalPath

Array = NDArray[np.float64]


class _EdgeEntries:
    """Entry-point normals that are all zero: every entry is detected at the marking's edge
    (the stream interface :class:`FloorSensors` draws entry points from)."""

    def entry_normals(self, mask: NDArray[np.bool_]) -> Array:
        return np.zeros(int(np.count_nonzero(mask)))


@dataclass(frozen=True)
class ExpectedCovariance:
    """The filter's covariance along the nominal path for each of L layouts.

    Attributes
    ----------
    t
        Step boundaries (s), (N + 1,).
    position_trace
        ``tr P_xy`` (m²) at each boundary, (L, N + 1).
    heading_variance
        ``P_θθ`` (rad²), (L, N + 1).
    state_variance
        The final diagonal of the full covariance, (L, n) (units of the state's entries).
    updates, grazing
        Crossings that updated the filter, and how many of them were grazing, (L,).
    """

    t: Array
    position_trace: Array
    heading_variance: Array
    state_variance: Array
    updates: NDArray[np.int64]
    grazing: NDArray[np.int64]

    @property
    def score(self) -> Array:
        """``√(mean_t tr P_xy)`` (m) per layout, the time-average by the trapezoid rule."""
        tr, t = self.position_trace, self.t
        if t.size < 2:
            return np.asarray(np.sqrt(tr[:, 0]))
        mean = np.trapezoid(tr, t, axis=1) / (t[-1] - t[0])
        return np.asarray(np.sqrt(mean))


def _all_markings(layouts: Sequence[Layout]) -> tuple[MarkingSet, NDArray[np.int64]]:
    """Every layout's markings as one set, and the layout each belongs to."""
    owner = np.concatenate([np.full(lay.lines.shape[0], i) for i, lay in enumerate(layouts)])
    beams = [b for i, lay in enumerate(layouts) for b in lay.beams(prefix=f"l{i}m")]
    return MarkingSet.from_beams(beams), owner.astype(np.int64)


def expected_covariance_stepwise(
    cfg: EpuckConfig, path: NominalPath, layouts: Sequence[Layout], condition: str
) -> ExpectedCovariance:
    """The covariance of the estimator ``condition`` (a registry name with updates) along
    ``path`` for each of ``layouts``, step by step with the engines' sensing
    (:class:`FloorSensors`); see the module docstring. :class:`LayoutObjective` computes the
    same in closed form between crossings; this is its reference (the tests hold them equal)
    and the source of the covariance series the design's figures show.

    Raises
    ------
    ValueError
        For an unknown condition or one that does not use detections.
    """
    entry = estimator(condition)
    if not entry.batched.uses_detections:
        raise ValueError(f"condition {condition!r} does not use detections: no layout helps it")
    L, N = len(layouts), cfg.n_steps
    marks, owner = _all_markings(layouts)
    world = dataclasses.replace(cfg, markings=marks, miss_probability=0.0, false_rate=0.0)
    sensors = FloorSensors(world, _EdgeEntries(), seeds=1)  # type: ignore[arg-type]
    _, p0 = initial_estimate(cfg, np.zeros((1, 3)))
    filt = entry.batched(cfg.estimator_model(), np.tile(path.pose[0], (L, 1)), p0)
    trace, head = np.empty((L, N + 1)), np.empty((L, N + 1))
    P6 = filt.packed_pose_covariance()
    trace[:, 0], head[:, 0] = P6[0] + P6[3], P6[5]
    updates, grazing = np.zeros(L, dtype=np.int64), np.zeros(L, dtype=np.int64)
    offsets = cfg.params.sensor_offsets()
    r_sensor = cfg.sensor_sigma**2
    no_uniforms = np.zeros((1, marks.lines.shape[0] + 3))
    dl_all, dr_all = np.empty(L), np.empty(L)
    for k in range(N):
        dl_all.fill(path.dl[k])
        dr_all.fill(path.dr[k])
        filt.predict(dl_all, dr_all)
        p = path.pose[k + 1]
        events = sensors.sense((k + 1) * cfg.dt, p[0:1], p[1:2], p[2:3], no_uniforms)
        pending = [(int(owner[ev.marking]), ev.marking, int(ev.sensor[0])) for ev in events]
        while pending:  # each round updates every layout with a detection once, in order
            now: list[tuple[int, int, int]] = []
            later: list[tuple[int, int, int]] = []
            seen: set[int] = set()
            for e in pending:
                (later if e[0] in seen else now).append(e)
                seen.add(e[0])
            pending = later
            idx = np.array([e[0] for e in now], dtype=np.intp)
            lines = marks.lines[[e[1] for e in now]]
            offset = offsets[[e[2] for e in now]]
            travel = filt.motion(idx)
            theta_var = filt.packed_pose_covariance()[5][idx]
            m = edge_measurement(
                filt.pose[idx], theta_var, lines, offset, cfg.width, travel.ds, travel.dth
            )
            filt.update(idx, m.h, m.h, m.H, r_sensor + m.extra)  # zero innovation
            updates[idx] += 1
            grazing[idx] += m.grazing
        P6 = filt.packed_pose_covariance()
        trace[:, k + 1], head[:, k + 1] = P6[0] + P6[3], P6[5]
    return ExpectedCovariance(path.t, trace, head, filt.state_variance, updates, grazing)


def _vech_basis(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp], Array]:
    """Row and column indices of the upper triangle of an n × n matrix, and its symmetric basis
    matrices (n_v, n, n) with ones at (i, j) and (j, i)."""
    iu, ju = np.triu_indices(n)
    basis = np.zeros((iu.size, n, n))
    basis[np.arange(iu.size), iu, ju] = 1.0
    basis[np.arange(iu.size), ju, iu] = 1.0
    return iu, ju, basis


class LayoutObjective:
    """The score of :class:`ExpectedCovariance` for any layout in milliseconds.

    Along the nominal path the filter's prediction is an affine map of its covariance,
    ``v_k = A_k v_{k−1} + q_k`` on ``v = vech P`` (eqs. (G.2)-(G.5) of
    docs/method/layout-design.md) (the Jacobians are evaluated on the known
    path, so they do not depend on the layout). It is read off the registered filter itself
    once, by predicting ``n_v + 1`` covariances at once (zero, and each symmetric basis
    matrix). With ``Ψ_k = A_k ⋯ A_1`` and ``D_k = Σ_{i ≤ k} Ψ_i⁻¹ q_i``, the covariance ``k``
    steps after an update at boundary j is ``v_k = Ψ_k (y + D_k)``, ``y = Ψ_j⁻¹ v_j − D_j``, so
    the position trace ``s·v_k`` summed over a stretch without crossings is
    ``(R_m − R_j)·y + (c_m − c_j)`` with the prefix sums ``R_k = Σ_{i ≤ k} sᵀΨ_i`` and
    ``c_k = Σ_{i ≤ k} sᵀΨ_i D_i``. A layout then costs its crossings (from
    :func:`~pipeline.design.crossings.layout_crossings`), each one covariance
    reconstruction, the filter's own update (zero innovation) and one linear solve.

    Parameters
    ----------
    cfg
        The scenario's e-puck configuration (the filter's model, the sensor, the schedule).
    path
        Its nominal path.
    condition
        The estimator (a registry name that uses detections).
    """

    def __init__(self, cfg: EpuckConfig, path: NominalPath, condition: str) -> None:
        entry = estimator(condition)
        if not entry.batched.uses_detections:
            raise ValueError(f"condition {condition!r} does not use detections: no layout helps it")
        self.cfg, self.path, self.condition = cfg, path, condition
        model = cfg.estimator_model()
        _, p0 = initial_estimate(cfg, np.zeros((1, 3)))
        probe = entry.batched(model, path.pose[:1], p0)
        n = probe.covariance.shape[1]
        self.n = n
        iu, ju, basis = _vech_basis(n)
        self._iu, self._ju = iu, ju
        nv, N = iu.size, cfg.n_steps
        P0 = probe.covariance[0]
        # the prediction's affine map at every step, from nv + 1 covariances predicted at once
        filt = entry.batched(model, np.tile(path.pose[0], (nv + 1, 1)), p0)
        start = np.concatenate([np.zeros((1, n, n)), basis])
        Psi = np.empty((N + 1, nv, nv))
        D = np.empty((N + 1, nv))
        Psi[0], D[0] = np.eye(nv), 0.0
        dl, dr = np.empty(nv + 1), np.empty(nv + 1)
        self.ds, self.dth = np.empty(N), np.empty(N)
        for k in range(N):
            filt.set_covariance(start)
            dl.fill(path.dl[k])
            dr.fill(path.dr[k])
            filt.predict(dl, dr)
            out = filt.covariance[:, iu, ju]  # (nv + 1, nv)
            q = out[0]
            A = (out[1:] - q).T  # column i: the image of basis matrix i
            Psi[k + 1] = A @ Psi[k]
            D[k + 1] = D[k] + np.linalg.solve(Psi[k + 1], q)
            travel = filt.motion(np.array([0]))
            self.ds[k], self.dth[k] = travel.ds[0], travel.dth[0]
        s = np.zeros(nv)
        s[(iu == 0) & (ju == 0)] = 1.0
        s[(iu == 1) & (ju == 1)] = 1.0
        self._s = s
        self._theta = np.flatnonzero((iu == 2) & (ju == 2))[0]
        r = np.einsum("j,kji->ki", s, Psi)  # sᵀΨ_k, (N + 1, nv)
        self._Psi, self._D, self._r = Psi, D, r
        self._R = np.cumsum(r, axis=0)
        self._c = np.cumsum(np.einsum("ki,ki->k", r, D))
        self._v0 = P0[iu, ju]
        self.tracks = sensor_tracks(path.pose, cfg.params.sensor_offsets())
        self._offsets = cfg.params.sensor_offsets()

    def crossings(self, layout: Layout) -> Crossings:
        """The nominal path's detections of ``layout``."""
        cfg = self.cfg
        return layout_crossings(
            layout,
            self.tracks,
            half_width=0.5 * cfg.width,
            reach=cfg.entry_reach(),
            debounce_steps=cfg.debounce / cfg.dt,
        )

    def evaluate(self, layout: Layout) -> LayoutScore:
        """The score of ``layout`` (see :class:`ExpectedCovariance`) with its crossing counts."""
        return self.evaluate_many([layout])[0]

    def evaluate_many(self, layouts: Sequence[Layout]) -> list[LayoutScore]:
        """:meth:`evaluate` of each of ``layouts``, their i-th crossings updated together (one
        batched update of the registered filter per round)."""
        cfg, Psi, D, R, c, s = self.cfg, self._Psi, self._D, self._R, self._c, self._s
        N, L = cfg.n_steps, len(layouts)
        crs = [self.crossings(lay) for lay in layouts]
        counts = np.array([cr.step.size for cr in crs], dtype=np.int64)
        y = np.tile(self._v0, (L, 1))  # pulled back to boundary 0: Ψ_0 = I, D_0 = 0
        total = np.full(L, float(s @ self._v0))  # Σ_k tr P_xy(k), k = 0…N
        last = np.zeros(L, dtype=np.int64)
        grazing = np.zeros(L, dtype=np.int64)
        r_sensor = cfg.sensor_sigma**2
        model = cfg.estimator_model()
        _, p0 = initial_estimate(cfg, np.zeros((1, 3)))
        probe = estimator(self.condition).batched(model, np.tile(self.path.pose[0], (L, 1)), p0)
        P_all = np.tile(np.eye(self.n), (L, 1, 1))
        for i in range(int(counts.max(initial=0))):
            act = np.flatnonzero(counts > i)
            k = np.array([crs[a].step[i] for a in act], dtype=np.int64)
            mark = [int(crs[a].marking[i]) for a in act]
            sensor = np.array([crs[a].sensor[i] for a in act], dtype=np.intp)
            gap = k > last[act] + 1  # boundaries strictly between the last update and k
            if gap.any():
                g, kg = act[gap], k[gap]
                total[g] += np.einsum("li,li->l", R[kg - 1] - R[last[g]], y[g])
                total[g] += c[kg - 1] - c[last[g]]
            v = np.einsum("lij,lj->li", Psi[k], y[act] + D[k])
            P = np.zeros((act.size, self.n, self.n))
            P[:, self._iu, self._ju] = v
            P[:, self._ju, self._iu] = v
            lines = np.array([layouts[int(a)].lines[m] for a, m in zip(act, mark, strict=True)])
            m = edge_measurement(
                self.path.pose[k],
                P[:, 2, 2],
                lines.reshape(-1, 3),
                self._offsets[sensor],
                cfg.width,
                self.ds[k - 1],
                self.dth[k - 1],
            )
            P_all[act] = P
            probe.set_covariance(P_all)
            probe.update(act.astype(np.intp), m.h, m.h, m.H, r_sensor + m.extra)
            grazing[act] += m.grazing
            v = probe.covariance[act][:, self._iu, self._ju]
            nxt = np.array(
                [crs[a].step[i + 1] if i + 1 < counts[a] else -1 for a in act], dtype=np.int64
            )
            logged = nxt != k  # the boundary's last update: its covariance is logged
            total[act[logged]] += v[logged] @ s
            y[act] = np.linalg.solve(Psi[k], v[..., None])[..., 0] - D[k]
            last[act] = k
        tail = last < N
        total[tail] += np.einsum("li,li->l", R[N] - R[last[tail]], y[tail]) + c[N] - c[last[tail]]
        trN = np.einsum("li,i->l", np.einsum("lij,lj->li", Psi[np.full(L, N)], y + D[N]), s)
        tr0 = float(s @ self._v0)
        mean = (total - 0.5 * (tr0 + trN)) / N if N > 0 else np.full(L, tr0)
        score = np.sqrt(np.maximum(mean, 0.0))
        return [LayoutScore(float(score[a]), int(counts[a]), int(grazing[a])) for a in range(L)]

    def scores(self, layouts: Sequence[Layout]) -> Array:
        """The scores (m) of ``layouts``."""
        return np.array([x.score for x in self.evaluate_many(layouts)])


class LayoutScore(NamedTuple):
    """A layout's score ``√(mean_t tr P_xy)`` (m), its crossings and how many were grazing."""

    score: float
    updates: int
    grazing: int
