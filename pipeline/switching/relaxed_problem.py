"""The relaxed switching problem and its solutions as data (:mod:`pipeline.switching.relaxed`).

The problem is the m mode fields as CasADi expressions with the start, the horizon and the
cost of eq. (16), squared; a field that is discontinuous along a surface (the chase field's
bearing at φ = ±π) carries its branch values and a guard (:mod:`.symbolic_chase`). A solution
is the discretized optimum on one mesh (:func:`~.relaxed_collocation.solve_relaxed`), a bound
the sequence of them over refined meshes (:func:`~.relaxed.relaxed_bound`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .problem import QuadraticTracking

#: A mode's vector field as a CasADi expression: (state x (n,), branch b) → ẋ (n,). The scalar
#: b picks the branch of a field that is discontinuous along a surface (the chase field's
#: bearing at φ = ±π): the field is the smooth continuation, around b, of the branch there;
#: fields without such a surface ignore it.
SymbolicField = Callable[[Any, Any], Any]


#: (state x (n,), branches b (m,)) → (m,) CasADi expression, ≤ 0 where each field's continuation
#: around its branch is the true field (the chase fields: φ² − π² of the continued bearing).
Guard = Callable[[Any, Any], Any]


#: The branch values of the m fields at states (P, n): (m, P) (the chase fields' bearings).
Branches = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class RelaxedProblem:
    """The relaxed problem: the m mode fields, the start and the horizon, the cost.

    Attributes
    ----------
    fields
        The m mode fields as CasADi expressions (:data:`SymbolicField`), in mode order.
    x0
        State at ``t0``, shape (n,).
    t0, tf
        The horizon (s).
    cost
        The tracking cost of eq. (16), squared (W and x_d).
    branches
        The fields' branch values at given states (:data:`Branches`); None for fields that
        are smooth everywhere.
    guard
        Where each field's continuation around its branch is the true field
        (:data:`Guard`): a field may carry weight only where its guard is ≤ 0, imposed as
        ``w_i · guard_i ≤ 0`` at every collocation point; None for smooth fields.
    """

    fields: tuple[SymbolicField, ...]
    x0: NDArray[np.float64]
    t0: float
    tf: float
    cost: QuadraticTracking
    branches: Branches | None = None
    guard: Guard | None = None

    def branch_values(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """The branch of each field at ``states`` (P, n): (m, P); zeros without branches."""
        if self.branches is None:
            return np.zeros((len(self.fields), states.shape[0]))
        return np.asarray(self.branches(states), dtype=float)

    def __post_init__(self) -> None:
        if not self.fields:
            raise ValueError("the relaxed problem needs at least one mode")
        if self.tf <= self.t0:
            raise ValueError(f"the horizon must end after it starts, got [{self.t0}, {self.tf}]")
        object.__setattr__(self, "fields", tuple(self.fields))
        object.__setattr__(self, "x0", np.ascontiguousarray(self.x0, dtype=float).reshape(-1))
        object.__setattr__(self, "t0", float(self.t0))
        object.__setattr__(self, "tf", float(self.tf))


@dataclass(frozen=True)
class RelaxedSolution:
    """The discretized relaxed optimum on one mesh.

    Attributes
    ----------
    cost
        ``J_N``, the discretized optimum (units of J).
    grid
        Interval boundaries (N + 1,), s.
    weights
        w on each interval (N, m), rows on the simplex.
    states
        x at the interval boundaries (N + 1, n).
    iterations
        IPOPT iterations.
    status
        IPOPT's return status.
    success
        Whether IPOPT reports a (locally) optimal point.
    wall_time
        Seconds spent (building and solving).
    branches
        The branch value (rad) of each field on each interval (N, m), on the sheet the NLP
        used there (the field's continued bearing at the interval's end); None for a start
        that is no NLP solution, or fields without branches.
    """

    cost: float
    grid: NDArray[np.float64]
    weights: NDArray[np.float64]
    states: NDArray[np.float64]
    iterations: int
    status: str
    success: bool
    wall_time: float
    branches: NDArray[np.float64] | None = None

    @property
    def intervals(self) -> int:
        """N, the number of mesh intervals."""
        return int(self.weights.shape[0])


#: The largest state defect (∞-norm, the state's units: m, rad, m/s, rad/s) at which the
#: collocated trajectory counts as a trajectory of the relaxed system.
DEFECT_TOL = 1e-4
#: The largest guard value (rad² for the chase fields, ``φ² − π²``; 0.05 is about 8 mrad past
#: the cut) tolerated along the checked trajectory for a field in use. The NLP imposes the
#: guard at the collocation points only; between them the optimum, which rides the cut, goes
#: past it by a few mrad (fig5: 2.2 mrad), where the continued field differs from its limit at
#: the cut by that angle times the bearing gain, not by the jump to the other branch.
GUARD_TOL = 5e-2
#: The relative agreement of the checked J with the collocation optimum, at least.
COST_RTOL = 1e-2


@dataclass(frozen=True)
class RelaxedCheck:
    """The a-posteriori check of a collocation optimum (:func:`~.relaxed.check_relaxed`).

    Attributes
    ----------
    cost
        J of the optimum's weights integrated from x0 with a tight adaptive integrator, each
        field on the NLP's branch (units of J).
    defect
        The largest mismatch (∞-norm, state units) between the collocated end state of an
        interval and the integration of that interval from its collocated start.
    guard
        The largest guard value of a field in use along the integrated trajectory (≤ 0: every
        field on its true branch; rad² for the chase fields).
    """

    cost: float
    defect: float
    guard: float


@dataclass(frozen=True)
class RelaxedBound:
    """The lower bound on J with its accuracy, from a sequence of refined meshes.

    Attributes
    ----------
    bound
        The reported bound: the finest optimum less the last change between meshes (units
        of J).
    accuracy
        ``|J_{2N} − J_N|`` of the last refinement: the estimated discretization error.
    converged
        Whether the last change met the relative tolerance.
    solutions
        The optimum on each mesh, coarsest first; the last is the finest.
    wall_time
        Seconds spent over all meshes.
    check
        The finest optimum checked against the relaxed system (:func:`~.relaxed.check_relaxed`).
    """

    bound: float
    accuracy: float
    converged: bool
    solutions: list[RelaxedSolution] = field(default_factory=list)
    wall_time: float = 0.0
    check: RelaxedCheck | None = None

    @property
    def simulated(self) -> float:
        """J of the finest optimum's weights integrated from x0 (:attr:`RelaxedCheck.cost`)."""
        return self.check.cost if self.check is not None else float("nan")

    @property
    def validated(self) -> bool:
        """Whether the finest collocation optimum is a trajectory of the relaxed system: its
        interval defects are at most :data:`DEFECT_TOL`, no field in use goes past its cut by
        more than :data:`GUARD_TOL`, and its weights integrated from x0 give its J to within
        the accuracy (at least :data:`COST_RTOL` of it)."""
        c = self.check
        if c is None:
            return False
        fine = self.finest.cost
        return bool(
            c.defect <= DEFECT_TOL
            and c.guard <= GUARD_TOL
            and abs(c.cost - fine) <= max(self.accuracy, COST_RTOL * abs(fine))
        )

    @property
    def finest(self) -> RelaxedSolution:
        """The solution on the finest mesh."""
        return self.solutions[-1]
