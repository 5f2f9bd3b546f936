"""Design files (``scenarios/designs/NAME.toml``): a layout design declared once, so that it is
rerun as written (``beamtrack design designs/NAME``, and ``make reproduce``).

    scenario = "fig6"              # a scenario name in the scenarios directory, or a file
    markings = [1, 2, 3, 4, 5, 6]  # K values: one design each, and a design-sweep over them
    kind = "line"                  # or "segment" (with max_length, m)
    filter = ["beam-updates"]      # the filter(s) designed for, each with its own expected
                                   # covariance (default: every validated filter)
    floor = [-0.4, 0.4, -0.4, 0.4] # x_min, x_max, y_min, y_max (m); default: the path's box
    keep_out = [[0.0, 0.1, 0.0, 0.1]]  # boxes no marking may enter (m)
    min_angle = 20.0               # degrees between any two markings
    directions = [0.0, 90.0]       # allowed marking directions (degrees), default any
    goals = [0.02, 0.05]           # RMS goals (m) for which the sweep states the K needed

    [search]                       # SearchOptions: restarts, generations, population, sigma0,
    restarts = 2                   # seed, penalty, objective ("auto", "linear", "sampled"),
    objective = "sampled"          # robots (the sampled objective's design robots)
    [validation]                   # ValidationOptions: seeds, random_layouts, seed
    seeds = 30

Every field but ``scenario`` and ``markings`` is optional (the defaults of
:class:`~pipeline.design.request.DesignRequest`); bad values are one-line errors naming the
file and field.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, NamedTuple

from ..design.layouts import KINDS, Box, LayoutSpace
from ..design.plan import VALIDATION_CONDITIONS, ValidationOptions
from ..design.request import DesignRequest
from ..design.search import SearchOptions
from ..errors import InputError
from .reader import TableReader, find_toml, read_toml

#: The command-line option each design-file field corresponds to (for error messages of the
#: checks written once, in the option's terms).
OPTION_FIELDS = {
    "--markings": "markings",
    "--kind": "kind",
    "--floor": "floor",
    "--max-length": "max_length",
    "--min-angle": "min_angle",
    "--directions": "directions",
    "--filter": "filter",
    "--restarts": "search.restarts",
    "--generations": "search.generations",
    "--population": "search.population",
    "--sigma0": "search.sigma0",
    "--objective": "search.objective",
    "--design-robots": "search.robots",
    "--validate-seeds": "validation.seeds",
    "--random-layouts": "validation.random_layouts",
    "constraints": "<constraints>",
}


class DesignFile(NamedTuple):
    """A design file read: the scenario it designs for and the request."""

    scenario: str
    request: DesignRequest


def find_design(name_or_file: str, scenarios: Path) -> Path:
    """A design file by path, or ``SCENARIOS/designs/NAME.toml`` by name."""
    p = Path(name_or_file)
    name = name_or_file if (p.suffix or p.exists()) else name_or_file.removeprefix("designs/")
    return find_toml(name, scenarios / "designs", "design")


def box(values: tuple[float, ...], t: TableReader, key: str) -> Box:
    """A box from ``[x_min, x_max, y_min, y_max]``."""
    x0, x1, y0, y1 = values
    if not (x1 > x0 and y1 > y0):
        raise t.error(key, "needs x_min < x_max and y_min < y_max")
    return Box(x0, x1, y0, y1)


def load_design(path: Path) -> DesignFile:
    """Read and check the design file at ``path``."""
    source = str(path)
    t = TableReader(read_toml(path), source)
    try:
        return t.finish(_read(t))
    except InputError as exc:
        if exc.source != "command line":
            raise
        raise InputError(source, OPTION_FIELDS.get(exc.field, exc.field), exc.message) from None


def _read(t: TableReader) -> DesignFile:
    scenario = t.string("scenario")
    raw = t.raw("markings")
    if isinstance(raw, int) and not isinstance(raw, bool):
        raw = [raw]
    if (
        not isinstance(raw, list)
        or not raw
        or not all(isinstance(k, int) and not isinstance(k, bool) and k >= 1 for k in raw)
    ):
        raise t.error("markings", "expected a positive integer or an array of them")
    keep = t.raw("keep_out", [])
    if not isinstance(keep, list):
        raise t.error("keep_out", "expected an array of [x_min, x_max, y_min, y_max] boxes")
    sub = TableReader({str(i): v for i, v in enumerate(keep)}, t.source, t.field("keep_out"))
    keep_out = tuple(box(sub.numbers(str(i), length=4), sub, str(i)) for i in range(len(keep)))
    floor = t.numbers("floor", None, length=4) if t.has("floor") else None
    req = DesignRequest(
        markings=tuple(int(k) for k in raw),
        kind=t.string("kind", "line", choices=KINDS),
        filters=_filters(t),
        floor=None if floor is None else box(floor, t, "floor"),
        max_length=t.number("max_length", positive=True) if t.has("max_length") else math.inf,
        keep_out=keep_out,
        min_angle_deg=t.number("min_angle", 0.0, low=0.0, high=90.0),
        directions_deg=t.numbers("directions", []),
        goals_m=t.numbers("goals", [0.02, 0.05], positive=True),
        search=_options(t.table("search"), SearchOptions),
        validation=_options(t.table("validation"), ValidationOptions),
    )
    check_request(req)
    return DesignFile(scenario, req)


def _filters(t: TableReader) -> tuple[str, ...]:
    """The ``filter`` field: a name or an array of names (default: every validated filter)."""
    if not t.has("filter"):
        return VALIDATION_CONDITIONS
    if isinstance(t.raw("filter"), str):
        return (t.string("filter"),)
    return tuple(dict.fromkeys(t.strings("filter", min_length=1)))


def _options(t: TableReader, cls: Any) -> Any:
    """An options dataclass from a table of its fields (integers and numbers by the default's
    type)."""
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name == "conditions" and t.has(f.name):
            values[f.name] = t.strings(f.name, min_length=1)
        elif isinstance(f.default, bool):
            values[f.name] = t.boolean(f.name, f.default)
        elif isinstance(f.default, int):
            values[f.name] = t.integer(f.name, f.default, low=0)
        elif isinstance(f.default, float):
            values[f.name] = t.number(f.name, f.default)
        elif isinstance(f.default, str):
            values[f.name] = t.string(f.name, f.default)
    return t.finish(cls(**values))


def check_request(req: DesignRequest) -> None:
    """Check every K's layout space of ``req`` (a floor without area, constraints no layout
    can meet) before anything runs: the checks of :class:`LayoutSpace`, in option terms."""
    floor = req.floor or Box(-1.0, 1.0, -1.0, 1.0)  # the default floor always has area
    for k in req.markings:
        LayoutSpace(
            k,
            req.kind,
            floor,
            max_length=req.max_length,
            keep_out=req.keep_out,
            min_angle=math.radians(req.min_angle_deg),
            directions=tuple(math.radians(d) for d in req.directions_deg),
        )
