"""The robot's parameters: the defaults file, each law's settings block, and their checks."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from study_headless import robot_overrides  # scripts/ is on the path (conftest)

from swarm_robot.core.robot import (
    LAW_SETTINGS,
    NODE_ONLY_PARAMETERS,
    RobotCore,
    RobotParams,
    law_settings,
)

REPO = Path(__file__).resolve().parents[1]
DEFAULTS = yaml.safe_load((REPO / "ros2_ws/params/robot.yaml").read_text())["/**"][
    "ros__parameters"]
NODE_ONLY = set(NODE_ONLY_PARAMETERS)


def test_the_defaults_file_is_the_core_s_defaults() -> None:
    # Every robot process reads the file, headless runs the dataclasses: they must agree, to
    # the bit and the type (a ROS parameter's type is its default's).
    defaults = RobotParams()
    for name, value in DEFAULTS.items():
        if name in NODE_ONLY:
            continue
        if name in LAW_SETTINGS:
            expected = law_settings(name)
            assert value == expected, name
            assert [type(v) for v in value.values()] == [type(v) for v in expected.values()]
        else:
            assert value == getattr(defaults, name), name
            assert type(value) is type(getattr(defaults, name)), name
    assert set(DEFAULTS) - NODE_ONLY == {f for f in RobotParams.__dataclass_fields__
                                         if RobotParams.__dataclass_fields__[f].init}


def test_a_law_setting_reaches_the_law() -> None:
    core = RobotCore(RobotParams(lattice={"move_gain": 3, "rest_cap": 0.01}))
    assert core.law.params.move_gain == 3 and core.law.params.rest_cap == 0.01
    paper = RobotCore(RobotParams(law="paper", paper={"equilateral_tolerance": 0.02}))
    assert paper.law.params.equilateral_tolerance == 0.02


def test_spacing_and_sensing_radius_come_from_the_robot() -> None:
    # The lattice law counts lengths in d_u: SB 3 m at d_u 1.5 m is 2 d_u.
    settings = RobotParams(spacing=1.5, sensing_radius=3.0).lattice_settings
    assert settings.spacing == 1.5 and settings.sensing_radius == 2.0
    with pytest.raises(ValueError, match="unknown setting.*spacing"):
        RobotParams(lattice={"spacing": 2.0})


@pytest.mark.parametrize("law, block, message", [
    ("lattice", {"movegain": 3}, "lattice: unknown setting(s) movegain (known: bond_tolerance"),
    ("lattice", {"move_gain": 0}, "lattice: move_gain must be >= 1, got 0"),
    ("paper", {"sweep_width": 2.0}, "paper: sweep_width must be in (0, 60 deg]"),
])
def test_bad_law_settings_are_named(law: str, block: dict, message: str) -> None:
    with pytest.raises(ValueError) as error:
        RobotParams(**{law: block})
    assert str(error.value).startswith(message)


def test_study_overrides_nest_law_settings() -> None:
    assert robot_overrides(["law=paper", "lattice.move_gain=3", "lattice.rest_cap=0.01"]) == {
        "law": "paper", "lattice": {"move_gain": 3, "rest_cap": 0.01}}
