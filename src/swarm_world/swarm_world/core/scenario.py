"""Scenario files: the free space, the robots and the physics of one run, as data.

A scenario is a YAML mapping (``ros2_ws/scenarios/*.yaml``; the format is documented in
``docs/scenarios.md``). Every length is in metres in the ``world`` frame, every angle in radians
unless the key says ``_deg``, every time in seconds. Loading validates everything up front and
fails with one line naming the file and the key:
``scenario flat.yaml: robots: must be > 0, got -3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import yaml
from shapely.geometry import Point, Polygon, box
from shapely.geometry.polygon import orient

ARC_STEP = 0.1  # metres between the vertices that approximate an arc or a circle


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class Sensing:
    """What each robot's sensor sees.

    Attributes:
        radius: sensing boundary SB, metres.
        range_noise: standard deviation of the range as a fraction of the range (sonar: 0.10).
        bearing_noise: standard deviation of the bearing, radians.
    """

    radius: float = 2.5
    range_noise: float = 0.10
    bearing_noise: float = 0.02


@dataclass(frozen=True)
class Body:
    """A robot's body and its limits.

    Attributes:
        radius: disc radius used for contacts and walls, metres.
        max_speed: |u| limit, m/s.
        max_turn_rate: |omega| limit, rad/s.
    """

    radius: float = 0.1
    max_speed: float = 0.5
    max_turn_rate: float = 2.0


@dataclass(frozen=True)
class Faults:
    """When robots fail and are replaced (issue: failures and replacements).

    Attributes:
        fail: how many robots to kill.
        fail_at: sim time of the failure, seconds; None means "once converged".
        replace: how many robots to add afterwards.
        replace_at: sim time of the replacement, seconds; None means "once repaired".
        keep_bodies: keep failed robots as static obstacles that others still detect.
    """

    fail: int = 0
    fail_at: float | None = None
    replace: int = 0
    replace_at: float | None = None
    keep_bodies: bool = False


@dataclass(frozen=True)
class Scenario:
    """One run's world, validated.

    Attributes:
        name: short name (the file stem by default).
        description: one line for humans.
        robots: number of robots at start.
        seed: seed of every random draw of the world (placement, sensor noise).
        spacing: desired lattice spacing d_u, metres.
        free_space: where robots may be: a polygon whose holes are obstacles, world frame.
        placement: region where initial positions may be (within free space).
        placement_origin: the spread fills the part of ``placement`` nearest this point...
        density: ...whose area gives this many robots per m^2 (see :meth:`initial_region`).
        min_separation: smallest distance between two initial positions, metres.
        entry: region where replacement robots appear.
        sensing, body: see their classes.
        dt: step of the simulation, seconds.
        max_time: the run stops at this sim time at the latest, seconds.
        faults: failure/replacement schedule.
        source: the file it came from (for messages), or "<dict>".
    """

    name: str
    description: str
    robots: int
    seed: int
    spacing: float
    free_space: Polygon
    placement: Polygon
    placement_origin: tuple[float, float]
    density: float
    min_separation: float
    entry: Polygon
    sensing: Sensing = field(default_factory=Sensing)
    body: Body = field(default_factory=Body)
    dt: float = 0.1
    max_time: float = 600.0
    faults: Faults = field(default_factory=Faults)
    source: str = "<dict>"

    def with_overrides(self, **changes: Any) -> Scenario:
        """A copy with some fields replaced (command-line overrides), re-validated."""
        updated = replace(self, **changes)
        _check_consistency(updated, _Context(updated.source))
        return updated

    def initial_region(self) -> Polygon:
        """Where the initial spread is drawn: a region sized for ``robots`` at ``density``."""
        return placement_region(self.placement, self.placement_origin, self.robots / self.density)

    def border_rings(self) -> list[np.ndarray]:
        """The border as closed polylines (m, 2), metres: exterior first, then obstacles."""
        rings = [self.free_space.exterior, *self.free_space.interiors]
        return [np.asarray(ring.coords) for ring in rings]


class _Context:
    """Carries the file name so every error says where it comes from."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, problem: str) -> ScenarioError:
        return ScenarioError(f"scenario {self.source}: {key}: {problem}")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    context = _Context(path.name)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(f"scenario {path}: no such file") from None
    except IsADirectoryError:
        raise ScenarioError(f"scenario {path}: is a folder, not a scenario file") from None
    except OSError as error:
        raise ScenarioError(f"scenario {path}: cannot be read ({error.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"scenario {path.name}: not a text file (YAML or JSON "
                            "expected)") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        raise ScenarioError(f"scenario {path.name}: {where}not valid YAML or JSON") from None
    if not isinstance(raw, dict):
        raise context.fail("<top>", f"must be a mapping of the keys in docs/scenarios.md, "
                           f"got {_describe(raw)}")
    return scenario_from_dict(raw, source=path.name, default_name=path.stem)


_TOP_KEYS = {"name", "description", "robots", "seed", "spacing", "free_space", "placement",
             "entry", "sensing", "robot", "time", "faults"}
_SECTION_KEYS = {
    "placement": {"region", "origin", "density", "min_separation"},
    "sensing": {"radius", "range_noise", "bearing_noise"},
    "robot": {"radius", "max_speed", "max_turn_rate"},
    "time": {"dt", "max_time"},
}


def _describe(value: Any) -> str:
    """A value as an error line shows it: short, on one line."""
    text = repr(value) if not isinstance(value, (dict, list)) else \
        f"{type(value).__name__} {str(value)[:60]}"
    return text.replace("\n", " ")


def _unknown(raw: dict[str, Any], allowed: set[str], prefix: str, context: _Context) -> None:
    unknown = sorted(str(k) for k in set(raw) - allowed)
    if unknown:
        raise context.fail(prefix + unknown[0],
                           f"unknown key (allowed: {', '.join(sorted(allowed))})")


def scenario_from_dict(raw: dict[str, Any], source: str = "<dict>",
                       default_name: str = "scenario") -> Scenario:
    """Build a validated :class:`Scenario` from a parsed YAML mapping."""
    context = _Context(source)
    _unknown(raw, _TOP_KEYS, "", context)
    robots = _int(raw, "robots", context, minimum=1)
    spacing = _number(raw, "spacing", context, default=1.0, positive=True)
    free_space = _free_space(raw.get("free_space"), context)
    placement_raw = _mapping(raw, "placement", context)
    if "region" not in placement_raw:
        raise context.fail("placement.region", "is required: the shape the robots start in")
    region = _shape(placement_raw.get("region"), "placement.region", context)
    origin = placement_raw.get("origin")
    if origin is None:
        origin = list(region.centroid.coords[0])
    origin = _xy(origin, "placement.origin", context)
    density = _number(placement_raw, "density", context, default=1.0 / spacing ** 2,
                      positive=True, prefix="placement.")
    min_separation = _number(placement_raw, "min_separation", context, default=0.5 * spacing,
                             positive=True, prefix="placement.")
    entry_raw = raw.get("entry")
    entry = None if entry_raw is None else _shape(entry_raw, "entry", context)
    for key, shape in (("placement.region", region), ("entry", entry)):
        if shape is not None and free_space.intersection(shape).area <= 0.0:
            raise context.fail(key, f"must overlap the free space {_bounds(free_space)}, got "
                               f"{_bounds(shape)}")
    placement = region.intersection(free_space)
    entry = placement if entry is None else entry
    sensing_raw = _mapping(raw, "sensing", context)
    sensing = Sensing(
        radius=_number(sensing_raw, "radius", context, default=2.5 * spacing, positive=True,
                       prefix="sensing."),
        range_noise=_number(sensing_raw, "range_noise", context, default=0.10, minimum=0.0,
                            prefix="sensing."),
        bearing_noise=_number(sensing_raw, "bearing_noise", context, default=0.02, minimum=0.0,
                              prefix="sensing."),
    )
    robot_raw = _mapping(raw, "robot", context)
    body = Body(
        radius=_number(robot_raw, "radius", context, default=0.1 * spacing, positive=True,
                       prefix="robot."),
        max_speed=_number(robot_raw, "max_speed", context, default=0.5 * spacing, positive=True,
                          prefix="robot."),
        max_turn_rate=_number(robot_raw, "max_turn_rate", context, default=2.0, positive=True,
                              prefix="robot."),
    )
    time_raw = _mapping(raw, "time", context)
    dt = _number(time_raw, "dt", context, default=0.1, positive=True, prefix="time.")
    max_time = _number(time_raw, "max_time", context, default=600.0, positive=True,
                       prefix="time.")
    faults = _faults(raw.get("faults") or {}, context)
    for key in ("name", "description"):
        if key in raw and not isinstance(raw[key], (str, int)):
            raise context.fail(key, f"must be text, got {_describe(raw[key])}")
    scenario = Scenario(
        name=str(raw.get("name", default_name)),
        description=str(raw.get("description", "")),
        robots=robots,
        seed=_int(raw, "seed", context, default=0, minimum=0),
        spacing=spacing,
        free_space=free_space,
        placement=placement,
        placement_origin=(float(origin[0]), float(origin[1])),
        density=density,
        min_separation=min_separation,
        entry=entry,
        sensing=sensing,
        body=body,
        dt=dt,
        max_time=max_time,
        faults=faults,
        source=source,
    )
    _check_consistency(scenario, context)
    return scenario


def placement_region(region: Polygon, origin: tuple[float, float], area: float) -> Polygon:
    """The part of ``region`` within the disc around ``origin`` whose area is ``area`` (m^2).

    All of ``region`` when it is smaller than that. Lets one scenario serve any robot count at
    the same initial density.
    """
    if region.area <= area:
        return region
    centre = Point(origin)
    low, high = 0.0, math.hypot(*(np.ptp(np.asarray(region.exterior.coords), axis=0))) + \
        centre.distance(region)
    for _ in range(50):
        middle = 0.5 * (low + high)
        if region.intersection(centre.buffer(middle, quad_segs=32)).area < area:
            low = middle
        else:
            high = middle
    return region.intersection(centre.buffer(high, quad_segs=32))


def lattice_capacity(region: Polygon, spacing: float) -> int:
    """At most how many points ``spacing`` metres apart fit in ``region`` (an upper bound).

    Discs of diameter ``spacing`` around such points do not overlap and lie in the region grown
    by half a spacing; no packing of equal discs is denser than the triangle lattice's
    pi / (2 sqrt 3), so the count is at most that area times 2 / (sqrt 3 spacing^2).
    """
    grown = region.buffer(0.5 * spacing).area
    return int(math.floor(grown * 2.0 / (math.sqrt(3.0) * spacing ** 2)))


def _check_consistency(scenario: Scenario, context: _Context) -> None:
    if scenario.robots < 1:
        raise context.fail("robots", f"must be > 0, got {scenario.robots}")
    if scenario.spacing <= 0 or not math.isfinite(scenario.spacing):
        raise context.fail("spacing", f"must be > 0 m, got {scenario.spacing}")
    if scenario.dt <= 0 or not math.isfinite(scenario.dt):
        raise context.fail("time.dt", f"must be > 0 s, got {scenario.dt}")
    for key, value in (("sensing.range_noise", scenario.sensing.range_noise),
                       ("sensing.bearing_noise", scenario.sensing.bearing_noise)):
        if not (math.isfinite(value) and value >= 0.0):
            raise context.fail(key, f"must be >= 0, got {value}")
    if not math.isfinite(scenario.max_time) or scenario.max_time <= 0:
        raise context.fail("time.max_time", f"must be > 0 s, got {scenario.max_time}")
    if scenario.seed < 0:
        raise context.fail("seed", f"must be >= 0, got {scenario.seed}")
    if scenario.sensing.radius <= scenario.spacing:
        raise context.fail("sensing.radius", f"must exceed spacing {scenario.spacing} m to see "
                           f"a neighbour at d_u, got {scenario.sensing.radius}")
    if scenario.body.radius * 2.0 >= scenario.spacing:
        raise context.fail("robot.radius", f"discs of radius {scenario.body.radius} m do not fit "
                           f"at spacing {scenario.spacing} m")
    if scenario.min_separation < 2.0 * scenario.body.radius:
        raise context.fail("placement.min_separation", f"{scenario.min_separation} m would start "
                           f"robots in contact (2 x radius = {2 * scenario.body.radius} m)")
    if scenario.max_time < scenario.dt:
        raise context.fail("time.max_time", f"shorter than one step dt = {scenario.dt} s")
    for key, region in (("placement.region", scenario.placement), ("entry", scenario.entry)):
        if region.is_empty or not scenario.free_space.intersects(region) or \
                scenario.free_space.intersection(region).area <= 0.0:
            raise context.fail(key, f"must overlap the free space "
                               f"{_bounds(scenario.free_space)}, got {_bounds(region)}")
    capacity = lattice_capacity(scenario.free_space, scenario.spacing)
    if scenario.robots > capacity:
        raise context.fail("robots", f"{scenario.robots} robots do not fit in the free space "
                           f"({scenario.free_space.area:.1f} m^2) at spacing d_u = "
                           f"{scenario.spacing:g} m: at most {capacity}")
    usable = scenario.placement.intersection(scenario.free_space)
    room = lattice_capacity(usable, scenario.min_separation)
    if scenario.robots > room:
        raise context.fail("placement.region", f"{scenario.robots} robots do not fit "
                           f"{scenario.min_separation:g} m apart in the placement region "
                           f"({usable.area:.1f} m^2 of free space): at most {room}")
    faults = scenario.faults
    if faults.fail >= scenario.robots and faults.fail:
        raise context.fail("faults.fail", f"must be fewer than the {scenario.robots} robots, "
                           f"got {faults.fail}")
    for key in ("fail", "replace"):
        if getattr(faults, key) < 0:
            raise context.fail(f"faults.{key}", f"must be >= 0, got {getattr(faults, key)}")


def _bounds(region: Polygon) -> str:
    if region.is_empty:
        return "an empty region"
    xmin, ymin, xmax, ymax = region.bounds
    return f"[{xmin:g}, {ymin:g}, {xmax:g}, {ymax:g}]"


def _faults(raw: Any, context: _Context) -> Faults:
    if not isinstance(raw, dict):
        raise context.fail("faults", f"must be a mapping, got {type(raw).__name__}")
    _unknown(raw, {"fail", "fail_at", "replace", "replace_at", "keep_bodies"}, "faults.",
             context)
    if not isinstance(raw.get("keep_bodies", False), bool):
        raise context.fail("faults.keep_bodies", f"must be true or false, got "
                           f"{_describe(raw['keep_bodies'])}")
    def optional_time(key: str) -> float | None:
        return None if raw.get(key) is None else _number(raw, key, context, minimum=0.0,
                                                          prefix="faults.")
    return Faults(fail=_int(raw, "fail", context, default=0, minimum=0, prefix="faults."),
                  fail_at=optional_time("fail_at"),
                  replace=_int(raw, "replace", context, default=0, minimum=0, prefix="faults."),
                  replace_at=optional_time("replace_at"),
                  keep_bodies=bool(raw.get("keep_bodies", False)))


def _mapping(raw: dict[str, Any], key: str, context: _Context) -> dict[str, Any]:
    value = raw.get(key) or {}
    if not isinstance(value, dict):
        raise context.fail(key, f"must be a mapping, got {_describe(value)}")
    if key in _SECTION_KEYS:
        _unknown(value, _SECTION_KEYS[key], f"{key}.", context)
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(float(value))


def _xy(value: Any, key: str, context: _Context) -> tuple[float, float]:
    if not (isinstance(value, (list, tuple)) and len(value) == 2
            and all(_is_number(v) for v in value)):
        raise context.fail(key, f"must be [x, y] (two finite numbers), got {_describe(value)}")
    return float(value[0]), float(value[1])


def _number(raw: dict[str, Any], key: str, context: _Context, default: float | None = None,
            positive: bool = False, minimum: float | None = None, prefix: str = "") -> float:
    value = raw.get(key, default)
    name = prefix + key
    if value is None:
        raise context.fail(name, "is required")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise context.fail(name, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise context.fail(name, f"must be finite, got {value}")
    if positive and value <= 0.0:
        raise context.fail(name, f"must be > 0, got {value:g}")
    if minimum is not None and value < minimum:
        raise context.fail(name, f"must be >= {minimum:g}, got {value:g}")
    return value


def _int(raw: dict[str, Any], key: str, context: _Context, default: int | None = None,
         minimum: int | None = None, prefix: str = "") -> int:
    value = raw.get(key, default)
    name = prefix + key
    if value is None:
        raise context.fail(name, "is required")
    if isinstance(value, bool) or not isinstance(value, int):
        raise context.fail(name, f"must be an integer, got {value!r}")
    if minimum is not None and value < minimum:
        relation = "> 0" if minimum == 1 else f">= {minimum}"
        raise context.fail(name, f"must be {relation}, got {value}")
    return value


def _points(value: Any, key: str, context: _Context) -> list[tuple[float, float]]:
    """A path of [x, y] points and {arc: ...} pieces, expanded to points."""
    if not isinstance(value, list) or not value:
        raise context.fail(key, "must be a non-empty list of [x, y] points or {arc: ...} pieces")
    points: list[tuple[float, float]] = []
    for index, item in enumerate(value):
        where = f"{key}[{index}]"
        if isinstance(item, dict) and set(item) == {"arc"}:
            points.extend(_arc(item["arc"], where, context))
        elif (isinstance(item, (list, tuple)) and len(item) == 2
              and all(_is_number(v) for v in item)):
            points.append((float(item[0]), float(item[1])))
        else:
            raise context.fail(where, f"must be [x, y] or {{arc: ...}}, got {_describe(item)}")
    return points


def _arc(raw: Any, key: str, context: _Context) -> list[tuple[float, float]]:
    if not isinstance(raw, dict):
        raise context.fail(key, "arc must be a mapping with center, radius, from_deg, to_deg")
    _unknown(raw, {"center", "radius", "from_deg", "to_deg"}, f"{key}.arc.", context)
    center = _xy(raw.get("center"), f"{key}.arc.center", context)
    radius = _number(raw, "radius", context, positive=True, prefix=f"{key}.arc.")
    start = math.radians(_number(raw, "from_deg", context, prefix=f"{key}.arc."))
    end = math.radians(_number(raw, "to_deg", context, prefix=f"{key}.arc."))
    count = max(2, int(math.ceil(abs(end - start) * radius / ARC_STEP)) + 1)
    angles = np.linspace(start, end, count)
    return [(center[0] + radius * math.cos(a), center[1] + radius * math.sin(a)) for a in angles]


def _shape(raw: Any, key: str, context: _Context) -> Polygon:
    """One region: {rect: [xmin, ymin, xmax, ymax]}, {circle: {center, radius}} or {polygon}."""
    if not isinstance(raw, dict) or len(raw) != 1:
        raise context.fail(key, f"must be one of {{rect: [...]}}, {{circle: {{...}}}}, "
                           f"{{polygon: [...]}}, got {_describe(raw)}")
    (kind, value), = raw.items()
    if kind == "rect":
        if not (isinstance(value, list) and len(value) == 4 and all(_is_number(v) for v in value)):
            raise context.fail(f"{key}.rect", f"must be [xmin, ymin, xmax, ymax] (four finite "
                               f"numbers), got {_describe(value)}")
        xmin, ymin, xmax, ymax = (float(v) for v in value)
        if xmin >= xmax or ymin >= ymax:
            raise context.fail(f"{key}.rect", f"must have xmin < xmax and ymin < ymax, got "
                               f"{value}")
        return box(xmin, ymin, xmax, ymax)
    if kind == "circle":
        if not isinstance(value, dict):
            raise context.fail(f"{key}.circle", f"must be {{center: [x, y], radius: r}}, got "
                               f"{_describe(value)}")
        _unknown(value, {"center", "radius"}, f"{key}.circle.", context)
        center = _xy(value.get("center"), f"{key}.circle.center", context)
        radius = _number(value, "radius", context, positive=True, prefix=f"{key}.circle.")
        segments = max(16, int(math.ceil(2 * math.pi * radius / ARC_STEP)))
        return Point(float(center[0]), float(center[1])).buffer(
            radius, quad_segs=max(4, segments // 4))
    if kind == "polygon":
        return _polygon(_points(value, f"{key}.polygon", context), f"{key}.polygon", context)
    raise context.fail(key, f"unknown shape {kind!r}; expected rect, circle or polygon")


def _polygon(points: list[tuple[float, float]], key: str, context: _Context) -> Polygon:
    """A simple polygon (no self-intersection, non-zero area) from its vertices."""
    if len(points) < 3:
        raise context.fail(key, f"a polygon needs at least 3 points, got {len(points)}")
    polygon = Polygon(points)
    if polygon.convex_hull.area <= 0.0:
        raise context.fail(key, f"must enclose an area, got {len(points)} points enclosing "
                           f"none")
    if not polygon.is_valid or polygon.area <= 0.0:
        raise context.fail(key, f"must be a simple polygon (its edges may not cross), got "
                           f"{shapely.is_valid_reason(polygon)}")
    return polygon


def _free_space(raw: Any, context: _Context) -> Polygon:
    if not isinstance(raw, dict):
        raise context.fail("free_space", f"is required: {{exterior: <shape>, obstacles: "
                           f"[<shape>, ...]}}, got {_describe(raw)}")
    _unknown(raw, {"exterior", "obstacles"}, "free_space.", context)
    if raw.get("exterior") is None:
        raise context.fail("free_space.exterior", "is required: the walls, a shape")
    exterior = raw.get("exterior")
    if isinstance(exterior, dict):
        outer = _shape(exterior, "free_space.exterior", context)
    else:
        outer = _polygon(_points(exterior, "free_space.exterior", context),
                         "free_space.exterior", context)
    obstacles_raw = raw.get("obstacles") or []
    if not isinstance(obstacles_raw, list):
        raise context.fail("free_space.obstacles", "must be a list of shapes")
    obstacles = [_shape(item, f"free_space.obstacles[{i}]", context)
                 for i, item in enumerate(obstacles_raw)]
    for index, obstacle in enumerate(obstacles):
        if not outer.contains(obstacle):
            raise context.fail(f"free_space.obstacles[{index}]", f"must lie inside the exterior "
                               f"{_bounds(outer)}, got {_bounds(obstacle)}")
        for other in range(index):
            if obstacle.intersects(obstacles[other]):
                raise context.fail(f"free_space.obstacles[{index}]", f"must not touch another "
                                   f"obstacle, got one overlapping obstacles[{other}]")
    polygon = Polygon(outer.exterior.coords, [o.exterior.coords for o in obstacles])
    if not polygon.is_valid or polygon.area <= 0.0:
        raise context.fail("free_space", f"is not a valid polygon with holes "
                           f"({shapely.is_valid_reason(polygon)})")
    # Exterior counter-clockwise, holes clockwise: free space is then on the left of every ring.
    return orient(polygon, sign=1.0)
