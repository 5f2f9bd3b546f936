"""Fuzzing the scenario and sweep parsers: any input gives a valid object or one InputError.

Three kinds of input: arbitrary TOML-shaped documents, valid documents with one field mutated
or removed, and arbitrary text in a file. Each example must finish within the deadline.
"""

from __future__ import annotations

import copy
import tempfile
import tomllib
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from cli.main import app
from pipeline.errors import InputError
from pipeline.io.scenario import load_scenario, parse_scenario
from pipeline.io.sweep_file import Sweep, load_sweep, parse_sweep
from pipeline.specs import Scenario
from pipeline.stages import sweep as _sweep_stage  # noqa: F401  (see below)

from ..conftest import SCENARIOS, TINY_SWEEP, TINYPUCK

FUZZ = settings(
    max_examples=150,
    deadline=2000,  # ms per example: the time bound
    suppress_health_check=[HealthCheck.too_slow],
)

keys = st.sampled_from(
    [
        "name",
        "landmarks",
        "beams",
        "robot",
        "control",
        "trajectory",
        "noise",
        "sensor",
        "simulation",
        "schedule",
        "optimize",
        "initial",
        "estimator",
        "x",
        "y",
        "a",
        "b",
        "c",
        "kind",
        "points",
        "dt",
        "duration",
        "seeds",
        "seed",
        "sequence",
        "times",
        "dwell",
        "model",
        "q",
        "r",
        "speed",
        "radius",
        "center",
        "period",
        "half_width",
        "method",
        "base",
        "axes",
        "path",
        "values",
        "set",
        "chunk",
        "extra_beams",
        "label",
    ]
) | st.text(max_size=8)
scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**12), max_value=10**12)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
    | st.sampled_from(["line", "segment", "ray", "circle", "primitives", "epuck", "E", "m0"])
)
documents = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(keys, inner, max_size=6),
    max_leaves=40,
)
#: Values TOML can hold (no None), for mutations of valid documents.
toml_values = st.recursive(
    st.booleans()
    | st.integers(min_value=-(10**6), max_value=10**6)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(keys, inner, max_size=4),
    max_leaves=12,
)

BASE_SCENARIO = tomllib.loads(TINYPUCK)
BASE_SWEEP = tomllib.loads(TINY_SWEEP)
WORLD = Path(tempfile.mkdtemp(prefix="beamtrack-fuzz-"))
(WORLD / "tinypuck.toml").write_text(TINYPUCK)


def paths_of(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path (keys and indices) into a nested document."""
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths_of(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += paths_of(v, (*prefix, i))
    return out


def mutate(doc: dict[str, Any], data: st.DataObject) -> dict[str, Any]:
    doc = copy.deepcopy(doc)
    path = data.draw(st.sampled_from(paths_of(doc)))
    parent: Any = doc
    for step in path[:-1]:
        parent = parent[step]
    if data.draw(st.booleans()):
        del parent[path[-1]]
    else:
        parent[path[-1]] = data.draw(toml_values)
    return doc


def check_scenario(doc: Any) -> None:
    try:
        out = parse_scenario(doc, "fuzz.toml")
    except InputError as exc:
        assert exc.source == "fuzz.toml" and "\n" not in str(exc)
    else:
        assert isinstance(out, Scenario)


def check_sweep(doc: Any) -> None:
    try:
        out = parse_sweep(doc, "fuzz-sweep.toml", WORLD, SCENARIOS)
    except InputError as exc:
        assert "\n" not in str(exc)
    else:
        assert isinstance(out, Sweep)


@FUZZ
@given(documents)
def test_any_document_is_a_scenario_or_an_input_error(doc: Any) -> None:
    check_scenario(doc)


@FUZZ
@given(st.data())
def test_a_mutated_scenario_is_a_scenario_or_an_input_error(data: st.DataObject) -> None:
    check_scenario(mutate(BASE_SCENARIO, data))


@FUZZ
@given(documents)
def test_any_document_is_a_sweep_or_an_input_error(doc: Any) -> None:
    check_sweep(doc)


@FUZZ
@given(st.data())
def test_a_mutated_sweep_is_a_sweep_or_an_input_error(data: st.DataObject) -> None:
    check_sweep(mutate(BASE_SWEEP, data))


@settings(max_examples=100, deadline=2000)
@given(st.text(max_size=300) | st.binary(max_size=300).map(lambda b: b.decode("latin-1")))
def test_any_file_content_is_read_or_refused_in_one_line(text: str) -> None:
    path = WORLD / "fuzz-file.toml"
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    for load in (load_scenario, lambda p: load_sweep(p, SCENARIOS)):
        try:
            load(path)
        except InputError as exc:
            assert str(exc).startswith(str(path)) and "\n" not in str(exc)


# The command imports the sweep stage when it first runs; importing it above keeps that one-off
# cost out of the first timed example.
@settings(max_examples=25, deadline=5000)
@given(st.data())
def test_the_command_line_answers_a_bad_sweep_with_exit_2_and_one_line(
    data: st.DataObject,
) -> None:
    doc = mutate(BASE_SWEEP, data)
    path = WORLD / "cli-sweep.toml"
    path.write_text(_toml(doc))
    res = CliRunner().invoke(app, ["--results", str(WORLD / "r"), "sweep", str(path), "--dry-run"])
    assert res.exit_code in (0, 2), res.output
    if res.exit_code == 2:
        lines = res.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert "Traceback" not in res.output


def _toml(doc: Any) -> str:
    """A small TOML writer for the fuzzed documents (inline tables and arrays)."""

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int | float):
            if v != v:
                return "nan"
            if v in (float("inf"), float("-inf")):
                return "inf" if v > 0 else "-inf"
            return repr(v)
        if isinstance(v, str):
            return '"' + v.encode("unicode_escape").decode("ascii").replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return "{" + ", ".join(f"{key(k)} = {value(x)}" for k, x in v.items()) + "}"

    def key(k: str) -> str:
        return '"' + k.encode("unicode_escape").decode("ascii").replace('"', '\\"') + '"'

    return "".join(f"{key(k)} = {value(v)}\n" for k, v in doc.items())
