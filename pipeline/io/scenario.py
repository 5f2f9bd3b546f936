"""Scenario files: TOML in ``scenarios/``, parsed into the frozen objects of
:mod:`pipeline.specs` and validated completely.

Units everywhere: metres, seconds, radians. Every problem raises :class:`InputError` naming the
file and the field (``error: FILE: FIELD: what is wrong`` on the command line). Each key's
unit and meaning sit beside its default (:mod:`pipeline.fields`), and the documentation's
reference is generated from them (:mod:`pipeline.io.field_reference`). The tables are read
by :mod:`pipeline.io.scenario_world` (landmarks, beams), :mod:`pipeline.io.scenario_motion`
(simulation, trajectory, schedule, initial state) and :mod:`pipeline.io.scenario_settings`
(robot, control, noise, optimize, sensor, estimator, goals).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..fields import FieldDoc
from ..specs import Scenario
from .names import list_toml, read_name
from .reader import TableReader, find_toml, read_toml
from .scenario_motion import read_initial, read_schedule, read_simulation, read_trajectory
from .scenario_settings import (
    read_control,
    read_estimator,
    read_goals,
    read_noise,
    read_optimize,
    read_robot,
    read_sensor,
)
from .scenario_world import read_beams, read_landmarks

#: The top-level keys of a scenario file that are no table.
SCENARIO_TOP_FIELDS: tuple[FieldDoc, ...] = (
    FieldDoc("name", "string", "", "the file name", "scenario name (letters, digits, `-_.`)"),
    FieldDoc("description", "string", "", '`""`', "free text"),
    FieldDoc("figure", "string", "", '`""`', "the paper figure the scenario reproduces"),
)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate one scenario file.

    Raises
    ------
    InputError
        For an unreadable file, bad TOML or any invalid field.
    """
    return parse_scenario(read_toml(path), str(path), default_name=Path(path).stem)


def parse_scenario(data: Any, source: str, default_name: str = "scenario") -> Scenario:
    """Validate a TOML document (already parsed into dicts) and build the :class:`Scenario`."""
    top = TableReader(data, source)
    name = read_name(top, default_name)
    description = top.string("description", "")
    figure = top.string("figure", "")

    landmarks = read_landmarks(top)
    lm_names = {lm.name for lm in landmarks}
    beams = read_beams(top)
    robot = read_robot(top.table("robot"))
    control = read_control(top.table("control"))
    simulation = read_simulation(top.table("simulation", required=True))
    trajectory = read_trajectory(top.table("trajectory", required=True), lm_names, simulation)
    initial = read_initial(top)
    noise = read_noise(top.table("noise"), robot.model)
    schedule = None
    if top.has("schedule"):
        schedule = read_schedule(top.table("schedule"), lm_names, simulation)
    has_schedule = schedule is not None or trajectory.kind == "primitives"
    optimize = read_optimize(top.table("optimize"), has_schedule=has_schedule, sim=simulation)
    if optimize.method == "heuristic" and len(landmarks) < 2:
        raise top.error("landmarks", "the heuristic needs at least two landmarks")
    sensor = read_sensor(top.table("sensor"))
    estimator = read_estimator(top.table("estimator"))
    goals = read_goals(top.table("goals"))
    if noise.robots == "prior":
        for key in ("wheel_scale_sigma", "axle_scale_sigma"):
            if 3.0 * getattr(estimator, key) >= 1.0:
                raise top.table("estimator").error(
                    key, "must be below 1/3 with [noise] robots = 'prior' (ratios stay positive)"
                )
    top.done()
    return Scenario(
        name,
        description,
        figure,
        landmarks,
        beams,
        robot,
        control,
        trajectory,
        initial,
        noise,
        simulation,
        schedule,
        optimize,
        sensor,
        estimator,
        goals,
    )


def find_scenario(name_or_file: str, scenario_dir: Path) -> Path:
    """Resolve a scenario name (``scenarios/NAME.toml``) or a path to a file."""
    return find_toml(name_or_file, scenario_dir, "scenario")


def list_scenarios(scenario_dir: Path) -> list[Path]:
    """The scenario files of a directory, sorted by name."""
    return list_toml(scenario_dir)
