"""`swarm run --params-file`: a user's robot parameters over the defaults, checked before any
process starts."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from swarm_cli.params_file import FIXED_ELSEWHERE, ParamsFileError, merged, read_overrides
from swarm_cli.run import (
    RunOptions,
    fixed_robot_parameters,
    load_run_scenario,
    robot_parameters,
)
from swarm_robot.core.robot import NODE_ONLY_PARAMETERS, RobotParams

REPO = Path(__file__).resolve().parents[1]
DEFAULTS = yaml.safe_load((REPO / "ros2_ws/params/robot.yaml").read_text())["/**"][
    "ros__parameters"]


def _file(tmp_path: Path, content: dict | str) -> Path:
    path = tmp_path / "mine.yaml"
    path.write_text(content if isinstance(content, str) else yaml.safe_dump(content))
    return path


def test_nested_and_dotted_settings_reach_the_robot_with_their_declared_types(
        tmp_path: Path) -> None:
    path = _file(tmp_path, {"/**": {"ros__parameters": {
        "lattice": {"front_snap": 0, "wall_points": False},  # 0: an int where a real is declared
        "lattice.border_weight": 0.1, "gain": 2}}})
    options = RunOptions(scenario="flat", robots=4, params_file=path)
    _, scenario = load_run_scenario(options)
    values = robot_parameters(scenario, options)
    lattice = values["lattice"]
    assert lattice["front_snap"] == 0.0 and isinstance(lattice["front_snap"], float)
    assert lattice["wall_points"] is False and lattice["border_weight"] == 0.1
    assert values["gain"] == 2.0 and isinstance(values["gain"], float)
    # Every other setting keeps its default; the scenario still fixes what it fixes.
    untouched = {k: v for k, v in DEFAULTS["lattice"].items()
                 if k not in ("front_snap", "wall_points", "border_weight")}
    assert {k: lattice[k] for k in untouched} == untouched
    assert values["spacing"] == scenario.spacing
    params = RobotParams(**{k: v for k, v in values.items() if k not in NODE_ONLY_PARAMETERS})
    assert params.lattice_settings.front_snap == 0.0
    assert params.lattice_settings.wall_points is False


def test_every_robot_node_may_be_addressed_by_its_name_in_any_namespace(tmp_path: Path) -> None:
    path = _file(tmp_path, {"/**/robot": {"ros__parameters": {"lattice.move_gain": 3}}})
    assert read_overrides(path, DEFAULTS) == {"lattice": {"move_gain": 3}}


def test_without_a_params_file_the_parameters_are_the_defaults() -> None:
    options = RunOptions(scenario="flat", robots=4)
    _, scenario = load_run_scenario(options)
    assert robot_parameters(scenario, options)["lattice"] == DEFAULTS["lattice"]


def test_a_params_file_refuses_exactly_what_the_run_sets_itself() -> None:
    # Whatever the run sets after the file would silently win over it; the seed is set per
    # robot when its process starts.
    options = RunOptions(scenario="flat", robots=4)
    _, scenario = load_run_scenario(options)
    assert set(FIXED_ELSEWHERE) == {*fixed_robot_parameters(scenario, options), "seed"}


def test_merging_leaves_the_defaults_as_they_were() -> None:
    defaults = {"gain": 1.0, "lattice": {"a": 1, "b": 2}}
    assert merged(defaults, {"lattice": {"b": 3}}) == {"gain": 1.0, "lattice": {"a": 1, "b": 3}}
    assert defaults == {"gain": 1.0, "lattice": {"a": 1, "b": 2}}


@pytest.mark.parametrize("content, message", [
    ({"/**": {"ros__parameters": {"spacing": 2.0}}},
     "spacing is not a robot setting here: it comes from the scenario's spacing"),
    ({"/**": {"ros__parameters": {"law": "paper"}}}, "law is not a robot setting here"),
    ({"/**": {"ros__parameters": {"seed": 4}}}, "seed is not a robot setting here"),
    ({"/**": {"ros__parameters": {"colour": "red"}}}, "unknown parameter colour (known: "),
    ({"/**": {"ros__parameters": {"lattice": {"front_snp": 0.0}}}},
     "unknown parameter lattice.front_snp (known settings of lattice: "),
    ({"/**": {"ros__parameters": {"swarm.x": 1}}}, "unknown parameter swarm.x (known laws: "),
    ({"/**": {"ros__parameters": {"lattice": {"move_gain": 2.5}}}},
     "lattice.move_gain: expected int like its default 2, got 2.5"),
    ({"/**": {"ros__parameters": {"lattice": {"growth": 1}}}},
     "lattice.growth: expected bool like its default True, got 1"),
    ({"/**": {"ros__parameters": {"dead_band": "small"}}},
     "dead_band: expected float like its default 0.002, got 'small'"),
    ({"world": {"ros__parameters": {"gain": 1.0}}}, "node 'world': the file is for every robot"),
    ({"/robot_3/robot": {"ros__parameters": {"gain": 1.0}}},
     "node '/robot_3/robot': the file is for every robot, under /** or /**/robot"),
    ({"/**": {"gain": 1.0}}, "/**: expected only a ros__parameters mapping"),
    ("/**: {ros__parameters: {gain: [1\n", "line 2: not valid YAML"),
])
def test_a_bad_params_file_is_named_with_its_problem(tmp_path: Path, content, message) -> None:
    path = _file(tmp_path, content)
    with pytest.raises(ParamsFileError) as caught:
        read_overrides(path, DEFAULTS)
    assert message in str(caught.value)
    assert str(caught.value).startswith(f"--params-file {path}: ")


def test_a_missing_params_file(tmp_path: Path) -> None:
    with pytest.raises(ParamsFileError, match="No such file"):
        read_overrides(tmp_path / "nowhere.yaml", DEFAULTS)


def test_the_shipped_large_swarm_file_reads_and_changes_only_what_it_names() -> None:
    path = REPO / "ros2_ws/params/large_swarm.yaml"
    overrides = read_overrides(path, DEFAULTS)
    assert set(overrides) == {"lattice"}
    lattice = overrides["lattice"]
    assert set(lattice) == {"still_motion", "nucleation_steps"}
    # Stricter than the defaults, or the file would be pointless.
    assert lattice["still_motion"] < DEFAULTS["lattice"]["still_motion"]
    assert lattice["nucleation_steps"] > DEFAULTS["lattice"]["nucleation_steps"]
    options = RunOptions(scenario="flat", robots=4, params_file=path)
    _, scenario = load_run_scenario(options)
    values = robot_parameters(scenario, options)
    params = RobotParams(**{k: v for k, v in values.items() if k not in NODE_ONLY_PARAMETERS})
    assert params.lattice_settings.still_motion == lattice["still_motion"]
    assert params.lattice_settings.nucleation_steps == lattice["nucleation_steps"]
