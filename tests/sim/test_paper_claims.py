"""The paper's sec. V claims on the honest model, a few seeds each (part of make test).

fig6: "without the combinatorial updates, the odometry estimate effectively loses the robot near
the end of the second loop"; with them the estimate stays useful for about a dozen loops.
fig7: without updates the robot is lost on its second visit of a region.

What the model shows, with the true-motion errors of the scenarios (the systematic wheel and
axle errors of a published e-puck calibration, and ±5 % speed noise): odometry alone exceeds the
5 cm lost threshold within the first loop and is tens of centimetres off by the end of the
second — the paper's first claim holds. Beam updates cut the error about four-fold and keep it
*bounded* over all twelve loops, but not under 5 cm: fig6's three markings meet in one point, so
crossings never constrain the distance from it (sec. III, concurrent beams), and the filter's
white-noise odometry model cannot absorb the systematic errors. The assertions below check the
bounded-versus-drifting contrast with margins, and that the 5 cm claim does not hold, so a change
of the model that alters either conclusion fails here and gets reported.

The schedules are written by hand (a cycle through the landmarks) to keep the test fast; the
estimation effect does not depend on how well the path tracks x_d.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.io.scenario import load_scenario
from pipeline.sim.epuck_engine import EpuckRun, run_epuck
from pipeline.sim.epuck_setup import epuck_config
from pipeline.trajectories import SampledReference
from pipeline.world import desired_trajectory

from ..conftest import SCENARIOS

LOST = 0.05  # m: the scenarios' [estimator] lost_threshold


def run_both(
    name: str, seq: list[str], dwell: float, seeds: int = 4
) -> tuple[EpuckRun, EpuckRun, float]:
    sc = load_scenario(SCENARIOS / f"{name}.toml")
    assert sc.estimator.lost_threshold == LOST
    _, ref = desired_trajectory(sc)
    t = np.arange(0, sc.simulation.duration + 1e-9, sc.simulation.dt)
    ref = SampledReference(t, ref.sample(t))
    n = int(sc.simulation.duration / dwell) + 1
    cfg = epuck_config(
        sc, [seq[i % len(seq)] for i in range(n)], list(np.arange(1, n) * dwell), ref
    )
    ss = np.random.SeedSequence(sc.simulation.seed).spawn(seeds)
    period = (
        2 * np.pi * sc.trajectory.radius / sc.trajectory.speed
        if sc.trajectory.kind == "circle"
        else sc.trajectory.period
    )
    return run_epuck(cfg, ss, "odometry-only"), run_epuck(cfg, ss, "beam-updates"), period


def loop_max(run: EpuckRun, period: float, loop: int) -> np.ndarray:
    sel = (run.t >= (loop - 1) * period) & (run.t < loop * period)
    return run.position_error[:, sel].max(axis=1)


@pytest.fixture(scope="module")
def fig6() -> tuple[EpuckRun, EpuckRun, float]:
    return run_both("fig6", ["E", "N", "W", "S"], 4.7)


def test_fig6_odometry_alone_is_lost_by_the_second_loop(fig6) -> None:  # type: ignore[no-untyped-def]
    odo, _, period = fig6
    assert np.all(loop_max(odo, period, 1) > LOST)  # already past 5 cm in the first loop
    assert np.all(loop_max(odo, period, 2) > 3 * LOST)  # and far off in the second


def test_fig6_beam_updates_keep_the_error_bounded_over_twelve_loops(fig6) -> None:  # type: ignore[no-untyped-def]
    odo, kf, period = fig6
    loops = [loop_max(kf, period, k) for k in range(1, 13)]
    worst = np.max(loops, axis=0)
    assert np.all(worst < 0.15)  # never drifts away ...
    assert np.all(loops[-1] <= 1.3 * loops[1])  # ... and does not grow from loop 2 to 12
    rms_kf = np.sqrt((kf.position_error**2).mean(axis=1))
    rms_odo = np.sqrt((odo.position_error**2).mean(axis=1))
    assert np.all(rms_kf < rms_odo / 3)


def test_fig6_but_not_within_five_centimetres(fig6) -> None:  # type: ignore[no-untyped-def]
    _, kf, _ = fig6
    assert np.all(kf.position_error.max(axis=1) > LOST)  # the paper's "useful" fails at 5 cm


def test_fig7_lost_without_updates_before_the_second_visit() -> None:
    odo, kf, period = run_both("fig7", ["C", "D", "E", "A", "F", "B"], 5.0)
    assert np.all(loop_max(odo, period, 1) > LOST)
    assert np.all(loop_max(odo, period, 2) > 3 * LOST)
    rms_kf = np.sqrt((kf.position_error**2).mean(axis=1))
    rms_odo = np.sqrt((odo.position_error**2).mean(axis=1))
    assert np.all(rms_kf < rms_odo / 2)
    assert np.all(loop_max(kf, period, 2) < loop_max(odo, period, 2) / 2)
