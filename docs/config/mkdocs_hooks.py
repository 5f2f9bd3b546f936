"""mkdocs hooks of the documentation site (``hooks:`` in docs/config/mkdocs.yml).

A page line ``<!-- reference: KIND -->`` (KIND: scenario, sweep, dataset) is replaced by the
reference tables of that kind of input file, generated from the spec dataclasses the file
readers take their defaults from (:func:`pipeline.io.field_reference.render`), so the tables
cannot drift from the parsers.
"""

from __future__ import annotations

from typing import Any

from pipeline.io.field_reference import expand_references


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    """mkdocs hook: expand the reference markers of a page."""
    return expand_references(markdown)
