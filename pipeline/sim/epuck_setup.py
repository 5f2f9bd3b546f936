"""Build an :class:`EpuckConfig` from a validated scenario, its schedule and its x_d."""

from __future__ import annotations

import numpy as np

from ..robots import EpuckParams
from ..scenario_numerics import chase_parameters, initial_state, landmark_array, sequence_indices
from ..specs import Scenario, wheel_variance
from ..trajectories import SampledTrajectory
from .epuck_config import EpuckConfig, MarkingSet
from .epuck_replanning import ReplanSpec


def epuck_params(scenario: Scenario) -> EpuckParams:
    """The scenario's nominal e-puck parameters."""
    r = scenario.robot
    return EpuckParams(
        r.wheel_radius,
        r.axle_length,
        r.steps_per_revolution,
        r.max_steps_per_second,
        r.sensor_forward,
        tuple(r.sensor_lateral),
    )


def epuck_config(
    scenario: Scenario, sequence: list[str], times: list[float], reference: SampledTrajectory
) -> EpuckConfig:
    """Everything the engines need; the schedule maps each control step to a landmark.

    The filters' wheel model is a variance per distance like the world's:
    ``estimator.wheel_sigma`` and ``estimator.calibrating_wheel_sigma``, per-step
    multiplicative σ, are converted the same way as the noise's ``wheel_speed_sigma``
    (:func:`pipeline.specs.wheel_variance`, at the 32 ms reference step and 0.05 m/s), so
    they do not follow ``simulation.dt`` either.
    """
    sim = scenario.simulation
    n = max(1, round(sim.duration / sim.dt))
    t = np.arange(n + 1) * sim.dt
    seq = np.array(sequence_indices(scenario, sequence), dtype=np.int64)
    mode = seq[np.searchsorted(np.asarray(times, dtype=float), t[:-1], side="right")]
    x0 = initial_state(scenario, reference)
    noise, sensor, est = scenario.noise, scenario.sensor, scenario.estimator
    return EpuckConfig(
        params=epuck_params(scenario),
        dt=sim.dt,
        n_steps=n,
        landmarks=landmark_array(scenario),
        gain=chase_parameters(scenario).gain(),
        cos_power=scenario.control.cos_power,
        fade=scenario.control.fade,
        mode_of_step=mode,
        desired=reference.sample(t)[:, :2],
        x0=x0[:3].copy(),
        v0=float(x0[3]),
        w0=float(x0[4]),
        markings=MarkingSet.from_beams(scenario.beams),
        width=sensor.marking_width,
        debounce=sensor.debounce,
        miss_probability=sensor.miss_probability,
        false_rate=sensor.false_rate,
        labelled=sensor.labelled,
        sensor_sigma=sensor.sigma,
        wheel_variance=noise.wheel_variance_per_metre,
        left_scale=noise.left_wheel_scale,
        right_scale=noise.right_wheel_scale,
        axle_scale=noise.axle_scale,
        init_position_sigma=noise.initial_position_sigma,
        init_heading_sigma=noise.initial_heading_sigma,
        filter_wheel_variance=wheel_variance(est.wheel_sigma),
        gate=est.gate,
        lost_threshold=est.lost_threshold,
        population=noise.population,
        wheel_scale_spread=noise.wheel_scale_spread,
        axle_scale_spread=noise.axle_scale_spread,
        conditions=est.conditions,
        calibrating_wheel_variance=wheel_variance(est.calibrating_wheel_sigma),
        wheel_scale_sigma=est.wheel_scale_sigma,
        axle_scale_sigma=est.axle_scale_sigma,
        replan=ReplanSpec(
            seq,
            np.asarray(times, dtype=float),
            np.array(scenario.optimize.weight),
            t.astype(np.float64),
            reference.sample(t),
        ),
    )
