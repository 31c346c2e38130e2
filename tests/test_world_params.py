"""ros2_ws/params/world.yaml is the world node's declared parameters, with the same defaults
(a parameter the file lacks, or a default it contradicts, would be a second source of truth)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from swarm_cli import run
from swarm_world.core.scenario import load_scenario
from swarm_world.world_node import _PARAMETERS, WorldSettings, scenario_of

REPO = Path(__file__).resolve().parents[1]


def test_the_world_defaults_file_holds_every_declared_parameter_and_default() -> None:
    file = yaml.safe_load((REPO / "ros2_ws/params/world.yaml").read_text())["world"][
        "ros__parameters"]
    declared = {name: default for name, default, _, _ in _PARAMETERS}
    assert set(file) == set(declared)
    for name, default in declared.items():
        assert file[name] == default and type(file[name]) is type(default), name


def _settings(**values) -> WorldSettings:
    """The world's settings: the defaults file, then ``values``."""
    file = yaml.safe_load((REPO / "ros2_ws/params/world.yaml").read_text())["world"][
        "ros__parameters"]
    return WorldSettings(**{**file, **values})


def test_the_world_senses_with_the_noise_the_orchestrator_asks_for() -> None:
    # `scripts/swarm run --noise 0` (Fig. 9's run A) once gave the robots a noise-free model
    # while the world, reading the scenario file, kept its 10%.
    options = run.RunOptions(scenario="curved", robots=20, noise=0.0)
    path, scenario = run.load_run_scenario(options)
    values = run.world_parameters(path, scenario, options, Path("bag"))
    sensed = scenario_of(_settings(**values)).sensing
    assert (sensed.range_noise, sensed.bearing_noise) == (0.0, 0.0)
    assert sensed.radius == load_scenario(path).sensing.radius
    options = run.RunOptions(scenario="curved", noise=0.05)
    path, scenario = run.load_run_scenario(options)
    values = run.world_parameters(path, scenario, options, Path("bag"))
    sensed = scenario_of(_settings(**values)).sensing
    assert sensed.range_noise == 0.05 and sensed.bearing_noise == scenario.sensing.bearing_noise


def test_minus_one_keeps_the_scenarios_noise_and_other_negatives_are_refused() -> None:
    path = str(REPO / "ros2_ws/scenarios/flat.yaml")
    assert scenario_of(_settings(scenario_file=path)).sensing == load_scenario(path).sensing
    sensed = scenario_of(_settings(scenario_file=path, bearing_noise=0.0)).sensing
    assert sensed.range_noise == load_scenario(path).sensing.range_noise
    assert sensed.bearing_noise == 0.0
    with pytest.raises(ValueError, match="range_noise must be >= 0"):
        _settings(scenario_file=path, range_noise=-0.5)


@pytest.mark.parametrize("share", [0.0, 1.5])
def test_a_still_share_outside_zero_to_one_is_refused_in_one_line(share: float) -> None:
    with pytest.raises(ValueError, match=r"^still_share must be in \(0, 1\], got "):
        _settings(scenario_file="flat.yaml", still_share=share)


def test_a_still_distance_of_zero_is_refused_in_one_line() -> None:
    with pytest.raises(ValueError, match=r"^still_distance must be > 0, got 0.0$"):
        _settings(scenario_file="flat.yaml", still_distance=0.0)


def test_converged_holes_below_minus_one_is_refused_in_one_line() -> None:
    with pytest.raises(ValueError, match=r"^converged_holes must be >= -1 \(-1: any\), got -2$"):
        _settings(scenario_file="flat.yaml", converged_holes=-2)
