"""Scenario files: the shipped ones load, bad ones fail with one line naming file and key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from swarm_world.core.scenario import ScenarioError, load_scenario, scenario_from_dict

SCENARIOS = Path(__file__).resolve().parents[1] / "ros2_ws" / "scenarios"
BASE = {"robots": 10, "free_space": {"exterior": {"rect": [-10, 0, 10, 10]}},
        "placement": {"region": {"rect": [-10, 0.3, 10, 10]}, "origin": [0, 0]}}


@pytest.mark.parametrize("name, robots, obstacles", [("flat", 100, 0), ("curved", 120, 0),
                                                     ("obstacle", 100, 1)])
def test_shipped_scenarios_load(name: str, robots: int, obstacles: int) -> None:
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    assert scenario.robots == robots
    assert len(scenario.free_space.interiors) == obstacles
    assert scenario.free_space.exterior.is_ccw  # free space left of every ring
    region = scenario.initial_region()
    assert region.area == pytest.approx(robots / scenario.density, rel=1e-3)
    assert scenario.free_space.contains(region.representative_point())


def test_placement_region_follows_the_robot_count() -> None:
    small = scenario_from_dict(BASE).with_overrides(robots=30)
    assert small.initial_region().area == pytest.approx(30.0, rel=1e-3)


@pytest.mark.parametrize("change, message", [
    ({"robots": -3}, "scenario test.yaml: robots: must be > 0, got -3"),
    ({"robots": "many"}, "robots: must be an integer, got 'many'"),
    ({"spacing": 0}, "spacing: must be > 0, got 0"),
    ({"sensing": {"radius": 0.5}}, "sensing.radius: must exceed spacing"),
    ({"colour": "blue"}, "colour: unknown key"),
    ({"free_space": {"exterior": [[0, 0], [1, 1]]}},
     "free_space.exterior: a polygon needs at least 3 points, got 2"),
    ({"free_space": {"exterior": {"rect": [-10, 0, 10, 10]},
                     "obstacles": [{"circle": {"center": [30, 30], "radius": 1}}]}},
     "obstacles[0]: must lie inside the exterior"),
    ({"placement": {"region": {"rect": [50, 50, 60, 60]}}}, "placement.region: does not"),
    ({"robot": {"radius": 0.6}}, "robot.radius: discs of radius 0.6 m do not fit"),
    ({"time": {"dt": -1}}, "time.dt: must be > 0"),
])
def test_bad_scenarios_fail_early_with_one_line(tmp_path: Path, change: dict,
                                                message: str) -> None:
    path = tmp_path / "test.yaml"
    path.write_text(yaml.safe_dump({**BASE, **change}))
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_missing_and_unparsable_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "nope.yaml")
    (tmp_path / "broken.yaml").write_text("robots: [1, 2\n")
    with pytest.raises(ScenarioError, match="broken.yaml: .*not valid YAML"):
        load_scenario(tmp_path / "broken.yaml")


def test_arcs_and_circles_become_polygons() -> None:
    scenario = scenario_from_dict({**BASE, "free_space": {
        "exterior": [{"arc": {"center": [0, 10], "radius": 10, "from_deg": 200,
                              "to_deg": 340}}, [9.4, 20], [-9.4, 20]],
        "obstacles": [{"circle": {"center": [0, 5], "radius": 1}}]},
        "placement": {"region": {"rect": [-5, 0.5, 5, 5]}}})
    interior = scenario.free_space.interiors[0]
    assert abs(interior.centroid.x) < 1e-6 and abs(interior.centroid.y - 5) < 1e-6
    lowest = min(y for _, y in scenario.free_space.exterior.coords)
    assert lowest == pytest.approx(0.0, abs=1e-3)  # vertices every 0.1 m along the arc
