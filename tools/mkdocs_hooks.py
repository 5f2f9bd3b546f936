"""mkdocs hooks of the documentation site (``hooks:`` in mkdocs.yml).

A page line ``<!-- reference: KIND -->`` (KIND: scenario, sweep, dataset) is replaced by the
reference tables of that kind of input file, generated from the spec dataclasses the file
readers take their defaults from (:func:`pipeline.io.field_reference.render`), so the tables
cannot drift from the parsers.
"""

from __future__ import annotations

import re
from typing import Any

from pipeline.io.field_reference import REFERENCES, render

MARKER = re.compile(r"^<!-- reference: ([a-z]+) -->$", re.MULTILINE)


def expand_references(markdown: str) -> str:
    """``markdown`` with every reference marker replaced by its tables."""

    def one(match: re.Match[str]) -> str:
        kind = match.group(1)
        if kind not in REFERENCES:
            raise ValueError(f"unknown reference {kind!r} (known: {', '.join(REFERENCES)})")
        return render(kind)

    return MARKER.sub(one, markdown)


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    """mkdocs hook: expand the reference markers of a page."""
    return expand_references(markdown)
