"""Every code example of the README and of the documentation runs (the tutorials have their own
tests): fenced python blocks are executed and console blocks run (see :mod:`.pages`)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pipeline.io.field_reference import MARKER, expand_references

from .pages import DOCS, ROOT, Block, blocks, run_page

#: Pages whose code is run here: the README and every hand-written page (the results pages
#: are generated from results/ and not committed; the tutorials run in test_tutorials.py).
PAGES = sorted(
    p
    for p in [ROOT / "README.md", *DOCS.rglob("*.md")]
    if "results" not in p.relative_to(ROOT).parts and "tutorials" not in p.parts
)


#: Pages whose examples compile a new family of modes on first use (minutes on a busy machine):
#: run by ``make test-slow``.
COMPILING = {"docs/guide/user-modes.md"}


def _page_id(p: Path) -> str:
    return str(p.relative_to(ROOT))


def _param(p: Path) -> object:
    marks = [pytest.mark.slow] if _page_id(p) in COMPILING else []
    return pytest.param(p, id=_page_id(p), marks=marks)


@pytest.mark.parametrize("page", [_param(p) for p in PAGES])
def test_the_examples_of_a_page_run(
    page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run_page(page, tmp_path, monkeypatch)


def test_the_pages_have_examples() -> None:
    """The README and the library pages show runnable code (so the test above tests some)."""
    ran = {_page_id(p): [b.lang for b in blocks(p.read_text())] for p in PAGES}
    assert "python" in ran["README.md"]
    assert "python" in ran["docs/guide/filtering.md"]
    assert "python" in ran["docs/guide/switching.md"]
    assert "console" in ran["docs/guide/sweeps.md"]
    assert COMPILING <= set(ran)  # the slow pages are pages with examples


def test_a_broken_example_fails(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    page = tmp_path / "page.md"
    page.write_text(
        "Text.\n\n```python\nfrom pipeline.estimation import beam_update\n"
        "beam_update([0, 0], [[1, 0], [0, 1]], [1, 0, 0], 1e-4)\n```\n"
    )
    with pytest.raises(TypeError):
        run_page(page, tmp_path / "run", monkeypatch)


def test_a_console_block_checks_its_output(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "run").mkdir()
    page = tmp_path / "page.md"
    page.write_text("```console\n$ beamtrack scenario list\nno-such-scenario\n```\n")
    with pytest.raises(AssertionError, match="did not print"):
        run_page(page, tmp_path / "run", monkeypatch)


def test_blocks_are_found_inside_lists() -> None:
    text = "- item\n\n    ```python\n    x = 1\n    ```\n\n```sh\nmake test\n```\n"
    assert blocks(text) == [Block("python", "", "x = 1\n", 3), Block("sh", "", "make test\n", 7)]


def test_every_reference_marker_names_a_reference() -> None:
    kinds = set()
    for page in PAGES:
        kinds |= {m.group(1) for m in MARKER.finditer(page.read_text())}
        expanded = expand_references(page.read_text())
        assert MARKER.search(expanded) is None, page
    assert kinds == {"scenario", "sweep", "dataset"}


#: A Markdown link's target: ``[text](target)``.
LINK = re.compile(r"\]\(([^)\s#]+)")


def test_no_page_cites_files_outside_the_project() -> None:
    """Every relative link of a page stays inside the repository, and no page names the
    directory of sources beside it."""
    for page in PAGES:
        text = page.read_text()
        assert "../shared" not in text and "shared/" not in text, page
        for target in LINK.findall(text):
            if "://" in target or target.startswith("mailto:"):
                continue
            resolved = (page.parent / target).resolve()
            assert resolved.is_relative_to(ROOT), (page, target)
