"""A strict reader for nested TOML tables: every problem becomes an :class:`InputError`."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

from ..errors import InputError

_MISSING: Any = object()
T = TypeVar("T")


class SensorPlacement(NamedTuple):
    """Where a robot's ground sensors are, robot frame: ``forward`` (m, ahead of the axle
    centre) and ``lateral`` (m, one per sensor, left positive)."""

    forward: float
    lateral: tuple[float, ...]


class TableReader:
    """Reads typed fields from one TOML table and remembers which keys were used.

    Parameters
    ----------
    data
        The table.
    source
        The file name, for error messages.
    path
        Dotted path of this table inside the file (``""`` at the top).
    """

    def __init__(self, data: Any, source: str, path: str = "") -> None:
        self.source = source
        self.path = path
        if not isinstance(data, dict):
            raise InputError(source, path or "<top>", f"expected a table, got {_kind(data)}")
        self.data: dict[str, Any] = data
        self.used: set[str] = set()

    # ------------------------------------------------------------------ helpers
    def field(self, key: str) -> str:
        """Dotted path of ``key`` in this table."""
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, message: str) -> InputError:
        """An :class:`InputError` about ``key``."""
        return InputError(self.source, self.field(key), message)

    def has(self, key: str) -> bool:
        """Whether the key is present (marks it used)."""
        if key in self.data:
            self.used.add(key)
            return True
        return False

    def raw(self, key: str, default: Any = _MISSING) -> Any:
        """The raw value, or ``default``; a missing key without default is an error."""
        if key in self.data:
            self.used.add(key)
            return self.data[key]
        if default is _MISSING:
            raise self.error(key, "missing required field")
        return default

    def done(self) -> None:
        """Raise for the first key that no reader asked for (an unknown key)."""
        for key in self.data:
            if key not in self.used:
                raise self.error(key, "unknown field")

    def finish(self, value: T) -> T:
        """``value``, once :meth:`done` found no unknown key: the last step of a table's reader."""
        self.done()
        return value

    # ------------------------------------------------------------------ typed fields
    def number(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        low: float | None = None,
        high: float | None = None,
    ) -> float:
        """A finite float (TOML integers accepted)."""
        value = self.raw(key, default)
        return check_number(
            value,
            self.source,
            self.field(key),
            positive=positive,
            nonnegative=nonnegative,
            low=low,
            high=high,
        )

    def integer(self, key: str, default: Any = _MISSING, *, low: int | None = None) -> int:
        """An integer (not a bool, not a float)."""
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {_kind(value)}")
        if low is not None and value < low:
            raise self.error(key, f"must be at least {low}, got {value}")
        return int(value)

    def string(
        self, key: str, default: Any = _MISSING, *, choices: Sequence[str] | None = None
    ) -> str:
        """A string, optionally one of ``choices``."""
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {_kind(value)}")
        if choices is not None and value not in choices:
            raise self.error(key, f"must be one of {', '.join(choices)}; got {value!r}")
        return value

    def boolean(self, key: str, default: Any = _MISSING) -> bool:
        """A boolean."""
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {_kind(value)}")
        return value

    def numbers(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        length: int | None = None,
        min_length: int = 0,
        positive: bool = False,
        nonnegative: bool = False,
    ) -> tuple[float, ...]:
        """An array of finite numbers, of a given ``length`` when set."""
        value = self.raw(key, default)
        if not isinstance(value, list):
            raise self.error(key, f"expected an array of numbers, got {_kind(value)}")
        if length is not None and len(value) != length:
            raise self.error(key, f"expected {length} numbers, got {len(value)}")
        if len(value) < min_length:
            raise self.error(key, f"expected at least {min_length} numbers, got {len(value)}")
        return tuple(
            check_number(
                v,
                self.source,
                f"{self.field(key)}[{i}]",
                positive=positive,
                nonnegative=nonnegative,
            )
            for i, v in enumerate(value)
        )

    def point(self, key: str, default: Any = _MISSING) -> tuple[float, float]:
        """A point ``[x, y]`` (m)."""
        x, y = self.numbers(key, default, length=2)
        return (x, y)

    def points(self, key: str, *, min_length: int = 1) -> tuple[tuple[float, float], ...]:
        """An array of points ``[[x, y], ...]``."""
        value = self.raw(key)
        if not isinstance(value, list):
            raise self.error(key, f"expected an array of [x, y] points, got {_kind(value)}")
        if len(value) < min_length:
            raise self.error(key, f"expected at least {min_length} points, got {len(value)}")
        sub = TableReader({str(i): v for i, v in enumerate(value)}, self.source, self.field(key))
        out = tuple(sub.point(str(i)) for i in range(len(value)))
        return tuple((p[0], p[1]) for p in out)

    def strings(self, key: str, default: Any = _MISSING, *, min_length: int = 0) -> tuple[str, ...]:
        """An array of strings."""
        value = self.raw(key, default)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(key, "expected an array of strings")
        if len(value) < min_length:
            raise self.error(key, f"expected at least {min_length} entries, got {len(value)}")
        return tuple(value)

    def sensor_placement(self, *, forward: float, lateral: Sequence[float]) -> SensorPlacement:
        """The fields ``sensor_forward`` and ``sensor_lateral`` (at least one sensor) of a
        robot table, ``forward`` and ``lateral`` when absent."""
        return SensorPlacement(
            self.number("sensor_forward", forward),
            self.numbers("sensor_lateral", list(lateral), min_length=1),
        )

    def table(self, key: str, required: bool = False) -> TableReader:
        """A sub-table (empty when absent and not ``required``)."""
        value = self.raw(key, _MISSING if required else {})
        return TableReader(value, self.source, self.field(key))

    def tables(self, key: str, default: Any = _MISSING) -> list[TableReader]:
        """An array of tables (``[[key]]`` in TOML)."""
        value = self.raw(key, default)
        if not isinstance(value, list):
            raise self.error(key, f"expected an array of tables, got {_kind(value)}")
        return [TableReader(v, self.source, f"{self.field(key)}[{i}]") for i, v in enumerate(value)]


def check_number(
    value: Any,
    source: str,
    field: str,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    low: float | None = None,
    high: float | None = None,
) -> float:
    """Validate one number and return it as a float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(source, field, f"expected a number, got {_kind(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(source, field, f"must be finite, got {x}")
    if positive and x <= 0:
        raise InputError(source, field, f"must be positive, got {x:g}")
    if nonnegative and x < 0:
        raise InputError(source, field, f"must not be negative, got {x:g}")
    if low is not None and x < low:
        raise InputError(source, field, f"must be at least {low:g}, got {x:g}")
    if high is not None and x > high:
        raise InputError(source, field, f"must be at most {high:g}, got {x:g}")
    return x


#: How an error names the kind of a value it did not expect; ``bool`` before ``int`` (a
#: boolean is an integer to ``isinstance``).
_KIND_NAMES: tuple[tuple[type, str], ...] = (
    (bool, "a boolean"),
    (int, "an integer"),
    (float, "a number"),
    (str, "a string"),
    (list, "an array"),
    (dict, "a table"),
)


def _kind(value: Any) -> str:
    return next(
        (name for kind, name in _KIND_NAMES if isinstance(value, kind)), type(value).__name__
    )


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; an unreadable file or bad TOML is an :class:`InputError`."""
    source = str(path)
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise InputError(source, "<file>", "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(source, "<file>", f"cannot read: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(source, "<toml>", f"not valid TOML: {exc}") from None


def find_toml(name_or_file: str, directory: Path, what: str) -> Path:
    """A file given by path, or ``directory/NAME.toml`` for a name (``what`` names the kind in
    the error, which lists the names known)."""
    p = Path(name_or_file)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise InputError(name_or_file, "<file>", "no such file")
        return p
    candidate = directory / f"{name_or_file}.toml"
    if candidate.is_file():
        return candidate
    known = ", ".join(sorted(x.stem for x in directory.glob("*.toml"))) or "none"
    raise InputError(name_or_file, "<name>", f"no {what} of that name (known: {known})")
