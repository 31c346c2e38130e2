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
    ({"placement": {"region": {"rect": [50, 50, 60, 60]}}},
     "placement.region: must overlap the free space [-10, 0, 10, 10], got [50, 50, 60, 60]"),
    ({"robot": {"radius": 0.6}}, "robot.radius: discs of radius 0.6 m do not fit"),
    ({"time": {"dt": -1}}, "time.dt: must be > 0, got -1"),
    ({"time": {"dt": 0}}, "time.dt: must be > 0, got 0"),
    ({"spacing": -1.5}, "spacing: must be > 0, got -1.5"),
    ({"spacing": "wide"}, "spacing: must be a number, got 'wide'"),
    ({"spacing": float("nan")}, "spacing: must be finite, got nan"),
    # SB < d_u (and SB = d_u): a robot would never see a neighbour at the lattice spacing.
    ({"spacing": 3.0, "sensing": {"radius": 2.5}}, "sensing.radius: must exceed spacing 3.0"),
    # missing keys
    ({"robots": None}, "robots: is required"),
    ({"placement": {"origin": [0, 0]}}, "placement.region: is required"),
    ({"free_space": {"obstacles": []}}, "free_space.exterior: is required"),
    # unknown keys, at every level
    ({"sensing": {"radius": 2.5, "range_nosie": 0.1}}, "sensing.range_nosie: unknown key "
     "(allowed: bearing_noise, radius, range_noise)"),
    ({"time": {"dt": 0.1, "max_tiem": 5}}, "time.max_tiem: unknown key"),
    ({"robot": {"speed": 1}}, "robot.speed: unknown key"),
    ({"placement": {"region": {"rect": [-10, 0.3, 10, 10]}, "spread": 1}},
     "placement.spread: unknown key"),
    ({"free_space": {"exterior": {"circle": {"center": [0, 0], "radius": 5, "r": 1}}}},
     "free_space.exterior.circle.r: unknown key"),
    # wrong types
    ({"free_space": {"exterior": {"rect": [-10, 0, "ten", 10]}}},
     "free_space.exterior.rect: must be [xmin, ymin, xmax, ymax] (four finite numbers), got "
     "list [-10, 0, 'ten', 10]"),
    ({"free_space": {"exterior": {"circle": {"center": [0, "y"], "radius": 5}}}},
     "free_space.exterior.circle.center: must be [x, y] (two finite numbers), got"),
    ({"placement": {"region": {"rect": [-10, 0.3, 10, 10]}, "origin": "left"}},
     "placement.origin: must be [x, y] (two finite numbers), got 'left'"),
    ({"faults": {"keep_bodies": "yes"}}, "faults.keep_bodies: must be true or false, got 'yes'"),
    ({"sensing": "far"}, "sensing: must be a mapping, got 'far'"),
    ({"robots": 2.5}, "robots: must be an integer, got 2.5"),
    ({"sensing": {"range_noise": -0.1}}, "sensing.range_noise: must be >= 0, got -0.1"),
    # polygons: self-intersecting, empty, degenerate
    ({"free_space": {"exterior": [[0, 0], [10, 10], [10, 0], [0, 10]]}},
     "free_space.exterior: must be a simple polygon (its edges may not cross), got "
     "Self-intersection"),
    ({"free_space": {"exterior": {"polygon": [[0, 0], [10, 10], [10, 0], [0, 10]]}}},
     "free_space.exterior.polygon: must be a simple polygon"),
    ({"free_space": {"exterior": []}}, "free_space.exterior: must be a non-empty list"),
    ({"free_space": {"exterior": [[0, 0], [5, 5], [10, 10]]}},
     "free_space.exterior: must enclose an area, got 3 points enclosing none"),
    ({"free_space": {"exterior": {"rect": [5, 0, 5, 10]}}},
     "free_space.exterior.rect: must have xmin < xmax and ymin < ymax, got [5, 0, 5, 10]"),
    # an obstacle outside the area, or across its wall
    ({"free_space": {"exterior": {"rect": [-10, 0, 10, 10]},
                     "obstacles": [{"rect": [8, 2, 12, 4]}]}},
     "free_space.obstacles[0]: must lie inside the exterior [-10, 0, 10, 10], got [8, 2, 12, 4]"),
    # more robots than the area holds at d_u (20 m x 10 m: a lattice of 1 m holds ~250)
    ({"robots": 400}, "robots: 400 robots do not fit in the free space (200.0 m^2) at spacing "
     "d_u = 1 m: at most"),
    # an initial region that cannot hold them 0.5 m apart
    ({"placement": {"region": {"rect": [-0.5, 0.3, 0.5, 0.8]}}},
     "placement.region: 10 robots do not fit 0.5 m apart in the placement region"),
    ({"entry": {"rect": [20, 20, 30, 30]}}, "entry: must overlap the free space"),
    ({"faults": {"fail": 10}}, "faults.fail: must be fewer than the 10 robots, got 10"),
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
    (tmp_path / "image.png").write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ScenarioError, match="image.png: not a text file"):
        load_scenario(tmp_path / "image.png")
    (tmp_path / "notes.txt").write_text("just some words\n")
    with pytest.raises(ScenarioError, match="notes.txt: <top>: must be a mapping .*got "
                                            "'just some words'"):
        load_scenario(tmp_path / "notes.txt")
    with pytest.raises(ScenarioError, match="is a folder"):
        load_scenario(tmp_path)


def test_json_scenarios_load(tmp_path: Path) -> None:
    import json

    (tmp_path / "room.json").write_text(json.dumps(BASE))
    assert load_scenario(tmp_path / "room.json").robots == 10


def test_overrides_are_checked_like_the_file(tmp_path: Path) -> None:
    scenario = scenario_from_dict(BASE, source="room.yaml")
    with pytest.raises(ScenarioError, match="room.yaml: robots: 1000 robots do not fit"):
        scenario.with_overrides(robots=1000)
    with pytest.raises(ScenarioError, match="time.max_time: must be > 0 s, got -5"):
        scenario.with_overrides(max_time=-5.0)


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
