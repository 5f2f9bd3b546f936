"""Per-field documentation of the input files: unit and meaning beside each default.

The spec dataclasses (:mod:`pipeline.specs`, :mod:`pipeline.replay.dataset_spec`,
:mod:`pipeline.replay.estimator_spec`) declare their fields with :func:`documented`, so a
field's default (which the file readers take from the dataclass), its unit and its meaning sit
in one place. Keys of a file that are no field of
a dataclass (a beam's coefficients, the ``[initial]`` table, a sweep file's keys) are
declared as :class:`FieldDoc` rows beside the reader that reads them. The reference tables of
the documentation are generated from both (:mod:`pipeline.io.field_reference`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple, TypeVar

T = TypeVar("T")

#: Keys of a dataclass field's ``metadata`` mapping.
UNIT, MEANING, SHOWN = "unit", "meaning", "shown"


def documented(default: T, unit: str, meaning: str, *, shown: str = "") -> T:
    """A dataclass field with a ``default``, its ``unit`` (``""``: dimensionless or not a
    quantity) and its ``meaning`` in one sentence.

    ``shown`` replaces the default in the documentation where the file readers resolve the
    default from other fields (e.g. "the duration"); the dataclass keeps ``default``.
    """
    meta = {UNIT: unit, MEANING: meaning, SHOWN: shown}
    return dataclasses.field(default=default, metadata=meta)


def required(unit: str, meaning: str) -> Any:
    """A dataclass field without a default (the file must give it), with its unit and meaning."""
    return dataclasses.field(metadata={UNIT: unit, MEANING: meaning, SHOWN: "required"})


class FieldDoc(NamedTuple):
    """One key of an input file that is no dataclass field: its name, type, unit, the default
    as the documentation shows it, and its meaning."""

    key: str
    type: str
    unit: str
    default: str
    meaning: str
