"""The generated reference of the input files lists exactly the keys the readers accept."""

from __future__ import annotations

import ast
import dataclasses
import functools
import re
from pathlib import Path
from typing import Any

import pytest

from pipeline.fields import MEANING, UNIT
from pipeline.io import field_reference as fr
from pipeline.io.dataset_file import load_dataset
from pipeline.io.reader import TableReader
from pipeline.io.scenario import list_scenarios, load_scenario
from pipeline.io.sweep_file import list_sweeps, load_sweep
from pipeline.replay import dataset_spec, estimator_spec

from ..conftest import SCENARIOS

ROOT = Path(__file__).resolve().parents[2]

#: The modules whose table readers read each kind of file (``reader.py``'s own keys, the
#: sensor placement, and ``names.py``'s ``name`` belong to the kinds that use them).
READERS: dict[str, tuple[str, ...]] = {
    "scenario": (
        "pipeline/io/scenario.py",
        "pipeline/io/scenario_world.py",
        "pipeline/io/scenario_motion.py",
        "pipeline/io/scenario_settings.py",
        "pipeline/io/names.py",
        "pipeline/io/reader.py",
    ),
    "sweep": ("pipeline/io/sweep_file.py", "pipeline/io/sweep_points.py", "pipeline/io/names.py"),
    "dataset": ("pipeline/io/dataset_file.py", "pipeline/io/names.py", "pipeline/io/reader.py"),
}

_READ_METHODS = {
    "raw",
    "has",
    "number",
    "integer",
    "string",
    "boolean",
    "numbers",
    "point",
    "points",
    "strings",
    "table",
    "tables",
}


def literal_keys(path: Path) -> set[str]:
    """Every string literal a reader module passes as the key of a table read."""
    keys: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr in _READ_METHODS
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            keys.add(node.args[0].value)
    return keys


def static_keys(kind: str) -> set[str]:
    return set().union(*(literal_keys(ROOT / m) for m in READERS[kind]))


@pytest.mark.parametrize("kind", sorted(fr.REFERENCES))
def test_every_key_a_reader_asks_for_is_documented(kind: str) -> None:
    documented = {key for _, key in fr.documented_keys(kind)}
    missing = static_keys(kind) - documented
    assert not missing, f"{kind}: keys read but not in the reference: {sorted(missing)}"


def test_a_key_outside_the_readers_is_caught(tmp_path: Path) -> None:
    module = tmp_path / "reader.py"
    module.write_text('def read(t):\n    return t.number("undocumented_key", 1.0)\n')
    assert literal_keys(module) == {"undocumented_key"}
    assert "undocumented_key" not in {key for _, key in fr.documented_keys("scenario")}


class Recorder:
    """Records ``(source, table path, key)`` of every key a :class:`TableReader` is asked
    (whether the file gives it or the reader takes its default)."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.seen: set[tuple[str, str, str]] = set()
        raw, has = TableReader.raw, TableReader.has
        recorder = self

        def raw_recorded(self: TableReader, key: str, *args: Any) -> Any:
            recorder.seen.add((self.source, self.path, key))
            return raw(self, key, *args)

        def has_recorded(self: TableReader, key: str) -> bool:
            recorder.seen.add((self.source, self.path, key))
            return has(self, key)

        monkeypatch.setattr(TableReader, "raw", raw_recorded)
        monkeypatch.setattr(TableReader, "has", has_recorded)

    def keys(self, source: Path) -> set[tuple[str, str]]:
        """The ``(table, key)`` pairs asked of ``source``, indices of arrays dropped; the keys of
        override tables (``set``: dotted paths) and of arrays of points are no fields."""
        out = set()
        for src, path, key in self.seen:
            if src != str(source) or key.isdigit() or path.split(".")[-1] == "set":
                continue
            out.add((re.sub(r"\[\d+\]", "", path), key))
        return out


@functools.cache
def shipped_keys() -> dict[str, dict[Path, set[tuple[str, str]]]]:
    """Kind → shipped file → the ``(table, key)`` pairs its reader asked for."""
    out: dict[str, dict[Path, set[tuple[str, str]]]] = {}
    with pytest.MonkeyPatch.context() as mp:
        rec = Recorder(mp)
        for kind, paths, load in (
            ("scenario", list_scenarios(SCENARIOS), load_scenario),
            ("sweep", list_sweeps(SCENARIOS), lambda p: load_sweep(p, SCENARIOS)),
            ("dataset", sorted((SCENARIOS / "datasets").glob("*.toml")), load_dataset),
        ):
            out[kind] = {}
            for path in paths:
                load(path)
                out[kind][path] = rec.keys(path)
    return out


@pytest.mark.parametrize("kind", sorted(fr.REFERENCES))
def test_the_shipped_files_use_documented_tables_and_keys(kind: str) -> None:
    documented = fr.documented_keys(kind)
    files = shipped_keys()[kind]
    assert files
    for path, asked in files.items():
        assert asked, path
        assert asked <= documented, f"{path}: {sorted(asked - documented)}"


@pytest.mark.parametrize("kind", sorted(fr.REFERENCES))
def test_every_documented_key_is_read(kind: str) -> None:
    """Each documented key is asked for by a reader: literally in its source, or while reading
    the shipped files."""
    documented = {key for _, key in fr.documented_keys(kind)}
    asked = {key for keys in shipped_keys()[kind].values() for _, key in keys}
    unread = documented - static_keys(kind) - asked
    assert not unread, f"{kind}: documented keys no reader asks for: {sorted(unread)}"


def test_every_spec_field_has_a_unit_and_meaning() -> None:
    classes = [
        *(getattr(fr.specs, n) for n in ("Landmark", "RobotSpec", "ControlSpec", "TrajectorySpec")),
        *(getattr(fr.specs, n) for n in ("ScheduleSpec", "NoiseSpec", "SensorSpec")),
        *(getattr(fr.specs, n) for n in ("EstimatorSpec", "OptimizeSpec", "SimulationSpec")),
        dataset_spec.LogSpec,
        dataset_spec.MapSpec,
        dataset_spec.RobotGeometry,
        dataset_spec.DetectionSpec,
        dataset_spec.RegistrationSpec,
        dataset_spec.EvaluationSpec,
        estimator_spec.EstimatorConfig,
        estimator_spec.RecoveryConfig,
        estimator_spec.MarkovConfig,
    ]
    for cls in classes:
        for f in dataclasses.fields(cls):
            assert f.metadata.get(MEANING), f"{cls.__name__}.{f.name}"
            assert UNIT in f.metadata, f"{cls.__name__}.{f.name}"


def test_the_defaults_shown_are_the_readers_defaults() -> None:
    tables = {t.path: t for t in fr.reference("scenario")}
    rows = {r.key: r for r in tables["sensor"].rows}
    assert rows["marking_width"].default == "`0.019`"
    noise = {r.key: r for r in tables["noise"].rows}
    # The noise defaults are the robot model's: none for the unicycle, the cited e-puck's (the
    # simulated Thymio's the same, an assumption).
    assert noise["wheel_speed_sigma"].default == "unicycle `0`; epuck `0.0289`; thymio `0.0289`"
    recovery = {r.key: r for r in fr.reference("dataset")[-1].rows}
    assert recovery["particles"].default == f"`{estimator_spec.RECOVERY_PARTICLES.particles}`"


def test_render_has_one_row_per_key() -> None:
    for kind in fr.REFERENCES:
        text = fr.render(kind)
        rows = [ln for ln in text.splitlines() if ln.startswith("| `")]
        assert len(rows) == sum(len(t.rows) for t in fr.reference(kind))
        for table in fr.reference(kind):
            for row in table.rows:
                assert f"| `{row.key}` |" in text
