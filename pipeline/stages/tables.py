"""Reading and writing tables of artifacts (CSV with a Markdown rendering)."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import pandas as pd

from ..artifacts import ArtifactStore, ArtifactWriter
from ..errors import StageError


def table_bytes(df: pd.DataFrame) -> bytes:
    """CSV bytes with a fixed float format, so equal tables give equal files."""
    buf = io.StringIO()
    df.to_csv(buf, index=False, float_format="%.10g", lineterminator="\n")
    return buf.getvalue().encode("utf-8")


def markdown(df: pd.DataFrame, floatfmt: str = ".4g") -> str:
    """A GitHub-flavoured Markdown rendering of a table."""
    return str(df.to_markdown(index=False, floatfmt=floatfmt)) + "\n"


def write_table(writer: ArtifactWriter, name: str, df: pd.DataFrame) -> None:
    """Write ``name.csv`` and ``name.md`` into an artifact."""
    writer.write_bytes(f"{name}.csv", table_bytes(df))
    writer.write_text(f"{name}.md", markdown(df))


def read_table(path: Path) -> pd.DataFrame:
    """Read a CSV table of an artifact."""
    try:
        return pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise StageError(f"{path}: cannot read table: {exc}") from None


def read_optional_table(path: Path) -> pd.DataFrame | None:
    """Read a CSV table of an artifact that the stage writes only in some cases (None when
    this artifact has none)."""
    return read_table(path) if path.is_file() else None


def read_artifact_json(
    store: ArtifactStore, stage: str, name: str, key: str, file: str
) -> dict[str, Any]:
    """Read the JSON file ``file`` of the artifact ``key`` of ``stage`` for ``name``.

    Raises
    ------
    OSError, ValueError
        When the file is missing or is not JSON (the caller says which artifact it was).
    """
    path = store.directory(stage, name, key) / file
    value: dict[str, Any] = json.loads(path.read_text())
    return value


def table_path(
    store: ArtifactStore, stage: str, name: str, key: str, table: str, *, tables: tuple[str, ...]
) -> Path:
    """The CSV file of table ``table`` of the artifact ``key`` of ``stage`` for ``name``.

    Raises
    ------
    ValueError
        Unless ``table`` is one of ``tables``, the stems the stage writes.
    """
    if table not in tables:
        raise ValueError(f"{stage} writes no table {table!r} (one of {', '.join(tables)})")
    return store.directory(stage, name, key) / f"{table}.csv"
