"""Replays of the shipped Thymio runs: the readers agree, the estimators do what the guide
says on random_1, the stage writes a deterministic artifact with a log Foxglove opens."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

from pipeline.artifacts import ArtifactStore
from pipeline.errors import InputError
from pipeline.io.replay_mcap import REPLAY_SCHEMAS
from pipeline.io.robot_logs import read_log, read_thymio_text
from pipeline.io.ros2_bag import read_ros2_bag, write_ros2_bag
from pipeline.replay.dataset_spec import LogSpec, RegistrationSpec
from pipeline.replay.registration import register_map
from pipeline.replay.run import (
    Calibration,
    ReplayResult,
    is_global,
    registration_problem,
    replay,
)
from pipeline.replay.summary_tables import per_run_fit_table
from pipeline.stages import StageContext
from pipeline.stages.replay import calibration_of, run_replay

from .conftest import DATA, DATASETS, load, load_quick, tracking_only

# The session fixture random_1 is computed once: every test of the modules using it on one worker.
pytestmark = pytest.mark.xdist_group("replay.random_1")


def test_random_1_beam_updates_reach_the_goal_and_odometry_does_not(
    random_1: ReplayResult,
) -> None:
    by = {e.run.name: e for e in random_1.estimators}
    odo, ekf, cal = by["odometry-only"], by["beam-updates"], by["self-calibrating"]
    goal = random_1.dataset.evaluation.goal
    assert odo.after.position_max > 2 * goal  # dead reckoning drifts several cm
    for e in (ekf, cal):
        assert e.after.position_max < goal  # within 3 cm after the first 20 cm
        assert e.after.position_rms < odo.after.position_rms / 3
        assert e.accepted == len(random_1.detections)
    assert random_1.per_run.agreement > 0.9 > 0.6 > random_1.per_run.agreement_unregistered
    # scored with random_2's registration: it agrees less with random_1 than random_1's own
    assert random_1.per_run.agreement > random_1.agreement > 0.8
    # the self-calibrating filter finds the left wheel and the axle short, like the truth fit
    assert cal.run.states[-1, 3] == pytest.approx(random_1.ratios.k_l, abs=0.01)
    assert cal.run.states[-1, 5] == pytest.approx(random_1.ratios.k_b, abs=0.02)
    assert random_1.ratios.rms_fitted < random_1.ratios.rms_nominal


def test_leave_one_out_fits_the_registration_on_the_other_runs_only() -> None:
    ds, _ = load("random_1")
    runs = tuple(str((DATASETS / f"{n}.toml").resolve()) for n in ("random_1", "random_2"))
    two = dataclasses.replace(ds, calibration=dataclasses.replace(ds.calibration, runs=runs))
    cal = calibration_of(two)
    assert cal.method == "leave-one-out" and cal.runs == ("random_2",)
    other, gmap = load("random_2")
    problem = registration_problem(other, read_log(other.log), gmap)
    own = register_map(problem, RegistrationSpec(lag_min=-3, lag_max=3))
    assert cal.offset.tolist() == own.offset.tolist() and cal.lag == own.lag
    assert cal.agreement == own.agreement


def test_the_per_run_fit_is_a_diagnostic_beside_the_scored_result(random_1: ReplayResult) -> None:
    table = per_run_fit_table(random_1)
    # the global-localization estimators are not rescored under the per-run fit
    global_ = {c.name for c in random_1.dataset.estimators if is_global(c)}
    tracking = [e for e in random_1.estimators if e.run.name not in global_]
    assert len(tracking) < len(random_1.estimators)
    assert table["estimator"].tolist() == [e.run.name for e in tracking]
    assert table["registration"].unique().tolist() == ["runs"]
    for row, e, d in zip(table.itertuples(), tracking, random_1.per_run_estimators, strict=True):
        assert row.position_rms_m == e.after.position_rms
        assert row.per_run_position_rms_m == d.after.position_rms
        assert row.position_rms_change_m == e.after.position_rms - d.after.position_rms
    assert table["per_run_offset_x_m"].iloc[0] == random_1.per_run.offset[0]
    assert table["offset_x_m"].iloc[0] == random_1.calibration.offset[0]
    # odometry ignores the map: the registration cannot move it
    assert table["position_rms_change_m"].iloc[0] == 0.0
    # scored with the per-run fit itself, nothing moves
    ds, gmap = load("random_1")
    ds = tracking_only(ds)
    own = random_1.per_run
    same = replay(ds, random_1.log, gmap, Calibration("fixed", own.offset, own.lag))
    assert same.per_run_estimators is same.estimators
    assert (per_run_fit_table(same)["position_rms_change_m"] == 0.0).all()


def test_a_ros2_bag_of_a_run_gives_the_same_replay(tmp_path: Path) -> None:
    ds, gmap = load("random_1")
    ds = tracking_only(ds)
    cal = Calibration("fixed", np.array([-0.0175, 0.0075]), 1)
    text = read_thymio_text(ds.log.path, ds.log.rate)
    quats = np.loadtxt(Path(ds.log.path) / "odom_quaternion.txt")
    bag = tmp_path / "random_1.mcap"
    bag.write_bytes(write_ros2_bag(text, odometry_quaternions=quats))
    spec = LogSpec("ros2-mcap", str(bag))
    from_bag = read_log(spec)
    assert np.array_equal(from_bag.stamps, text.stamps)
    assert np.array_equal(from_bag.odometry, text.odometry)
    assert np.array_equal(from_bag.sensors, text.sensors)
    assert from_bag.truth is not None and text.truth is not None
    assert np.allclose(from_bag.truth, text.truth, atol=1e-12, rtol=0)
    a = replay(ds, text, gmap, cal, per_run_diagnostic=False)
    b = replay(ds, from_bag, gmap, cal, per_run_diagnostic=False)
    assert a.per_run.offset.tolist() == b.per_run.offset.tolist()
    for ea, eb in zip(a.estimators, b.estimators, strict=True):
        assert np.array_equal(ea.run.outcomes.status, eb.run.outcomes.status)
        assert np.array_equal(ea.run.outcomes.segment, eb.run.outcomes.segment)
        assert np.allclose(ea.run.states, eb.run.states, atol=1e-9, rtol=0)
    with pytest.raises(InputError, match="no messages on /nope"):
        read_ros2_bag(bag, "/odom", ["/nope"], None)
    with pytest.raises(InputError, match="is std_msgs/msg/Float32, not Odometry"):
        read_ros2_bag(bag, "/ground/left", ["/ground/right"], None)
    (tmp_path / "bad.mcap").write_bytes(b"not an mcap file")
    with pytest.raises(InputError, match="not a readable MCAP file"):
        read_ros2_bag(tmp_path / "bad.mcap", "/odom", ["/ground/left"], None)


def test_thymio_reader_names_the_bad_file_and_line(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    for f in (DATA / "random_1").iterdir():
        (run / f.name).write_text(f.read_text())
    lines = (run / "gt.txt").read_text().splitlines()
    lines[6] = "1.0 oops 2.0"
    (run / "gt.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        read_thymio_text(run, 10.0)
    assert str(err.value) == f"{run / 'gt.txt'}: line 7: not a number"
    (run / "gt.txt").write_text("\n".join(lines[:5] + lines[8:]) + "\n")
    with pytest.raises(InputError, match=r"samples, gt\.txt has"):
        read_thymio_text(run, 10.0)


def test_the_stage_writes_a_deterministic_artifact_and_an_mcap_log(tmp_path: Path) -> None:
    ds, _ = load_quick("forward_x_minus_slow_1")
    paths = []
    for name in ("a", "b"):
        ctx = StageContext(ArtifactStore(tmp_path / name, ["test"]), echo=lambda m: None)
        paths.append(run_replay(ctx, ds).path)
    a, b = paths
    assert a.name == b.name  # same key wherever the results live
    manifest = json.loads((a / "manifest.json").read_text())
    for name, meta in manifest["outputs"].items():
        assert (b / name).read_bytes() == (a / name).read_bytes(), name
        assert meta["size"] > 0
    assert {"summary.csv", "ratios.csv", "errors.csv", "log.mcap", "figures/errors.png"} <= set(
        manifest["outputs"]
    )
    again = run_replay(StageContext(ArtifactStore(tmp_path / "a", ["t"]), echo=lambda m: None), ds)
    assert again.skipped
    with (a / "log.mcap").open("rb") as fh:
        reader = make_reader(fh)
        topics: dict[str, int] = {}
        for schema, channel, message in reader.iter_messages():
            assert schema is not None
            topics[channel.topic] = topics.get(channel.topic, 0) + 1
            if topics[channel.topic] <= 2:
                jsonschema.validate(json.loads(message.data), REPLAY_SCHEMAS[schema.name])
    assert topics["/robot/truth"] == topics["/estimate/beam-updates"] == 406
    # 34 detections, and the start and hand-back of beam-updates-global's search
    assert topics["/map"] == 1 and topics["/detections"] == 36
