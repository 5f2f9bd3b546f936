"""The report's Markdown: the sections' text, tables and figure links (``report.md`` in the
artifact), the artifact's files, and ``results/report.md`` with its links into the artifact."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from ...artifacts import ArtifactWriter, atomic_write_bytes
from ...artifacts.store import remove_stale_temporaries
from ..context import StageContext
from ..tables import markdown, write_table
from .section import Section


def write_sections(writer: ArtifactWriter, sections: list[Section]) -> None:
    """Write every section's tables (CSV and Markdown), its figures (``figures/NAME``, then
    closed) and ``report.md``."""
    for sec in sections:
        for tname, df in sec.tables.items():
            write_table(writer, tname, df)
        for fname, fig in sec.figures.items():
            writer.write_figure(f"figures/{fname}", fig)
            plt.close(fig)
    writer.write_text("report.md", render(sections, prefix=""))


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
    text = (artifact / "report.md").read_text()
    text = text.replace("](figures/", f"]({rel}figures/")
    text = _relink_tables(text, rel)
    remove_stale_temporaries(ctx.store.root)
    atomic_write_bytes(ctx.store.root / "report.md", text.encode("utf-8"))


def _relink_tables(text: str, rel: str) -> str:
    out = []
    for line in text.splitlines():
        if line.startswith("Table `") and "([CSV](" in line:
            line = line.replace("([CSV](", f"([CSV]({rel}")
        out.append(line)
    return "\n".join(out) + "\n"
