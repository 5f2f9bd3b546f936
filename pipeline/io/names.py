"""Names of scenario, sweep and dataset files, and the files of a directory.

A file's ``name`` (default: the file's stem) becomes a directory of the results, so it is
restricted to letters, digits, ``-``, ``_`` and ``.``. The scenario, sweep and dataset parsers
validate it with :func:`read_name`; :func:`list_toml` lists the files that
:func:`pipeline.io.reader.find_toml` resolves names in.
"""

from __future__ import annotations

from pathlib import Path

from .reader import TableReader

#: What a valid name is made of (the error message of an invalid one).
NAME_RULE = "use letters, digits, '-', '_' or '.' only"


def valid_name(name: str) -> bool:
    """Whether ``name`` is non-empty and made of letters, digits, ``-``, ``_`` and ``.`` only."""
    return bool(name) and all(ch.isalnum() or ch in "-_." for ch in name)


def read_name(top: TableReader, default: str) -> str:
    """The top-level ``name`` field of a file (``default`` when absent), validated.

    Raises
    ------
    InputError
        ``FILE: name: use letters, digits, '-', '_' or '.' only`` for an invalid name.
    """
    name = top.string("name", default)
    if not valid_name(name):
        raise top.error("name", NAME_RULE)
    return name


def list_toml(directory: Path) -> list[Path]:
    """The ``*.toml`` files of ``directory``, sorted by name (none for a missing directory)."""
    return sorted(directory.glob("*.toml"))
