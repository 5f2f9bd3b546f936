"""The report's Markdown: the sections' text, tables and figure links (``report.md`` in the
artifact), the artifact's files, and ``results/report.md`` with its links into the artifact."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from ...artifacts import ArtifactStore, ArtifactWriter, atomic_write_bytes
from ...artifacts.store import remove_stale_temporaries
from ..context import StageContext
from ..tables import markdown, write_table
from .section import Section

#: The report's file name, in its artifact and (as the index) at the results directory's top.
REPORT_FILE = "report.md"


def index_path(store: ArtifactStore) -> Path:
    """``results/report.md``: the newest report, with links into its artifact."""
    return store.root / REPORT_FILE


def write_sections(writer: ArtifactWriter, sections: list[Section]) -> None:
    """Write every section's tables (CSV and Markdown), its figures (``figures/NAME``, then
    closed) and ``report.md``."""
    for sec in sections:
        for tname, df in sec.tables.items():
            write_table(writer, tname, df)
        for fname, fig in sec.figures.items():
            writer.write_figure(f"figures/{fname}", fig)
            plt.close(fig)
    writer.write_text(REPORT_FILE, render(sections, prefix=""))


def render(sections: list[Section], prefix: str) -> str:
    """The report's Markdown; links are relative to ``prefix``."""
    lines = ["# beamtrack report", ""]
    for sec in sections:
        lines += [f"## {sec.title}", ""]
        lines += [*sec.text, ""]
        for tname, df in sec.tables.items():
            lines += [f"Table `{tname}` ([CSV]({prefix}{tname}.csv)):", "", markdown(df)]
        for fname in sec.figures:
            lines += [f"![{fname}]({prefix}figures/{fname})", ""]
    return "\n".join(lines)


def write_index(ctx: StageContext, artifact: Path) -> None:
    """Write ``results/report.md``: the artifact's report with links into the artifact."""
    rel = artifact.relative_to(ctx.store.root).as_posix() + "/"
    text = (artifact / REPORT_FILE).read_text()
    text = text.replace("](figures/", f"]({rel}figures/")
    text = _relink_tables(text, rel)
    remove_stale_temporaries(ctx.store.root)
    atomic_write_bytes(index_path(ctx.store), text.encode("utf-8"))


def _relink_tables(text: str, rel: str) -> str:
    out = []
    for line in text.splitlines():
        if line.startswith("Table `") and "([CSV](" in line:
            line = line.replace("([CSV](", f"([CSV]({rel}")
        out.append(line)
    return "\n".join(out) + "\n"
