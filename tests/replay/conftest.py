"""Shared fixtures of the replay tests: the shipped datasets and a replay of random_1."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.replay.dataset import load_dataset
from pipeline.replay.dataset_spec import Dataset
from pipeline.replay.groundmap import GroundMap, load_ground_map
from pipeline.replay.log import read_log
from pipeline.replay.run import ReplayResult, replay

from ..conftest import SCENARIOS

DATASETS = SCENARIOS / "datasets"
DATA = SCENARIOS / "data" / "thymio-ground-localisation"


def load(name: str) -> tuple[Dataset, GroundMap]:
    ds = load_dataset(DATASETS / f"{name}.toml")
    return ds, load_ground_map(
        ds.map.path, resolution=ds.map.resolution, cell=ds.map.cell, white_above=ds.map.white_above
    )


@pytest.fixture(scope="session")
def random_1() -> ReplayResult:
    """random_1 replayed through its three estimators (about a second)."""
    ds, gmap = load("random_1")
    return replay(ds, read_log(ds.log), gmap)


def dataset_text(path: Path, **replace: str) -> str:
    """A shipped dataset's text with absolute data paths and lines replaced (key → line)."""
    text = path.read_text().replace('"../data/', f'"{SCENARIOS}/data/')
    for old, new in replace.items():
        lines = [new if ln.startswith(old) else ln for ln in text.splitlines()]
        text = "\n".join(lines) + "\n"
    return text
