"""The documentation's results pages (``beamtrack report --docs OUT``): ``OUT/index.md`` and one
page per section, made from a stored report artifact.

A page is a template (``pages/NAME.md``, jinja2 with undefined names an error) rendered over the
tables that belong to its section: the report artifact's tables (read back from its CSV files)
and a few tables made from the manifests of the artifacts the report was made from (the claims
stage's parameters, the planning times, the replay's goals: :mod:`.page_extras`). The prose
reaches a number only through a table cell and a filter of :mod:`.quoting`, which records the
cell it came from, so no number of the prose is typed by hand; sentences that compare results
are chosen by the template from the numbers. Each page then lists its tables (Markdown, with the
CSV beside it in ``OUT/data/``) and figures (copied to ``OUT/figures/``) that the template did
not place itself. A section without its artifacts gets a page of one line naming the command
that makes them.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd

from ...artifacts import ArtifactStore
from ...errors import StageError
from ..tables import markdown, read_table, table_bytes
from .page_specs import PAGES, PageSpec
from .quoting import PageError, Quote, Quotes, TableView, filters

#: The templates, one per page (``NAME.md``).
TEMPLATES = Path(__file__).with_name("pages")
#: Where a page's tables (CSV) and figures (PNG) go, under the output directory.
DATA_DIR = "data"
FIGURES_DIR = "figures"


@dataclass
class Page:
    """A rendered page: its Markdown, the tables and figures it shows, the quotes of its prose
    and, for a section without results, the hint instead."""

    spec: PageSpec
    text: str
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)
    quotes: list[Quote] = field(default_factory=list)
    missing: str | None = None


@dataclass(frozen=True)
class ReportArtifact:
    """A stored report: its directory, key and the artifacts it was made from."""

    store: ArtifactStore
    directory: Path
    key: str
    inputs: dict[str, str]

    @property
    def tables(self) -> list[str]:
        """The names of its tables (``NAME.csv``), sorted."""
        return sorted(p.stem for p in self.directory.glob("*.csv"))

    @property
    def figures(self) -> list[str]:
        """The file names of its figures, sorted."""
        return sorted(p.name for p in (self.directory / FIGURES_DIR).glob("*.png"))

    def table(self, name: str) -> pd.DataFrame:
        return read_table(self.directory / f"{name}.csv")


def report_artifact(store: ArtifactStore, directory: Path) -> ReportArtifact:
    """The report artifact stored in ``directory`` (``results/report/GROUP/KEY``)."""
    group, key = directory.parent.name, directory.name
    manifest = store.manifest("report", group, key)
    return ReportArtifact(store, directory, key, dict(manifest.get("inputs", {})))


def environment() -> jinja2.Environment:
    """The templates' environment: undefined names are errors, blocks trim their lines."""
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
        extensions=["jinja2.ext.do"],
    )


def render_page(spec: PageSpec, report: ReportArtifact, out: str) -> Page:
    """Render one page from ``report`` (``out`` names the output directory in the hint)."""
    names = set(report.tables)
    if not spec.required(names):
        hint = (
            f"No results for this section yet: run `{spec.hint}`, "
            f"then `beamtrack report --docs {out}`."
        )
        return Page(spec, f"# {spec.title}\n\n{hint}\n", missing=hint)
    tables = {n: report.table(n) for n in sorted(names) if spec.owns_table(n)}
    if spec.extra is not None:
        tables.update(spec.extra(report.store, report.inputs))
    figures = [f for f in report.figures if spec.owns_figure(f)]
    quotes = Quotes()
    placed: list[str] = []
    placed_figures: list[str] = []

    def table(name: str) -> str:
        if name not in tables:
            return ""
        placed.append(name)
        return _table_markdown(name, tables[name])

    def figure(name: str, caption: str = "") -> str:
        if name not in figures:
            return ""
        placed_figures.append(name)
        return f"![{caption or name}]({FIGURES_DIR}/{name})\n"

    env = environment()
    env.filters.update(filters(quotes))
    views = {n: TableView(n, df) for n, df in tables.items()}
    context: dict[str, Any] = {
        "t": _Tables(views),
        "table": table,
        "figure": figure,
        "figures": figures,
        "ratio": quotes.ratio,
        "key": report.key,
    }
    try:
        body = env.get_template(f"{spec.name}.md").render(context)
    except (PageError, jinja2.TemplateError) as exc:
        raise StageError(f"{TEMPLATES / spec.name}.md: {exc}") from None
    rest_tables = [n for n in tables if n not in placed]
    rest_figures = [f for f in figures if f not in placed_figures]
    lines = [body.rstrip(), ""]
    if rest_tables:
        lines += ["## All tables of this section", ""]
        for n in rest_tables:
            lines += [f"### `{n}`", "", _table_markdown(n, tables[n])]
    if rest_figures:
        lines += ["## All figures of this section", ""]
        lines += [f"![{f}]({FIGURES_DIR}/{f})\n" for f in rest_figures]
    return Page(spec, "\n".join(lines).rstrip() + "\n", tables, figures, quotes.items)


class _Tables:
    """``t.NAME`` in a template: the page's table NAME, or an empty table when the section's
    artifacts did not write it (so that ``{% if t.NAME %}`` guards optional tables)."""

    def __init__(self, views: dict[str, TableView]) -> None:
        self._views = views

    def __getattr__(self, name: str) -> TableView:
        if name.startswith("__"):
            raise AttributeError(name)
        return self._views.get(name, TableView(name, pd.DataFrame()))

    def __getitem__(self, name: str) -> TableView:
        return self.__getattr__(name)

    def named(self, prefix: str = "", suffix: str = "") -> list[str]:
        """The names of the page's tables starting with ``prefix`` and ending with ``suffix``,
        sorted."""
        return sorted(n for n in self._views if n.startswith(prefix) and n.endswith(suffix))


def _table_markdown(name: str, df: pd.DataFrame) -> str:
    return f"{markdown(df)}\n([CSV]({DATA_DIR}/{name}.csv))\n"


def render_pages(report: ReportArtifact, out: str) -> list[Page]:
    """Every page of :data:`PAGES` from ``report``."""
    return [render_page(spec, report, out) for spec in PAGES]


def index_text(pages: list[Page], report: ReportArtifact) -> str:
    """``index.md``: what the pages are made from, and one line per page."""
    rel = f"report/{report.directory.parent.name}/{report.key}"
    lines = [
        "# Results",
        "",
        "These pages are generated by `beamtrack report --docs` from the results directory "
        f"(report artifact `{rel}`): every table is read from a stored artifact and every "
        "number of the text is filled from a table shown on its page. `make reproduce` makes "
        "the results.",
        "",
    ]
    for p in pages:
        state = f" (not run: `{p.spec.hint}`)" if p.missing else ""
        lines.append(f"- [{p.spec.title}]({p.spec.name}.md){state}")
    return "\n".join(lines) + "\n"


def write_docs(report: ReportArtifact, out: Path) -> list[Page]:
    """Write ``out/index.md``, one page per section, each page's tables as CSV under
    ``out/data/`` and its figures under ``out/figures/`` (copied from the report artifact)."""
    pages = render_pages(report, str(out))
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / DATA_DIR).mkdir(exist_ok=True)
        (out / FIGURES_DIR).mkdir(exist_ok=True)
        for p in pages:
            (out / f"{p.spec.name}.md").write_text(p.text)
            for name, df in p.tables.items():
                (out / DATA_DIR / f"{name}.csv").write_bytes(table_bytes(df))
            for f in p.figures:
                shutil.copyfile(report.directory / FIGURES_DIR / f, out / FIGURES_DIR / f)
        (out / "index.md").write_text(index_text(pages, report))
    except OSError as exc:
        raise StageError(f"cannot write to {out}: {exc.strerror or exc}") from None
    return pages
