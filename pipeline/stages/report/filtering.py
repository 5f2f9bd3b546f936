"""The report's section on filtering from beam crossings (the sec. III claim checks)."""

from __future__ import annotations

from ...plots.swaplines import swap_lines_figure
from ..context import StageContext
from ..filtering import GROUP as FILTERING_GROUP
from ..filtering import STAGE as FILTERING
from ..tables import read_table
from .section import FoundSection, Section

#: The filtering artifact's tables shown as they are, in this order.
CLAIM_TABLES = ("claims", "no_compass", "compass", "kalman")


def filtering_section(ctx: StageContext) -> FoundSection | None:
    """The sec. III claim checks, from the newest filtering artifact (None when there is
    none)."""
    key = ctx.store.latest(FILTERING, FILTERING_GROUP)
    if key is None:
        return None
    d = ctx.store.directory(FILTERING, FILTERING_GROUP, key)
    manifest = ctx.store.manifest(FILTERING, FILTERING_GROUP, key)
    sec = Section("Filtering from beam crossings (sec. III)")
    prm = manifest["params"]
    sec.text.append(
        f"{prm['trials']} random trials per beam source (seed {prm['seed']}): random beams, "
        "a smooth random unit-speed path, the exact crossings; 'signs' means the crossing "
        "directions are used. Fractions are of trials."
    )
    for name in CLAIM_TABLES:
        sec.tables[name] = read_table(d / f"{name}.csv")
    lms = read_table(d / "swap_landmarks.csv")
    path = read_table(d / "swap_path.csv")
    events = read_table(d / "swap_events.csv")
    sec.figures["swap_lines.png"] = swap_lines_figure(lms, path, events)
    return FoundSection(sec, {f"{FILTERING}/{FILTERING_GROUP}": key})
