"""Compiled per-seed forms (numba) of the registered filters, derived from their definitions:
the optional fast path of the e-puck engine (:mod:`pipeline.sim.epuck.compiled`).

A filter is written once, as a :class:`~pipeline.estimation.filter_definition.FilterDefinition`
(its prediction and its covariance's settling after the Joseph update, formulas on one seed's
:class:`KernelArrays`). Its compiled form is that definition compiled: the prediction as it is
(``numba.njit(inline="always")``, :func:`~pipeline.estimation.kernel_formulas.compiled`), the
update as :func:`~pipeline.estimation.kernel_formulas.joseph_update` followed by the settling.
Nothing here is written per filter.

The engine's step loop calls one prediction and one update, :data:`predict` and :data:`update`,
which pick a definition by its code (its position in the tuple the dispatchers were made for,
:func:`dispatchers`). numba caches a function on disk only when it takes no function
arguments, so the loop cannot take the kernels as arguments; the dispatchers are made from the
definitions instead: a chain of compiled closures, one test of the code each, inlined into the
loop. :data:`BUILT_IN` are the filters shipped with the engine; the step loop compiled with their
dispatchers is cached on disk (the filters' modules are
among :data:`pipeline.COMPILED_MODULES`, so an edit of one starts a fresh cache); a filter
defined in another module gets a step loop of its own, compiled once and cached on disk under
a key of its definitions' code (:func:`pipeline.sim.epuck.compiled_step.advance_for`).

The kernels allocate nothing, so the engine's step loop runs without numba's runtime (NRT), and
follow numpy's floating-point error model; numpy runs the same formulas on every seed at once
(:class:`~pipeline.estimation.filter_definition.DefinedFilter`), so both agree to the bit.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba

from ..numba_cache import use_numba_cache
from .batched import Array, BatchEstimator, EstimatorModel
from .filter_definition import (
    MODEL_AXLE,
    MODEL_CALIBRATING_VARIANCE,
    MODEL_HEADING_VARIANCE,
    MODEL_WHEEL_VARIANCE,
    DefinedFilter,
    FilterDefinition,
    KernelArrays,
    model_array,
)
from .kernel_formulas import compiled, joseph_update
from .pose_filters import POSE_FILTER
from .registry import ENTRIES, Entry, estimator
from .self_calibrating import SELF_CALIBRATING

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

__all__ = [
    "BUILT_IN",
    "KERNELS",
    "MODEL_AXLE",
    "MODEL_CALIBRATING_VARIANCE",
    "MODEL_HEADING_VARIANCE",
    "MODEL_WHEEL_VARIANCE",
    "EstimatorKernel",
    "KernelArrays",
    "definition_of",
    "definitions_key",
    "dispatchers",
    "kernel_of",
    "model_array",
    "predict",
    "update",
]

#: How the dispatchers and the compiled update are made: inlined into the step loop, not cached
#: themselves (the loop that inlines them is).
_inline = numba.njit(inline="always", error_model="numpy")


@functools.cache
def compiled_predict(definition: FilterDefinition) -> Any:
    """The compiled prediction ``predict(arrays, d_l, d_r)`` of ``definition``."""
    return compiled(definition.predict)


@functools.cache
def compiled_update(definition: FilterDefinition) -> Any:
    """The compiled update ``update(arrays, z, h, H, R) → (ν, S)`` of ``definition``: the
    Joseph update, then the definition's settling of the covariance."""
    joseph, settle = compiled(joseph_update), compiled(definition.settle)

    @_inline
    def update(arrays: KernelArrays, z: float, h: float, H: Array, R: float) -> tuple[float, float]:
        nu, S = joseph(arrays.x, arrays.P, arrays.work, z, h, H, R)
        settle(arrays.P)
        return nu, S

    return update


def _predict_chain(kernels: list[Any], first: int) -> Any:
    """``predict(code, arrays, d_l, d_r)``: kernel ``code − first`` of ``kernels``."""
    head = kernels[0]
    if len(kernels) == 1:

        @_inline
        def last(code: int, arrays: KernelArrays, dl: float, dr: float) -> None:
            head(arrays, dl, dr)

        return last
    rest = _predict_chain(kernels[1:], first + 1)

    @_inline
    def predict(code: int, arrays: KernelArrays, dl: float, dr: float) -> None:
        if code == first:
            head(arrays, dl, dr)
        else:
            rest(code, arrays, dl, dr)

    return predict


def _update_chain(kernels: list[Any], first: int) -> Any:
    """``update(code, arrays, z, h, H, R)``: kernel ``code − first`` of ``kernels``."""
    head = kernels[0]
    if len(kernels) == 1:

        @_inline
        def last(
            code: int, arrays: KernelArrays, z: float, h: float, H: Array, R: float
        ) -> tuple[float, float]:
            return head(arrays, z, h, H, R)  # type: ignore[no-any-return]

        return last
    rest = _update_chain(kernels[1:], first + 1)

    @_inline
    def update(
        code: int, arrays: KernelArrays, z: float, h: float, H: Array, R: float
    ) -> tuple[float, float]:
        if code == first:
            return head(arrays, z, h, H, R)  # type: ignore[no-any-return]
        return rest(code, arrays, z, h, H, R)  # type: ignore[no-any-return]

    return update


@functools.cache
def dispatchers(definitions: tuple[FilterDefinition, ...]) -> tuple[Any, Any]:
    """``(predict, update)`` for ``definitions``: ``predict(code, arrays, d_l, d_r)`` and
    ``update(code, arrays, z, h, H, R) → (ν, S)`` run the definition at position ``code``."""
    return (
        _predict_chain([compiled_predict(d) for d in definitions], 0),
        _update_chain([compiled_update(d) for d in definitions], 0),
    )


def definitions_key(definitions: tuple[FilterDefinition, ...]) -> str:
    """A digest (24 hex digits) of the code of ``definitions``, in order: each one's name and,
    for its prediction and settling, the qualified name and the bytes of the source file. (What
    it cannot see: a helper of another file that is not among
    :data:`pipeline.COMPILED_MODULES`, whose content names the whole cache.)"""
    out = hashlib.sha256()
    for d in definitions:
        out.update(d.name.encode())
        for fn in (d.predict, d.settle):
            out.update(f"{fn.__module__}.{fn.__qualname__}".encode())
            source = inspect.getsourcefile(fn)
            out.update(Path(source).read_bytes() if source else fn.__code__.co_code)
    return out.hexdigest()[:24]


def definition_of(entry: Entry) -> FilterDefinition | None:
    """The definition the compiled engine runs for ``entry``: the one its batched class names
    in its own body (not one it inherits), when that has a compiled form and the entry runs on
    numpy for no declared reason; else None."""
    cls = entry.batched
    if entry.numpy_only or not issubclass(cls, DefinedFilter) or "definition" not in vars(cls):
        return None
    definition = cls.definition
    return definition if definition.compiled else None


#: The definitions the step loop :func:`pipeline.sim.epuck.compiled_step.advance` is compiled for,
#: their codes their positions: the filters of the modules named in
#: :data:`pipeline.COMPILED_MODULES`, so that the cache directory, named by those modules, changes
#: with them. A definition elsewhere (a new module, or a test's) runs on a step loop compiled for
#: it and cached under a key of its own (:func:`pipeline.sim.epuck.compiled_step.advance_for`).
BUILT_IN: tuple[FilterDefinition, ...] = (POSE_FILTER, SELF_CALIBRATING)

#: The dispatchers of :data:`BUILT_IN` (:func:`dispatchers`), which the cached step loop inlines.
predict, update = dispatchers(BUILT_IN)


@dataclass(frozen=True)
class EstimatorKernel:
    """The compiled form of one registered estimator.

    Attributes
    ----------
    estimator
        The batched class it compiles (the registry must still name this class).
    definition
        Its definition.
    definitions
        The definitions of the step loop that runs it (:data:`BUILT_IN`, and its own after them
        when it is not among them).
    """

    estimator: type[BatchEstimator]
    definition: FilterDefinition
    definitions: tuple[FilterDefinition, ...]

    @property
    def name(self) -> str:
        """The condition's name."""
        return self.estimator.name

    @property
    def code(self) -> int:
        """The definition's position in :attr:`definitions` (the dispatchers' code)."""
        return self.definitions.index(self.definition)

    def initial(self, model: EstimatorModel, pose: Array, pose_covariance: Array) -> Any:
        """``(states (S, n), covariance (n, n))`` from the pose prior (the definition's)."""
        return self.definition.initial(model, pose, pose_covariance)

    @property
    def model(self) -> Callable[[EstimatorModel], EstimatorModel]:
        """The estimator's own model from the scenario's (the batched class's)."""
        own: Callable[[EstimatorModel], EstimatorModel] = self.estimator.own_model  # type: ignore[attr-defined]
        return own


def kernel_of(condition: str) -> EstimatorKernel | None:
    """The compiled form of the registered ``condition`` (None without one: see
    :func:`definition_of`).

    Raises
    ------
    ValueError
        For an unknown condition.
    """
    entry = estimator(condition)
    definition = definition_of(entry)
    if definition is None:
        return None
    definitions = BUILT_IN if definition in BUILT_IN else (*BUILT_IN, definition)
    return EstimatorKernel(entry.batched, definition, definitions)


#: Condition name → its compiled kernel, for the registry's own entries (conditions without one
#: run on the numpy implementation).
KERNELS: dict[str, EstimatorKernel] = {
    e.name: k for e in ENTRIES if (k := kernel_of(e.name)) is not None
}
