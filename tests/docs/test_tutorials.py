"""The two tutorials run as written: every command and check of their pages."""

from __future__ import annotations

from pathlib import Path

import pytest

from .pages import DOCS, run_page


def test_a_new_scenario_from_scratch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ran = run_page(DOCS / "tutorials" / "new-scenario.md", tmp_path, monkeypatch)
    assert ran == {"python": 3, "console": 6, "file": 1}
    assert (tmp_path / "results" / "report.md").is_file()


def test_your_own_robots_ros2_bag(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ran = run_page(DOCS / "tutorials" / "ros2-bag.md", tmp_path, monkeypatch)
    assert ran == {"python": 2, "console": 2, "file": 1}
    assert (tmp_path / "my_robot.mcap").is_file()
    assert (tmp_path / "results" / "replay" / "my_robot" / "latest").is_file()
