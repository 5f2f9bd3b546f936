"""Modes written by a user, compiled for the costate route, and their on-disk cache key.

The costate route of :mod:`pipeline.switching.adjoint` (work linear in the number of modes) runs
compiled code. Two kinds of user mode reach it:

* a family written for the compiler (:class:`pipeline.switching.kernels.CompiledMode` with a
  ``@numba.njit`` kernel of the signature of :mod:`pipeline.switching.kernels`): its cost kernel
  is :func:`pipeline.switching.adjoint.build_cost_kernel` of that kernel;
* plain Python callables, ``Mode(f, jac, hess)``: :func:`python_family` hands each callable to
  ``numba.njit`` and joins them into one family kernel that picks mode k by its parameter row
  ``(k,)``. Where numba does not accept them (it compiles a subset of Python and NumPy: see its
  documentation), :func:`python_family` says so once in a :class:`UserModeWarning` and returns
  None, and the modes take the forward-sensitivity route of :mod:`pipeline.switching.cost`
  (O(m²) states per evaluation, O(m³) work with the Hessian).

Either cost kernel is cached on disk as the built-in ones are, under a key
(:func:`cache_key`): a digest of the code the compiled kernel depends on, the bytecode, constants,
closure cells and referenced globals of every function involved (followed through functions and
compiled functions), the bytes of their source files, and this module's and the core modules'
sources. An edit of a mode's source file, of a closure value, or of the core starts a fresh entry.
What the key cannot see, like numba's own cache: a change in a module the mode's functions reach
only through an object other than a function, compiled function, array or number.

Every function compiled for a family is named with its key (:func:`family_tag`), so that two
families cached by two processes never share a compiled symbol (:func:`_tagged` says why).
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import types
import uuid
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Literal

import numba
import numpy as np
from numba.core import ir
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, register_pass
from numba.core.registry import CPUDispatcher
from numba.core.untyped_passes import InlineInlinables
from numpy.typing import NDArray

from ..numba_cache import use_numba_cache
from . import adjoint, compiled_linalg, forward_pass, kernels
from .modes import Mode

use_numba_cache()  # before the first cached compiled function (pipeline.numba_cache)

Array = NDArray[np.float64]


class UserModeWarning(UserWarning):
    """Modes written as Python callables that numba did not compile: they take the forward route."""


class Uncacheable(ValueError):
    """An object in a mode's code that the cache key cannot describe."""


@functools.cache
def _file_digest(path: str) -> bytes:
    """SHA-256 of a source file's bytes (empty for code without a readable file)."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).digest()
    except OSError:
        return b""


def _code_names(code: types.CodeType) -> set[str]:
    """Global names a code object and the code objects nested in it refer to."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
    return names


def _code_bytes(code: types.CodeType, out: Any) -> None:
    """The bytecode, constants and names of ``code`` (and the code nested in it) into ``out``."""
    out.update(code.co_code)
    out.update(repr(code.co_names).encode())
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            _code_bytes(const, out)
        else:
            out.update(repr(const).encode())


def _describe(obj: Any, out: Any, seen: set[int]) -> None:
    """What the compiled code of ``obj`` depends on, into the hash ``out``; see the module."""
    if isinstance(obj, CPUDispatcher):
        obj = obj.py_func
    if isinstance(obj, types.FunctionType):
        out.update(f"function {obj.__module__}.{obj.__qualname__}".encode())
        if id(obj) in seen:
            return
        seen.add(id(obj))
        code = obj.__code__
        _code_bytes(code, out)
        out.update(_file_digest(code.co_filename))
        out.update(repr(obj.__defaults__).encode())
        for cell in obj.__closure__ or ():
            _describe(cell.cell_contents, out, seen)
        for name in sorted(_code_names(code)):
            if name in obj.__globals__:
                out.update(name.encode())
                _describe_global(obj.__globals__[name], out, seen)
    elif isinstance(obj, np.ndarray):
        out.update(f"array {obj.dtype.str} {obj.shape}".encode())
        out.update(np.ascontiguousarray(obj).tobytes())
    elif obj is None or isinstance(obj, bool | int | float | complex | str | bytes | np.generic):
        out.update(f"{type(obj).__name__} {obj!r}".encode())
    elif isinstance(obj, tuple | list):
        out.update(f"{type(obj).__name__} {len(obj)}".encode())
        for item in obj:
            _describe(item, out, seen)
    else:
        raise Uncacheable(f"cannot describe {type(obj).__name__} {obj!r:.60}")


def _describe_global(obj: Any, out: Any, seen: set[int]) -> None:
    """A global a function refers to: a module by name, anything else as :func:`_describe`
    (what it cannot describe, by its type: numba freezes only functions, arrays and numbers)."""
    if isinstance(obj, types.ModuleType):
        out.update(f"module {obj.__name__}".encode())
        return
    try:
        _describe(obj, out, seen)
    except Uncacheable:
        out.update(f"object {type(obj).__module__}.{type(obj).__qualname__}".encode())


#: The modules whose code every user cost kernel compiles (with this one): part of every key.
_CORE_SOURCES = (
    *(
        str(inspect.getfile(module))
        for module in (adjoint, forward_pass, compiled_linalg, kernels, Mode)
    ),
    __file__,
)


def cache_key(parts: Sequence[Any]) -> str | None:
    """The on-disk cache key (32 hex digits) of a cost kernel built from ``parts`` (functions,
    compiled functions, arrays, numbers), or None when one of them cannot be described."""
    out = hashlib.sha256()
    for path in _CORE_SOURCES:
        out.update(_file_digest(path))
    out.update(numba.__version__.encode())
    try:
        for part in parts:
            _describe(part, out, set())
    except Uncacheable:
        return None
    return out.hexdigest()[:32]


@numba.njit(inline="always")
def _vector_into(value: Any, out: Array) -> None:
    """``out[i] = value[i]``."""
    for i in range(out.shape[0]):
        out[i] = value[i]


@numba.njit(inline="always")
def _matrix_into(value: Any, out: Array) -> None:
    """``out[i, j] = value[i, j]``."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = value[i, j]


@numba.njit(inline="always")
def _tensor_into(value: Any, out: Array) -> None:
    """``out[i, j, k] = value[i, j, k]``."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            for k in range(out.shape[2]):
                out[i, j, k] = value[i, j, k]


#: numba's IR constructor of a tuple expression (untyped).
build_tuple: Any = ir.Expr.build_tuple
#: numba's nopython pipeline (untyped).
nopython_pipeline: Any = DefaultPassBuilder.define_nopython_pipeline


@register_pass(mutates_CFG=False, analysis_only=False)  # type: ignore[no-untyped-call]
class ArrayLiteralsAsTuples(FunctionPass):
    """Build the list literals that only feed ``np.array`` (``np.array([[a, b], [c, d]])``) as
    tuples: the same array, without a heap-allocated list per row (numba builds a nested list
    literal item by item; a Jacobian of 2 × 2 so built takes about 7 times as long as the one
    built from tuples). Where the list form compiles, numba's ``np.array`` gives the same
    values, dtype and shape for the tuple form (both unify the items' types)."""

    _name = "array_literals_as_tuples"

    def __init__(self) -> None:
        FunctionPass.__init__(self)  # type: ignore[no-untyped-call]

    def run_pass(self, state: Any) -> bool:
        """Rewrite the function's IR in place; whether anything changed."""
        assigns: dict[str, Any] = {}  # a name's one assignment (None for a name assigned twice)
        uses: dict[str, int] = {}
        for block in state.func_ir.blocks.values():
            for stmt in block.body:
                used = stmt.list_vars()
                if isinstance(stmt, ir.Assign):
                    name = stmt.target.name
                    assigns[name] = None if name in assigns else stmt
                    used = [var for var in used if var is not stmt.target]
                for var in used:
                    uses[var.name] = uses.get(var.name, 0) + 1

        def value_of(var: Any) -> Any:
            assign = assigns.get(var.name)
            return None if assign is None else assign.value

        def is_np_array(var: Any) -> bool:
            value = value_of(var)
            if isinstance(value, ir.Global | ir.FreeVar):
                return value.value is np.array
            if isinstance(value, ir.Expr) and value.op == "getattr" and value.attr == "array":
                module = value_of(value.value)
                return isinstance(module, ir.Global | ir.FreeVar) and module.value is np
            return False

        values = [assign.value for assign in assigns.values() if assign is not None]
        rows = [
            value.args[0]
            for value in values
            if isinstance(value, ir.Expr) and value.op == "call" and value.args
            if is_np_array(value.func)
        ]
        changed = False
        while rows:  # a list literal assigned once and used once, where np.array takes it
            var = rows.pop()
            value = value_of(var)
            if not (isinstance(value, ir.Expr) and value.op == "build_list"):
                continue
            if uses.get(var.name, 0) != 1:
                continue
            assigns[var.name].value = build_tuple(value.items, value.loc)
            rows.extend(value.items)
            changed = True
        return changed


class _UserModeCompiler(CompilerBase):
    """numba's nopython pipeline with :class:`ArrayLiteralsAsTuples` after inlining."""

    def define_pipelines(self) -> list[Any]:
        pm = nopython_pipeline(self.state)
        pm.add_pass_after(ArrayLiteralsAsTuples, InlineInlinables)
        pm.finalize()
        return [pm]


def family_tag(key: str | None) -> str:
    """Suffix of a family's compiled names: its cache key, else a unique token (:func:`_tagged`)."""
    return key if key is not None else uuid.uuid4().hex


def _tagged(fn: Callable[..., Any], tag: str) -> types.FunctionType:
    """A copy of ``fn`` (the same code, globals, defaults and closure) named ``QUALNAME_TAG``.

    numba names a compiled symbol by module, qualified name and a counter of the compiling
    process: two families of one factory (closures of one ``lambda``), each cached by its own
    process, would share symbols, and a process loading both would run the first for both."""
    if not isinstance(fn, types.FunctionType):
        raise TypeError(f"not a Python function: {fn!r:.60}")
    copy = types.FunctionType(
        fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__
    )
    copy.__qualname__ = f"{fn.__qualname__}_{tag}"
    copy.__kwdefaults__ = fn.__kwdefaults__
    copy.__module__ = fn.__module__
    return copy


def _jit(fn: Callable[..., Any], tag: str) -> Any:
    """``fn`` compiled by numba (lazily: at the first call of the cost kernel) under its tagged
    name (:func:`_tagged`), its array literals built from tuples
    (:class:`ArrayLiteralsAsTuples`); a compiled function as it is."""
    if isinstance(fn, CPUDispatcher):
        return fn
    if not isinstance(fn, types.FunctionType):
        return numba.njit(fn, pipeline_class=_UserModeCompiler)
    return numba.njit(_tagged(fn, tag), pipeline_class=_UserModeCompiler)


def _mode_kernel(mode: Mode, tag: str) -> Any:
    """One mode's field, Jacobian and second derivative as ``kernel(k, x, order, f, A, H)``
    (k unused: the signature of :func:`_pick`), its functions named with the family's ``tag``."""
    field, jac, hess = _jit(mode.f, tag), _jit(mode.jac, tag), _jit(mode.hess, tag)

    def kernel(k: int, x: Array, order: int, f: Array, A: Array, H: Array) -> None:
        _vector_into(field(x), f)
        if order >= 1:
            _matrix_into(jac(x), A)
        if order >= 2:
            _tensor_into(hess(x), H)

    return numba.njit(inline="always")(_tagged(kernel, tag))


#: Families of at most this many modes have their bisection and kernel wrapper inlined where
#: the cost kernel calls them (a call of the wrapper, through the bisection, took 94 ns against
#: 53 ns inlined for the fishing field and Jacobian); larger families keep the calls, so that
#: each call site does not compile every mode's code.
INLINE_MODES = 8

#: numba's ``inline`` option.
Inline = Literal["never", "always"]


def _pick(kernels: Sequence[Any], first: int, tag: str, inline: Inline = "never") -> Any:
    """``pick(k, x, order, f, A, H)``: mode k's kernel among ``kernels`` (modes ``first``,
    ``first + 1``, …), by bisection (depth log₂ m), compiled with numba's ``inline``, named with
    the family's ``tag``."""
    if len(kernels) == 1:
        return kernels[0]
    half = len(kernels) // 2
    low = _pick(kernels[:half], first, tag, inline)
    high = _pick(kernels[half:], first + half, tag, inline)
    split = first + half

    def pick(k: int, x: Array, order: int, f: Array, A: Array, H: Array) -> None:
        if k < split:
            low(k, x, order, f, A, H)
        else:
            high(k, x, order, f, A, H)

    return numba.njit(inline=inline)(_tagged(pick, tag))


def python_field(modes: Sequence[Mode], tag: str) -> Any:
    """The family kernel ``field(p, x, order, f, A, H)`` of the modes' callables, mode k for the
    parameter row ``(k,)`` (see :mod:`pipeline.switching.kernels` for the signature); every
    compiled function is named with the family's ``tag`` (:func:`family_tag`)."""
    inline: Inline = "always" if len(modes) <= INLINE_MODES else "never"
    pick = _pick([_mode_kernel(mode, tag) for mode in modes], 0, tag, inline)

    def field(p: Array, x: Array, order: int, f: Array, A: Array, H: Array) -> None:
        pick(int(p[0]), x, order, f, A, H)

    return numba.njit(inline=inline)(_tagged(field, tag))


def user_cost_kernel(kernel: Any, parts: Sequence[Any]) -> Any:
    """:func:`pipeline.switching.adjoint.build_cost_kernel` of a family kernel, cached on disk
    under :func:`cache_key` of ``parts`` (compiled once per process where it has none)."""
    key = cache_key(parts)
    if key is None:
        warnings.warn(
            "the modes' code refers to an object the cache key cannot describe: their cost "
            "kernel is compiled in every process, not cached on disk",
            UserModeWarning,
            stacklevel=3,
        )
    return adjoint.build_cost_kernel(kernel, key)


def compile_check(kernel: Any, table: Array, n: int) -> str | None:
    """Compile (or load from the cache) the cost ``kernel`` for the argument types of an
    evaluation of n states, on a schedule of one zero-length segment (nothing is integrated,
    no mode is called); the first line of the error if it does not compile, else None."""
    x0, W, rt, rx = np.zeros(n), np.zeros((n, n)), np.zeros(1), np.zeros((1, n))
    try:
        kernel(table, np.zeros(1, np.int64), x0, np.zeros(2), W, rt, rx, 1, 2)
    except Exception as err:  # numba's errors, and what a mode raises while it is typed
        lines = str(err).strip().splitlines()
        return f"{type(err).__name__}: {lines[0] if lines else ''}"
    return None


@functools.lru_cache(maxsize=32)
def python_family(modes: tuple[Mode, ...], n: int) -> tuple[Any, Array] | None:
    """(cost kernel, parameter table) of Python modes of n states compiled by numba, or None
    (with one :class:`UserModeWarning`) where numba does not accept them. Kept per modes (modes
    compare by their callables), so an optimization compiles once."""
    table = np.arange(len(modes), dtype=float).reshape(-1, 1)
    parts = [(mode.f, mode.jac, mode.hess) for mode in modes]
    kernel = user_cost_kernel(python_field(modes, family_tag(cache_key(parts))), parts)
    error = compile_check(kernel, table, n)
    if error is not None:
        warnings.warn(
            f"numba did not compile the modes' callables ({error}); they take the "
            "forward-sensitivity route, O(m²) work per evaluation",
            UserModeWarning,
            stacklevel=4,
        )
        return None
    return kernel, table
