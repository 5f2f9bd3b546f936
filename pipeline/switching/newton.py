"""The trust-region Newton iteration of :func:`pipeline.switching.optimize_switching_times`.

:class:`Search` holds the state of one optimization (durations, active bounds, trust radius, the
last cost evaluation, the history) and takes one iteration at a time: the derivatives on the
face of the active bounds, a release of a bound (by its multiplier, or by the second-order test
at a first-order point), or a trust-region step, ratio-tested or polished. The method is
described in :mod:`pipeline.switching.optimize` and derived in docs/method/trust-region.md
(multipliers eq. (N.4), step rules eqs. (N.9)-(N.10)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .cost import CostEvaluation, cost_function
from .faces import (
    face_basis,
    face_derivatives,
    face_step,
    feasible_fraction,
    newton_decrement,
    predicted_decrease,
    time_bounds,
)
from .problem import SwitchingProblem
from .trust_region import subproblem, vector_norm


class Evaluator:
    """The cost at given durations, counting the trajectory simulations."""

    def __init__(self, problem: SwitchingProblem, steps: int) -> None:
        self.problem, self.steps = problem, steps
        self.count = 0
        self._cost = cost_function(problem, steps=steps)
        self._ends = float(problem.t0), float(problem.tf)

    def __call__(self, delta: NDArray[np.float64], order: int) -> CostEvaluation:
        self.count += 1
        return self._cost(time_bounds(delta, *self._ends), order)  # ordered inside [t0, tf]


@dataclass(frozen=True)
class Tolerances:
    """The optimizer's tolerances (see :func:`optimize_switching_times`) and the horizon T (s)."""

    gtol: float
    ftol: float
    polish: float
    collapse: float
    eta: float
    horizon: float
    cut_radius: bool = False


class Face(NamedTuple):
    """The derivatives at the current durations, on the face of the active bounds.

    ``g``, ``Hd``: gradient and Hessian in the durations; ``free``: the free modes; ``lam``: the
    active bounds' multipliers; ``release``: the bounds whose multiplier says reopen; ``Z``: the
    face's basis; ``gz``, ``Hz``, ``gnorm``: reduced gradient, Hessian and gradient norm;
    ``decrement``: the Newton decrement on the face.
    """

    g: NDArray[np.float64]
    Hd: NDArray[np.float64]
    free: NDArray[np.bool_]
    lam: NDArray[np.float64]
    release: NDArray[np.int64]
    Z: NDArray[np.float64]
    gz: NDArray[np.float64]
    gnorm: float
    Hz: NDArray[np.float64]
    decrement: float


def _updated_radius(rad: float, ratio: float, step_norm: float, T: float) -> float:
    """The trust radius after a ratio-tested step: shrunk below a ratio of 0.25, doubled (up to
    T) above 0.75 for a step that reached the boundary."""
    if ratio < 0.25:
        return 0.25 * max(step_norm, 1e-3 * rad)
    if ratio > 0.75 and step_norm >= 0.99 * rad:
        return min(2.0 * rad, T)
    return rad


#: Fraction of the horizon T below which a cut step does not shrink the trust radius.
CUT_RADIUS_FLOOR = 1e-3


def _cut_radius(rad: float, step_norm: float, T: float) -> float:
    """The trust radius after an accepted step cut at a closing mode (α < 1 in eq. (N.9)): at
    most twice the step taken, ``‖αp‖`` (not below ``CUT_RADIUS_FLOOR`` × T).

    The model was tried only as far as the cut. Left at its value (T/10 at the start), the
    radius is far beyond the steps taken, so every subproblem sits near the pole λ = −λ_min of
    the secular equation and its step follows the eigenvector of λ_min; on a long horizon of
    repeated loops the low eigenvalues come in near-equal clusters, whose eigenvectors turn with
    the last bits of H, and the optimizer's path amplified a relative 1e-14 difference of the
    cost to 1e-3 within 55 steps (docs/method/trust-region.md, "Cut steps")."""
    return min(rad, max(2.0 * step_norm, CUT_RADIUS_FLOOR * T))


class Search:
    """The state of one optimization: durations, active bounds, trust radius, last evaluation,
    history. :meth:`iterate` takes one iteration."""

    def __init__(
        self,
        evaluate: Evaluator,
        delta: NDArray[np.float64],
        pinned: NDArray[np.bool_],
        radius: float | None,
        tol: Tolerances,
    ) -> None:
        m = delta.size
        self.evaluate, self.tol = evaluate, tol
        self.delta, self.pinned = delta, pinned
        self.bound = (delta <= 0.0) & ~pinned
        self.delta[self.bound] = 0.0
        # a fixed direction in duration space that settles the trust region's hard case
        self.orient = np.arange(1.0, m + 1.0) - 0.5 * (m + 1.0)
        self.reopened = np.zeros(m, dtype=int)  # releases by the curvature test, per mode
        self.just_reopened = False
        self.reopening: list[int] = []  # the modes the second-order test last reopened
        self.eager = False
        self.ev = evaluate(self.delta, 2)
        self.initial_cost = self.ev.cost
        self.rad = 0.1 * tol.horizon if radius is None else float(radius)
        self.history: list[dict[str, Any]] = []
        self.converged = False

    def _face(self) -> Face:
        Z = face_basis(~self.bound & ~self.pinned)
        g, Hd, free, lam, gz, gnorm = face_derivatives(
            self.ev.gradient, self.ev.hessian, self.bound, self.pinned, Z
        )
        # multipliers of the active bounds: g = μ·1 + λ on the face, λ_i ≥ 0 at bound i
        release = (self.bound & (lam < -self.tol.gtol)).nonzero()[0]
        Hz = Z.T @ Hd @ Z
        return Face(g, Hd, free, lam, release, Z, gz, gnorm, Hz, newton_decrement(gz, Hz))

    def _no_step(self, record: dict[str, Any], event: str) -> None:
        record.update(accepted=False, ratio=None, step=0.0, event=event)
        self.history.append(record)

    def iterate(self, it: int) -> str | None:
        """Iteration ``it``: its record appended to the history; the message if the search
        stops here, else None."""
        face = self._face()
        record: dict[str, Any] = {
            "iteration": it,
            "cost": self.ev.cost,
            "gradient_norm": face.gnorm,
            "radius": self.rad,
            "active": self.bound.nonzero()[0].tolist(),
            "newton_decrement": face.decrement,
        }
        tol = self.tol
        first_order = face.gnorm <= tol.gtol or face.decrement <= tol.ftol * max(
            self.initial_cost, 1e-300
        )
        if self.just_reopened:  # step along what the second-order test saw until a step is taken
            first_order = False
        if face.release.size == 0 and first_order and self.bound.any():
            if self._release_by_curvature(face, record):
                return None
        if face.release.size == 0 and first_order:
            self.converged = True
            self._no_step(record, "converged")
            if face.gnorm <= tol.gtol:
                return "KKT conditions hold"
            return "Newton decrement below ftol × initial cost"
        if face.gnorm <= tol.gtol and face.release.size:
            worst = int(face.release[np.argmin(face.lam[face.release])])
            self.bound[worst] = False
            self._no_step(record, f"released bound on mode {worst}")
            return None
        return self._step(face, record)

    def _release_by_curvature(self, face: Face, record: dict[str, Any]) -> bool:
        """At a first-order KKT point, reopen the closed modes :meth:`_curvature_release` picks,
        if their predicted decrease is above ``polish`` × J; whether it did."""
        reopen = self._curvature_release(face)
        if reopen is None or not reopen[1] > self.tol.polish * abs(self.ev.cost):
            return False
        self.bound[reopen[0]] = False
        self.reopened[reopen[0]] += 1
        self.rad = max(self.rad, 0.1 * self.tol.horizon)
        self.just_reopened = True
        self.reopening = reopen[0]
        names = " and ".join(str(i) for i in reopen[0])
        self._no_step(record, f"released bound on mode {names} (second-order test)")
        return True

    def _curvature_release(self, face: Face) -> tuple[list[int], float] | None:
        """At a first-order KKT point, the closed modes whose reopening the second-order model
        says pays most: ``(modes, predicted decrease)``, or None.

        A mode closed by a step keeps a non-negative multiplier at an indefinite point even where
        opening it again along a direction of negative curvature lowers the cost; the multiplier
        test cannot see that. For each closed mode (reopened fewer than twice, against cycling),
        the trust-region step of radius T/10 on the face with that mode (or that adjacent pair
        of closed modes) free is solved; it qualifies if the step opens it (beyond ``collapse``
        × T)."""
        T = self.tol.horizon
        radius, tol = 0.1 * T, self.tol.collapse * T
        g, Hd = face.g, face.Hd
        best: tuple[list[int], float] | None = None
        closed = np.flatnonzero(self.bound & (self.reopened < 2))
        # single modes, and adjacent pairs (two neighbours closed together reopen only together:
        # with one of them closed, opening the other merges it with a like neighbour)
        groups = [[int(i)] for i in closed] + [
            [int(i), int(i) + 1] for i in closed if int(i) + 1 in set(closed.tolist())
        ]
        for group in groups:
            free = ~self.bound & ~self.pinned
            free[group] = True
            Z = face_basis(free)
            if Z.shape[1] == 0:
                continue
            gz, orient = self._reopening_gradient(Z, g, group)
            p = Z @ subproblem(gz, Z.T @ Hd @ Z, radius, orient, True)[0]
            if np.any(p[group] <= tol):
                continue
            others = free.copy()
            others[group] = False
            alpha, _ = feasible_fraction(self.delta, p, others, 0.0)
            pred = predicted_decrease(alpha, g, Hd, p)
            if best is None or pred > best[1]:
                best = (group, pred)
        return best

    def _reopening_gradient(
        self, Z: NDArray[np.float64], g: NDArray[np.float64], group: list[int]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The reduced gradient and the hard case's orientation of a subproblem on the face
        ``Z`` with the closed modes ``group`` free (the second-order test's, and the steps after
        it reopened them).

        ``Z.T @ g`` and the fixed orientation, except where the reduced gradient is below
        ``gtol``: then the group's multipliers vanish too, g on this face is zero to the
        tolerance and its direction is rounding, and so would be the sign of a step along
        negative curvature (which way the optimizer goes from the corner). There g is taken as
        zero, the model has the step and its opposite alike, and the orientation is the one that
        opens the group (docs/method/trust-region.md, "Reopening at an indefinite point")."""
        gz = Z.T @ g
        if vector_norm(gz) > self.tol.gtol:
            return gz, Z.T @ self.orient
        opening = np.zeros(g.size)
        opening[group] = 1.0
        return np.zeros_like(gz), Z.T @ opening

    def _step(self, face: Face, record: dict[str, Any]) -> str | None:
        """The trust-region step on the face, ratio-tested (or polished), taken or not."""
        tol = self.tol
        T = tol.horizon
        gz, orient = face.gz, face.Z.T @ self.orient
        if self.just_reopened:  # the first step from a corner the second-order test left
            gz, orient = self._reopening_gradient(face.Z, face.g, self.reopening)
        on_boundary, finite, hit, trial, pred, step_norm = face_step(
            self.delta,
            face.Z,
            gz,
            face.Hz,
            self.rad,
            orient,
            face.free,
            face.g,
            face.Hd,
            tol.collapse * T,
            T,
        )
        if not finite:  # a failed subproblem: no step, a smaller region
            self.rad *= 0.25
            self._no_step(record, "no finite step")
            return "trust region collapsed" if self.rad < 1e-14 * T else None
        # the cost alone decides, derivatives only where accepted; after a step the model
        # predicted well the next is likely accepted too, and its derivatives come at once
        new = self.evaluate(trial, 2 if self.eager else 0)
        actual = self.ev.cost - new.cost
        ratio = actual / pred if pred > 0 else (1.0 if actual >= 0 else -1.0)
        floor = tol.polish * abs(self.ev.cost)
        # an interior Newton step on a positive-definite face whose predicted decrease is below
        # what the discretized cost resolves: taken without the ratio test
        polishing = (
            not on_boundary and np.isfinite(face.decrement) and hit < 0 and 0.0 < pred <= floor
        )
        if polishing:
            accepted = actual >= -floor
            if not accepted:  # the same step would come again: ratio-test the next, inside it
                self.rad = 0.25 * step_norm
        else:
            self.rad = _updated_radius(self.rad, ratio, step_norm, T)
            accepted = ratio > tol.eta and actual >= 0
        event = "polish" if polishing else ""
        if accepted and hit >= 0:
            event = f"mode {hit} collapsed"
            if tol.cut_radius:
                self.rad = _cut_radius(self.rad, step_norm, T)
        record.update(accepted=bool(accepted), ratio=float(ratio), step=step_norm, event=event)
        self.history.append(record)
        self.eager = bool(accepted and ratio > 0.75)
        if accepted:
            self._accept(trial, new, hit)
        if self.rad < 1e-14 * T:
            return "trust region collapsed"
        if accepted and step_norm < 1e-14 * T:
            return "no further progress"
        return None

    def _accept(self, trial: NDArray[np.float64], new: CostEvaluation, hit: int) -> None:
        """Move to ``trial`` (its derivatives evaluated if ``new`` has none); ``hit`` closes."""
        self.just_reopened = False
        m = trial.size
        self.delta = trial
        self.ev = new if new.hessian.shape[0] == m - 1 else self.evaluate(trial, 2)
        if hit >= 0:
            self.bound[hit] = True
        self.bound |= (self.delta <= 0.0) & ~self.pinned
