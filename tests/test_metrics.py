"""Tests of swarm_world.core.metrics on hand-built configurations with known answers."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from scipy.integrate import quad
from shapely.geometry import Polygon, box

from swarm_world.core import metrics as m

SQRT3 = math.sqrt(3.0)
BIG_ROOM = box(-50.0, -50.0, 50.0, 50.0)  # free space whose walls are far from every robot
R = 5  # hexagon "radius" of the standard patch: 3 R (R + 1) + 1 = 91 robots
MARGIN = 0.5 / SQRT3  # coverage hull margin, units of d_u
DISC = 1.0 / SQRT3  # coverage disc radius, units of d_u
SCENARIOS = Path(__file__).resolve().parents[1] / "ros2_ws" / "scenarios"


def site(q: int, r: int, d_u: float = 1.0) -> np.ndarray:
    """Position of the lattice site with axial coordinates (q, r); rows are horizontal."""
    return np.array([q + r / 2.0, r * SQRT3 / 2.0]) * d_u


def hex_patch(radius: int = R, d_u: float = 1.0) -> np.ndarray:
    """Perfect hexagonal patch centred on the origin, (3 radius (radius + 1) + 1, 2)."""
    return np.array(
        [
            site(q, r, d_u)
            for q in range(-radius, radius + 1)
            for r in range(-radius, radius + 1)
            if abs(q + r) <= radius
        ]
    )


def without(xy: np.ndarray, *points: np.ndarray) -> np.ndarray:
    """xy minus the robots at the given positions (each must exist)."""
    keep = np.ones(len(xy), dtype=bool)
    for p in points:
        hit = np.all(np.isclose(xy, p), axis=1)
        assert hit.sum() == 1
        keep &= ~hit
    return xy[keep]


def vacancy_uncovered_area() -> float:
    """Area (/ d_u^2) a single lattice vacancy leaves uncovered by its 6 neighbours' discs.

    By symmetry 12 wedges of 30 deg; in the wedge towards neighbour (1, 0) a point at distance
    rho, angle t from the vacancy is uncovered while rho^2 - 2 rho cos t + 1 > DISC^2, i.e. for
    rho < cos t - sqrt(cos^2 t - (1 - DISC^2)).
    """

    def rho(t: float) -> float:
        return math.cos(t) - math.sqrt(math.cos(t) ** 2 - (1.0 - DISC**2))

    wedge, _ = quad(lambda t: 0.5 * rho(t) ** 2, 0.0, math.pi / 6.0)
    return 12.0 * wedge


def hexagon_region_area(radius: int = R) -> float:
    """area(H) / d_u^2 for the patch: the hexagon (side radius) buffered by MARGIN."""
    return 1.5 * SQRT3 * radius**2 + 6 * radius * MARGIN + math.pi * MARGIN**2


# ------------------------------------------------------------------------------ perfect patch


def test_perfect_patch_metrics() -> None:
    xy = hex_patch()
    assert len(xy) == 91
    out = m.compute_metrics(xy, d_u=1.0, sensing_radius=1.5, free_space=BIG_ROOM)
    assert out["robots"] == 91
    assert out["within5"] == 1.0
    assert out["within1"] == 1.0
    assert out["nn_mean"] == pytest.approx(1.0, abs=1e-12)
    assert out["nn_std"] == pytest.approx(0.0, abs=1e-12)
    assert out["min_distance"] == pytest.approx(1.0, abs=1e-12)
    assert out["holes"] == 0
    assert out["hole_radii"] == []
    assert out["components"] == 1
    assert out["outside_free_space"] == 0
    assert out["wall_row_count"] == 0
    assert out["wall_row_mean"] is None
    assert out["coverage"] == pytest.approx(1.0, abs=1e-9)


def test_perfect_patch_coordination_histogram() -> None:
    # The 6 corners have 3 neighbours, the 6 (R - 1) other edge robots 4, and the hexagon of
    # radius R - 1 inside, 3 R (R - 1) + 1 robots, has 6 each.
    corners, edges, interior = 6, 6 * (R - 1), 3 * R * (R - 1) + 1
    expected = [0] * 9
    expected[3], expected[4], expected[6] = corners, edges, interior
    out = m.compute_metrics(hex_patch(), 1.0, 1.5, BIG_ROOM)
    assert out["coordination_histogram"] == expected
    mean = (3 * corners + 4 * edges + 6 * interior) / 91
    assert mean == pytest.approx(480 / 91)
    assert out["coordination_mean"] == pytest.approx(mean, abs=1e-12)


def test_metrics_scale_with_d_u() -> None:
    d_u = 0.37
    out = m.compute_metrics(hex_patch(d_u=d_u), d_u, 1.5 * d_u, box(-20, -20, 20, 20))
    assert out["within1"] == 1.0
    assert out["nn_mean"] == pytest.approx(1.0, abs=1e-9)
    assert out["min_distance"] == pytest.approx(1.0, abs=1e-9)
    assert out["coordination_mean"] == pytest.approx(480 / 91, abs=1e-12)
    assert out["holes"] == 0
    assert out["coverage"] == pytest.approx(1.0, abs=1e-9)


def test_result_is_json_friendly_with_exact_keys() -> None:
    out = m.compute_metrics(without(hex_patch(), site(0, 0)), 1.0, 1.5, BIG_ROOM)
    assert set(out) == {
        "robots", "within5", "within1", "nn_mean", "nn_std", "coordination_mean",
        "coordination_histogram", "holes", "hole_radii", "components", "min_distance",
        "outside_free_space", "wall_row_count", "wall_row_mean", "wall_row_std",
        "wall_row_share_ok", "coverage",
    }  # fmt: skip
    for value in out.values():
        assert value is None or type(value) in (int, float, list)
    assert json.loads(json.dumps(out)) == out


# ---------------------------------------------------------------------------------------- holes


def test_one_interior_vacancy_is_one_hole_at_the_site() -> None:
    removed = site(1, -2)
    holes = m.find_holes(without(hex_patch(), removed), 1.0, BIG_ROOM)
    assert len(holes) == 1
    assert holes[0].centre == pytest.approx(tuple(removed), abs=1e-6)
    assert holes[0].radius == pytest.approx(1.0, abs=1e-9)


def test_vacancy_next_to_the_edge_is_still_a_hole() -> None:
    # Second ring from the edge: its six neighbours all exist, four of them on the edge row.
    removed = site(0, R - 1)
    holes = m.find_holes(without(hex_patch(), removed), 1.0, BIG_ROOM)
    assert [h.centre for h in holes] == [pytest.approx(tuple(removed), abs=1e-6)]


def test_two_far_vacancies_are_two_holes() -> None:
    a, b = site(-2, 0), site(2, 0)
    holes = m.find_holes(without(hex_patch(), a, b), 1.0, BIG_ROOM)
    assert len(holes) == 2
    centres = sorted(h.centre for h in holes)
    assert centres[0] == pytest.approx(tuple(a), abs=1e-6)
    assert centres[1] == pytest.approx(tuple(b), abs=1e-6)
    out = m.compute_metrics(without(hex_patch(), a, b), 1.0, 1.5, BIG_ROOM)
    assert out["holes"] == 2
    assert out["hole_radii"] == pytest.approx([1.0, 1.0], abs=1e-9)


def test_two_adjacent_vacancies_merge_into_one_hole() -> None:
    a, b = site(0, 0), site(1, 0)
    holes = m.find_holes(without(hex_patch(), a, b), 1.0, BIG_ROOM)
    assert len(holes) == 1
    # Every point of the double vacancy is within 1 of a remaining robot, and its middle is
    # sqrt(3)/2 from the nearest ones.
    assert SQRT3 / 2 - 1e-9 <= holes[0].radius <= 1.0 + 1e-9
    mid = (a + b) / 2
    assert math.dist(holes[0].centre, mid) <= 0.5 + 1e-9


@pytest.mark.parametrize(
    "removed",
    [site(-2, R), site(-3, R), site(2, -R), site(R, -2), site(-R, 3), site(0, R), site(R, 0)],
    ids=[
        "top-row",
        "top-row-2",
        "bottom-row",
        "slanted-edge",
        "slanted-edge-2",
        "corner",
        "corner-2",
    ],
)
def test_notch_on_the_free_edge_is_not_a_hole(removed: np.ndarray) -> None:
    assert m.find_holes(without(hex_patch(), removed), 1.0, BIG_ROOM) == []


def test_vacancy_over_an_obstacle_is_not_a_hole() -> None:
    # The candidate must lie in free space: a pillar where the robot is missing explains it.
    removed = site(0, 0)
    pillar = shapely.Point(*removed).buffer(0.2)
    free = Polygon(BIG_ROOM.exterior.coords, [pillar.exterior.coords])
    assert m.find_holes(without(hex_patch(), removed), 1.0, free) == []
    assert len(m.find_holes(without(hex_patch(), removed), 1.0, BIG_ROOM)) == 1


def test_large_empty_radius_threshold_suppresses_holes() -> None:
    xy = without(hex_patch(), site(0, 0))
    assert m.find_holes(xy, 1.0, BIG_ROOM, empty_radius=1.01) == []
    assert len(m.find_holes(xy, 1.0, BIG_ROOM, empty_radius=0.99)) == 1


def test_few_or_degenerate_robots_have_no_holes() -> None:
    for xy in (
        np.zeros((0, 2)),
        np.array([[0.0, 0.0]]),
        np.array([[0.0, 0.0], [3.0, 0.0]]),
        np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0]]),  # collinear
        np.array([[1.0, 1.0]] * 4),  # coincident
    ):
        assert m.find_holes(xy, 1.0, BIG_ROOM) == []


# ------------------------------------------------------------------------------------ wall row


def patch_on_wall(radius: int = R) -> tuple[np.ndarray, Polygon]:
    """The patch with its bottom row sqrt(3)/2 above the wall y = 0 of a big room."""
    xy = hex_patch(radius) + np.array([0.0, (radius + 1) * SQRT3 / 2])
    return xy, box(-40.0, 0.0, 40.0, 40.0)


def test_patch_on_a_wall_has_its_bottom_row_as_wall_row() -> None:
    xy, free = patch_on_wall()
    bottom = np.flatnonzero(np.isclose(xy[:, 1], SQRT3 / 2))
    assert len(bottom) == R + 1
    row = m.wall_row(xy, 1.0, free)
    assert row.count == R + 1
    assert sorted(row.indices) == sorted(bottom)
    assert row.distances == pytest.approx(np.full(R + 1, SQRT3 / 2), abs=1e-12)
    assert row.mean == pytest.approx(SQRT3 / 2, abs=1e-12)
    assert row.std == pytest.approx(0.0, abs=1e-12)
    assert row.share_ok == 1.0
    out = m.compute_metrics(xy, 1.0, 1.5, free)
    assert out["wall_row_count"] == R + 1
    assert out["wall_row_mean"] == pytest.approx(0.866, abs=1e-3)
    assert out["wall_row_share_ok"] == 1.0
    assert out["holes"] == 0
    assert out["coverage"] == pytest.approx(1.0, abs=1e-9)


def test_wall_row_quality_counts_misplaced_robots() -> None:
    xy, free = patch_on_wall()
    bottom = np.flatnonzero(np.isclose(xy[:, 1], SQRT3 / 2))
    xy[bottom[2], 1] += 0.1  # 0.966 from the wall: still in the row, off by more than 0.05
    row = m.wall_row(xy, 1.0, free)
    assert row.count == R + 1
    assert row.share_ok == pytest.approx(R / (R + 1))
    assert row.mean == pytest.approx(SQRT3 / 2 + 0.1 / (R + 1), abs=1e-12)


def test_wall_row_threshold_is_1_3_d_u() -> None:
    free = box(0.0, 0.0, 100.0, 100.0)
    xy = np.array([[50.0, 1.29], [50.0, 1.31], [50.0, 50.0]])
    row = m.wall_row(xy, 1.0, free)
    assert row.count == 1
    assert list(row.indices) == [0]
    assert m.wall_row(xy * 2.0, 2.0, box(0.0, 0.0, 200.0, 200.0)).count == 1


def test_wall_row_includes_obstacle_borders_but_not_robots_inside_them() -> None:
    pillar = box(10.0, 10.0, 12.0, 12.0)
    free = Polygon(box(0.0, 0.0, 30.0, 30.0).exterior.coords, [pillar.exterior.coords])
    xy = np.array([[9.2, 11.0], [11.0, 11.5], [20.0, 20.0]])  # beside, inside, far from it
    row = m.wall_row(xy, 1.0, free)
    assert list(row.indices) == [0]
    assert row.distances == pytest.approx([0.8])


def test_no_wall_row() -> None:
    row = m.wall_row(hex_patch(), 1.0, BIG_ROOM)
    assert row.count == 0
    assert row.mean is None and row.std is None and row.share_ok is None
    assert len(row.distances) == 0


def test_missing_robot_in_the_wall_row_is_a_hole_closed_by_the_wall() -> None:
    xy, free = patch_on_wall()
    removed = site(1, -R) + np.array([0.0, (R + 1) * SQRT3 / 2])
    assert removed[1] == pytest.approx(SQRT3 / 2)
    holes = m.find_holes(without(xy, removed), 1.0, free)
    assert len(holes) == 1
    assert holes[0].centre == pytest.approx(tuple(removed), abs=1e-6)
    assert holes[0].radius == pytest.approx(1.0, abs=1e-9)
    # The same notch with the wall far away is open to free space.
    far = box(-40.0, -40.0, 40.0, 40.0)
    assert m.find_holes(without(xy, removed), 1.0, far) == []


def test_vacancy_touching_a_wall_is_closed_by_the_wall() -> None:
    # Five robots on a unit half-circle around c, 0.01 above the wall y = 0 and midway between
    # two boundary samples: the wall must close the whole lower side.
    c = np.array([0.025, 0.01])
    angles = np.radians([0.0, 45.0, 90.0, 135.0, 180.0])
    xy = c + np.column_stack((np.cos(angles), np.sin(angles)))
    holes = m.find_holes(xy, 1.0, box(-40.0, 0.0, 40.0, 40.0))
    assert len(holes) == 1
    assert holes[0].centre == pytest.approx(tuple(c), abs=1e-6)
    assert m.find_holes(xy, 1.0, box(-40.0, -40.0, 40.0, 40.0)) == []


# ------------------------------------------------------------------------------------ coverage


def test_coverage_of_a_vacancy_matches_the_uncovered_area() -> None:
    hole = vacancy_uncovered_area()
    assert 0.562 < hole < 0.866  # between the inner disc of radius 1 - DISC and the cell
    expected = 1.0 - hole / hexagon_region_area()
    xy = without(hex_patch(), site(0, 0))
    assert m.coverage(xy, 1.0, BIG_ROOM) == pytest.approx(expected, abs=1e-5)
    two = without(hex_patch(), site(-2, 0), site(2, 0))
    assert m.coverage(two, 1.0, BIG_ROOM) == pytest.approx(
        1.0 - 2 * hole / hexagon_region_area(), abs=1e-5
    )


def test_coverage_excludes_obstacles_from_both_areas() -> None:
    # A pillar at an empty site: the free space the swarm should cover shrinks by the pillar.
    removed = site(0, 0)
    pillar = shapely.Point(*removed).buffer(0.3, quad_segs=64)
    free = Polygon(BIG_ROOM.exterior.coords, [pillar.exterior.coords])
    xy = without(hex_patch(), removed)
    hole = vacancy_uncovered_area()
    # The pillar (radius 0.3 < 1 - DISC) lies inside the uncovered part of the vacancy.
    expected = 1.0 - (hole - pillar.area) / (hexagon_region_area() - pillar.area)
    assert m.coverage(xy, 1.0, free) == pytest.approx(expected, abs=1e-5)


def test_coverage_of_sparse_robots_is_the_disc_share() -> None:
    # Robots 5 apart on a line: H is a stadium of half-width MARGIN; each disc covers a strip
    # piece of half-length sqrt(DISC^2 - MARGIN^2) = 1/2 plus, at the two ends, the caps.
    xy = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]])
    stadium = 10.0 * 2 * MARGIN + math.pi * MARGIN**2
    seg = DISC**2 * math.asin(MARGIN / DISC) + MARGIN * 0.5  # disc & strip, per side of centre
    covered = 3 * 2 * seg - 2 * (seg - math.pi * MARGIN**2 / 2)  # end robots: half cap instead
    # H's round ends are 32-gons per turn: they lose 0.6 % of the tiny cap area.
    assert m.coverage(xy, 1.0, BIG_ROOM) == pytest.approx(covered / stadium, rel=2e-3)


def test_coverage_does_not_depend_on_the_free_space_object() -> None:
    xy = without(hex_patch(), site(0, 0))
    pillar = box(3.0, 0.2, 3.5, 0.6)
    free = Polygon(BIG_ROOM.exterior.coords, [pillar.exterior.coords])
    twin = shapely.from_wkb(shapely.to_wkb(free))
    assert m.coverage(xy, 1.0, free) == m.coverage(xy, 1.0, twin)
    assert not shapely.is_prepared(free) and not shapely.is_prepared(twin)


def test_coverage_of_robots_exactly_on_a_lattice_by_a_curved_wall_and_an_obstacle() -> None:
    # Exact lattice points give Voronoi cells with zero-length edges, which GEOS's overlay with
    # the curved border refused ("non-noded intersection"); the metric must still be computed,
    # and agree with the same robots moved by a nanometre-scale jitter.
    from swarm_world.core.scenario import load_scenario

    free = load_scenario(SCENARIOS / "obstacle.yaml").free_space
    xy = np.array([site(q, r) + [0.5, 0.0] for q in range(-20, 20) for r in range(12)])
    points = shapely.points(xy)
    xy = xy[shapely.contains(free, points) & (shapely.distance(free.boundary, points) >= 0.5)]
    xy = xy[np.argsort(np.hypot(0.6 * xy[:, 0], xy[:, 1]))[:100]]
    jittered = xy + np.random.default_rng(0).normal(0.0, 1e-7, xy.shape)
    # The fallback's polygonal discs circumscribe the true ones: a little more area.
    covered = m.coverage(xy, 1.0, free)
    assert covered == pytest.approx(m.coverage(jittered, 1.0, free), abs=1e-3)
    assert m.compute_metrics(xy, 1.0, 2.5, free)["coverage"] == covered


# --------------------------------------------------------------------------- noise, components


def test_noisy_lattice_is_within_5_but_not_1_percent() -> None:
    rng = np.random.default_rng(20240611)
    xy = hex_patch() + rng.normal(0.0, 0.01, size=(91, 2))
    assert m.within_share(xy, 1.0, 0.05) == 1.0
    assert m.within_share(xy, 1.0, 0.01) < 1.0
    out = m.compute_metrics(xy, 1.0, 1.5, BIG_ROOM)
    assert out["within5"] == 1.0
    assert out["within1"] < 1.0
    assert out["nn_mean"] == pytest.approx(1.0, abs=0.02)
    assert 0.0 < out["nn_std"] < 0.02
    assert out["holes"] == 0
    assert out["coordination_mean"] == pytest.approx(480 / 91)


def test_two_separated_patches_are_two_components() -> None:
    a = hex_patch(2)
    xy = np.vstack((a, a + np.array([10.0, 0.0])))  # 6 apart edge to edge
    assert m.components(xy, 2.5) == 2
    assert m.components(xy, 7.0) == 1
    assert m.components(xy, 0.5) == len(xy)
    out = m.compute_metrics(xy, 1.0, 2.5, BIG_ROOM)
    assert out["components"] == 2


def test_component_link_is_strict() -> None:
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.5, 0.0]])
    assert m.components(xy, 1.0) == 3
    assert m.components(xy, 1.5) == 2  # 1.0 < 1.5 links; 1.5 does not
    assert m.components(xy, 1.5000001) == 1


def test_components_of_a_long_chain() -> None:
    # Labels must travel along the whole chain, in any index order.
    order = np.random.default_rng(1).permutation(200)
    xy = np.column_stack((np.arange(200.0), np.zeros(200)))[order]
    assert m.components(xy, 1.5) == 1
    assert m.components(np.vstack((xy, [[500.0, 0.0]])), 1.5) == 2


# ----------------------------------------------------------------------------------- free space


def test_outside_free_space_counts_obstacles_exterior_and_radius() -> None:
    pillar = box(10.0, 10.0, 12.0, 12.0)
    free = Polygon(box(0.0, 0.0, 30.0, 30.0).exterior.coords, [pillar.exterior.coords])
    xy = np.array(
        [
            [5.0, 5.0],  # fine
            [11.0, 11.0],  # inside the pillar
            [-1.0, 5.0],  # beyond the outer wall
            [0.1, 20.0],  # centre inside, disc of 0.25 crosses the wall
            [0.25, 25.0],  # disc of 0.25 just touches the wall: still inside
            [9.8, 11.0],  # 0.2 from the pillar
        ]
    )
    assert m.outside_free_space(xy, free) == 2
    assert m.outside_free_space(xy, free, robot_radius=0.25) == 4
    out = m.compute_metrics(xy, 1.0, 2.5, free, robot_radius=0.25)
    assert out["outside_free_space"] == 4


def test_patch_with_one_robot_outside() -> None:
    xy, free = patch_on_wall()
    xy = np.vstack((xy, [[0.0, -0.5]]))
    assert m.compute_metrics(xy, 1.0, 1.5, free)["outside_free_space"] == 1


# ------------------------------------------------------------------------------- small inputs


def test_nearest_distances_pads_with_inf() -> None:
    assert m.nearest_distances(np.zeros((0, 2))).shape == (0, 2)
    assert np.all(np.isinf(m.nearest_distances(np.array([[1.0, 2.0]]))))
    nd = m.nearest_distances(np.array([[0.0, 0.0], [3.0, 4.0]]), k=2)
    assert nd[:, 0] == pytest.approx([5.0, 5.0])
    assert np.all(np.isinf(nd[:, 1]))
    nd = m.nearest_distances(np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]]), k=2)
    assert nd == pytest.approx(np.array([[1.0, 3.0], [1.0, 2.0], [2.0, 3.0]]))


def test_min_pairwise_distance() -> None:
    assert m.min_pairwise_distance(np.zeros((0, 2))) == math.inf
    assert m.min_pairwise_distance(np.array([[1.0, 1.0]])) == math.inf
    assert m.min_pairwise_distance(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 4.5]])) == 0.5


def test_within_share_needs_two_good_neighbours() -> None:
    line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert m.within_share(line, 1.0, 0.05) == pytest.approx(1 / 3)
    assert m.within_share(line[:2], 1.0, 0.05) == 0.0
    assert m.within_share(np.zeros((0, 2)), 1.0, 0.05) == 0.0
    # 4.9 % off passes 5 %, 5.1 % does not.
    assert m.within_share(np.array([[0.0, 0.0], [1.049, 0.0], [-1.0, 0.0]]), 1.0, 0.05) == (
        pytest.approx(1 / 3)
    )
    assert m.within_share(np.array([[0.0, 0.0], [1.051, 0.0], [-1.0, 0.0]]), 1.0, 0.05) == 0.0


def test_coordination_counts_others_within_radius() -> None:
    xy = np.array([[0.0, 0.0], [1.1, 0.0], [0.0, 1.2], [5.0, 5.0]])
    assert list(m.coordination(xy, 1.0)) == [1, 1, 0, 0]
    assert list(m.coordination(xy, 1.0, radius=1.3)) == [2, 1, 1, 0]
    assert len(m.coordination(np.zeros((0, 2)), 1.0)) == 0


def test_no_robots() -> None:
    out = m.compute_metrics(np.zeros((0, 2)), 1.0, 2.5, BIG_ROOM)
    assert out == {
        "robots": 0, "within5": 0.0, "within1": 0.0, "nn_mean": None, "nn_std": None,
        "coordination_mean": None, "coordination_histogram": [0] * 9, "holes": 0,
        "hole_radii": [], "components": 0, "min_distance": None, "outside_free_space": 0,
        "wall_row_count": 0, "wall_row_mean": None, "wall_row_std": None,
        "wall_row_share_ok": None, "coverage": 0.0,
    }  # fmt: skip
    assert m.coverage([], 1.0, BIG_ROOM) == 0.0


def test_one_robot() -> None:
    out = m.compute_metrics(np.array([[1.0, 2.0]]), 1.0, 2.5, BIG_ROOM)
    assert out["robots"] == 1
    assert out["within5"] == 0.0
    assert out["nn_mean"] is None and out["min_distance"] is None
    assert out["coordination_mean"] == 0.0
    assert out["coordination_histogram"] == [1] + [0] * 8
    assert out["components"] == 1
    assert out["holes"] == 0
    assert out["coverage"] == pytest.approx(1.0)  # H: disc of MARGIN < DISC


def test_two_robots() -> None:
    out = m.compute_metrics(np.array([[0.0, 0.0], [1.0, 0.0]]), 1.0, 2.5, BIG_ROOM)
    assert out["within5"] == 0.0  # one neighbour only
    assert out["nn_mean"] == pytest.approx(1.0)
    assert out["min_distance"] == pytest.approx(1.0)
    assert out["components"] == 1
    assert out["coordination_histogram"][1] == 2
    # The discs meet MARGIN off the segment's midpoint: the stadium is covered exactly.
    assert out["coverage"] == pytest.approx(1.0, abs=1e-9)


def test_three_collinear_robots() -> None:
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    out = m.compute_metrics(xy, 1.0, 2.5, BIG_ROOM)
    assert out["within5"] == pytest.approx(1 / 3)
    assert out["coordination_mean"] == pytest.approx(4 / 3)
    assert out["holes"] == 0
    assert out["components"] == 1
    assert out["coverage"] == pytest.approx(1.0, abs=1e-9)


def test_coincident_robots_do_not_crash() -> None:
    xy = np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [2.0, 1.0]])
    out = m.compute_metrics(xy, 1.0, 2.5, BIG_ROOM)
    assert out["min_distance"] == 0.0
    assert out["holes"] == 0
    assert out["components"] == 1
    assert out["coverage"] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("below", [math.inf, 0.3, 0.05, 0.0, 5.0])
def test_min_pairwise_distance_below_is_the_running_minimum_bit_for_bit(below: float) -> None:
    from scipy.spatial import cKDTree
    rng = np.random.default_rng(9)
    xy = rng.uniform(0, 20, (800, 2))
    for points in (xy, np.vstack((xy, xy[:1])), xy[:1], xy[:0]):
        expected = min(below, m.min_pairwise_distance(points))
        assert m.min_pairwise_distance_below(points, below) == expected
        if len(points):
            assert m.min_pairwise_distance_below(points, below, cKDTree(points)) == expected
            # Candidates holding every pair closer than below (and many more): no tree.
            pairs = cKDTree(points).query_pairs(6.0, output_type="ndarray").reshape(-1, 2)
            assert m.min_pairwise_distance_below(points, below,
                                                 candidates=(pairs[:, 0], pairs[:, 1])) == expected


def test_still_share_counts_the_robots_that_moved_less_than_the_limit() -> None:
    before = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    after = before + np.array([[0.0, 0.0], [0.009, 0.0], [0.0, 0.011], [0.0, 0.01]])
    # Moved 0, 0.009, 0.011 and 0.010 m: below a 0.01 m limit only the first two (0.010 is not).
    assert m.still_share(before, after, 0.01) == 0.5
    assert m.still_share(before, after, 0.02) == 1.0
    assert m.still_share(before, before, 0.0) == 0.0  # "less than" nothing: none
    assert m.still_share(np.zeros((0, 2)), np.zeros((0, 2)), 0.01) == 1.0


def test_still_share_is_one_exactly_when_the_largest_move_is_below_the_limit() -> None:
    # The world's stillness test with still_share 1.0 must be the one it had before:
    # the largest displacement below 1% of d_u.
    rng = np.random.default_rng(3)
    for _ in range(200):
        before = rng.uniform(0.0, 10.0, size=(30, 2))
        after = before + rng.normal(0.0, 0.004, size=(30, 2))
        largest = float(np.max(np.hypot(*(after - before).T)))
        assert (m.still_share(before, after, 0.01) == 1.0) == (largest < 0.01)
    after[4] = np.nan
    assert m.still_share(before, after, 0.01) < 1.0


def test_still_share_refuses_snapshots_of_different_swarms() -> None:
    with pytest.raises(ValueError, match="different swarms"):
        m.still_share(np.zeros((3, 2)), np.zeros((4, 2)), 0.01)
