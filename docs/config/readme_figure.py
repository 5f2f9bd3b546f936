"""Copy the README's figure from the newest report into ``docs/assets/`` (run by ``make docs``).

The README shows one figure of the results, the e-puck paths of fig6 (sec. V). GitHub shows
the README without the results directory, so the figure is committed under ``docs/assets/``
and this script refreshes it from the newest report artifact: that of the whole report
(group ``all``, as ``make reproduce`` writes it), else of a report that names fig6.

Usage: ``python docs/config/readme_figure.py [RESULTS]`` (default ``results``). Exit 1, with one
line, when no report holds the figure.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from pipeline.artifacts.store import ArtifactStore

FIGURE = "fig6_epuck_paths.png"
TARGET = Path(__file__).resolve().parents[1] / "assets" / FIGURE


def newest_figure(results: Path) -> Path | None:
    """The figure in the newest report artifact that has it (group ``all`` first)."""
    store = ArtifactStore(results)
    groups = store.names("report")
    for group in sorted(groups, key=lambda g: (g != "all", g)):
        key = store.latest("report", group)
        if key is None:
            continue
        path = store.directory("report", group, key) / "figures" / FIGURE
        if path.is_file():
            return path
    return None


def main(argv: list[str], target: Path = TARGET) -> int:
    """Copy the figure from the results directory ``argv[0]`` (default ``results``) to
    ``target``; 0, or 1 with one line on stderr when no report holds it."""
    results = Path(argv[0]) if argv else Path("results")
    source = newest_figure(results)
    if source is None:
        print(f"error: {results}: no report artifact holds {FIGURE}", file=sys.stderr)
        return 1
    shutil.copyfile(source, target)
    print(target)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
