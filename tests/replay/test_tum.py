"""TUM trajectories and evo's errors: the files hold the poses, evo reads them (its API and
``evo_ape``), and its APE is the project's whole-run position error on the same samples."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from evo.core import metrics
from evo.tools import file_interface
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.replay.run import ReplayResult
from pipeline.replay.summary_tables import summary_table
from pipeline.replay.trajectory_tables import tum_files
from pipeline.replay.tum import evo_errors, tum_quaternions, tum_text

EVO_APE = Path(sys.executable).parent / "evo_ape"


@given(st.floats(-20.0, 20.0))
def test_the_quaternion_is_a_rotation_by_the_heading_about_z(theta: float) -> None:
    qx, qy, qz, qw = tum_quaternions(np.array([theta]))[0]
    assert qx == qy == 0.0 and qz**2 + qw**2 == pytest.approx(1.0)
    assert np.remainder(2 * np.arctan2(qz, qw) - theta + np.pi, 2 * np.pi) == pytest.approx(np.pi)


# The session fixture random_1 is computed once: every test of the modules using it on one worker.
pytestmark = pytest.mark.xdist_group("replay.random_1")


def test_a_tum_file_has_one_pose_a_line() -> None:
    t = np.array([0.0, 0.1])
    text = tum_text(t, np.array([[1.0, 2.0, 0.0], [1.5, -2.0, np.pi / 2]])).decode()
    lines = text.splitlines()
    assert len(lines) == 2 and text.endswith("\n")
    values = np.array([[float(v) for v in ln.split()] for ln in lines])
    assert values.shape == (2, 8)
    assert values[1].tolist() == pytest.approx(
        [0.1, 1.5, -2.0, 0.0, 0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    )


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_evo_ape_is_the_position_error_and_rpe_sees_a_constant_offset_as_none(seed: int) -> None:
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    n = 60
    t = np.arange(n) * 0.1
    truth = np.column_stack(
        [np.cumsum(rng.uniform(0.0, 0.02, n)), np.cumsum(rng.normal(0, 0.005, n)), np.zeros(n)]
    )
    truth[:, 2] = rng.uniform(-np.pi, np.pi)
    noisy = truth + rng.normal(0.0, [0.01, 0.01, 0.05], (n, 3))
    got = evo_errors(t, truth, noisy)
    pos = np.hypot(*(noisy[:, :2] - truth[:, :2]).T)
    assert got.ape_translation_rms == pytest.approx(np.sqrt(np.mean(pos**2)), rel=1e-12)
    assert got.ape_translation_max == pytest.approx(pos.max(), rel=1e-12)
    head = np.degrees(np.abs(noisy[:, 2] - truth[:, 2]))
    assert got.ape_rotation_rms == pytest.approx(np.sqrt(np.mean(head**2)), rel=1e-6)
    # a constant position offset (no heading error) leaves every relative pose exact
    shifted = truth + np.array([0.03, -0.02, 0.0])
    rel = evo_errors(t, truth, shifted)
    assert rel.ape_translation_rms == pytest.approx(np.hypot(0.03, 0.02))
    assert rel.rpe_translation_rms == pytest.approx(0.0, abs=1e-12)
    assert rel.rpe_rotation_rms == pytest.approx(0.0, abs=1e-9)


def test_evo_reads_the_files_as_written_and_agrees_with_the_summary(
    random_1: ReplayResult, tmp_path: Path
) -> None:
    files = tum_files(random_1)
    assert set(files) == {"truth.txt", *(f"{e.run.name}.txt" for e in random_1.estimators)}
    for name, text in files.items():
        (tmp_path / name).write_bytes(text)
    summary = summary_table(random_1).set_index("estimator")
    truth = file_interface.read_tum_trajectory_file(str(tmp_path / "truth.txt"))
    assert truth.num_poses == len(random_1.log.t)  # random_1 has no kidnapping: every sample
    for e in random_1.estimators:
        est = file_interface.read_tum_trajectory_file(str(tmp_path / f"{e.run.name}.txt"))
        ape = metrics.APE(metrics.PoseRelation.translation_part)
        ape.process_data((truth, est))
        rms = ape.get_statistic(metrics.StatisticsType.rmse)
        row = summary.loc[e.run.name]
        # the same thing measured three ways: the project, evo on the arrays, evo on the files
        assert rms == pytest.approx(row["whole_position_rms_m"], abs=1e-8)
        assert row["evo_ape_translation_rms_m"] == pytest.approx(
            row["whole_position_rms_m"], rel=1e-12
        )
        # the whole run starts at the first sample: it holds the after-20-cm samples and more
        assert row["whole_position_max_m"] >= row["position_max_m"]
    # the command-line tool on the files as written
    beam = tmp_path / "beam-updates.txt"
    out = subprocess.run(
        [str(EVO_APE), "tum", str(tmp_path / "truth.txt"), str(beam)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    match = re.search(r"rmse\s+([0-9.eE+-]+)", out)
    assert match is not None, out
    # evo_ape prints six decimals
    assert float(match.group(1)) == pytest.approx(
        summary.loc["beam-updates", "whole_position_rms_m"], abs=1e-6
    )
