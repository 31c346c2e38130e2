"""The default law on hand-built configurations with known answers (no simulation).

Every configuration is in the robot's body frame: the robot at the origin, neighbours as the
filter would report them, a wall as a foot point and a direction (free space on its left).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_robot.core import lattice_law as law_module
from swarm_robot.core.estimator import BorderEstimate, NeighbourEstimate
from swarm_robot.core.law import Perception
from swarm_robot.core.planar import SQRT3, apex, rotation

PARAMS = law_module.LatticeParams()
SB = PARAMS.sensing_radius


def sites_around(origin: np.ndarray, theta: float = 0.0, radius: float = SB + 1.0
                 ) -> np.ndarray:
    """The other robots of a perfect lattice at angle ``theta`` whose robot-free site is
    ``origin``: the robot sits at (0, 0), displaced by ``-origin`` from its own site."""
    basis = rotation(theta) @ np.array([[1.0, 0.5], [0.0, SQRT3 / 2]])
    n = np.array([(i, j) for i in range(-6, 7) for j in range(-6, 7) if (i, j) != (0, 0)],
                 dtype=float)
    points = n @ basis.T + origin
    return points[np.hypot(*points.T) < radius]


def without(points: np.ndarray, sites: np.ndarray) -> np.ndarray:
    """``points`` but those on any of ``sites`` (a hole cut into a lattice)."""
    for site in sites:
        points = points[np.hypot(*(points - site).T) > 1e-6]
    return points


def perception(points, feet=(), tangents=(), sigma: float = 0.005) -> Perception:
    """What a robot would see: neighbours within SB (never itself) and the borders."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    distance = np.hypot(*points.T)
    points = points[(distance > 1e-6) & (distance < SB)]
    feet = np.asarray(feet, dtype=float).reshape(-1, 2)
    border = BorderEstimate(feet, np.asarray(tangents, dtype=float).reshape(-1),
                            np.hypot(feet[:, 0], feet[:, 1]))
    return Perception(NeighbourEstimate(points, np.full(len(points), sigma),
                                        np.full(len(points), 100)), border)


def law(**changes) -> law_module.LatticeLaw:
    return law_module.LatticeLaw(law_module.LatticeParams(**changes), np.random.default_rng(0))


def wall_lattice(height: float = SQRT3 / 2, shift: float = 0.0) -> np.ndarray:
    """The other robots of a wall-aligned lattice, wall at y = -height, first row sqrt(3)/2 above.

    The robot (origin) is ``shift`` along its row from its own (robot-free) site.
    """
    own_row = round(height / (SQRT3 / 2)) - 1
    rows = np.array([(i + 0.5 * ((j - own_row) % 2) - shift, -height + SQRT3 / 2 * (1 + j))
                     for j in range(0, 5) for i in range(-5, 6)
                     if (i, j) != (0, own_row)])
    return rows


def test_grid_tables_are_consistent() -> None:
    assert tuple(law_module.GRID_OFFSETS[0]) == (0, 0)
    assert np.all(np.diff(law_module.GRID_DISTANCES) >= -1e-12)  # nearest first
    for k, row in enumerate(law_module.GRID_NEIGHBOURS):
        for direction, neighbour in enumerate(row):
            if neighbour >= 0:
                # Neighbourhood is symmetric: the opposite direction leads back.
                assert law_module.GRID_NEIGHBOURS[neighbour][(direction + 3) % 6] == k
    assert np.all(law_module.GRID_NEIGHBOURS[0] >= 0)


@pytest.mark.parametrize("theta", [0.0, 0.3, -0.7, 1.2])
@pytest.mark.parametrize("shift", [(0.0, 0.0), (0.23, -0.41), (-0.5, 0.3)])
def test_the_fit_recovers_a_rotated_translated_lattice(theta: float, shift) -> None:
    points = sites_around(np.array(shift), theta)
    points = points[np.hypot(*points.T) < SB]
    fit = law_module.fit_lattice(points, [], PARAMS)
    assert fit is not None
    assert fit.order == pytest.approx(1.0, abs=1e-9)
    fitted = math.atan2(fit.basis[1, 0], fit.basis[0, 0])
    assert law_module._wrap_sixth(fitted - theta) == pytest.approx(0.0, abs=1e-9)
    # Every neighbour sits exactly on a site of the fit.
    sites = fit.sites(fit.nearest_index(points))
    assert np.max(np.hypot(*(sites - points).T)) < 1e-9


def test_a_robot_on_its_site_in_a_perfect_lattice_stays() -> None:
    robot = law()
    for _ in range(5):
        decision = robot.decide(perception(sites_around(np.zeros(2), 0.4)))
        assert decision.mode == "rest"
        assert decision.target is None


def test_a_displaced_robot_is_sent_back_to_its_site() -> None:
    displacement = np.array([0.12, -0.07])
    decision = law().decide(perception(sites_around(-displacement, 0.2)))
    assert decision.mode == "triangles"
    np.testing.assert_allclose(decision.target, -displacement, atol=1e-9)


def test_a_vacancy_next_to_the_robot_has_the_known_counts() -> None:
    points = sites_around(np.zeros(2))
    vacancy = np.array([1.0, 0.0])
    points = without(points, [vacancy])
    view = perception(points)
    fit = law_module.fit_lattice(view.neighbours.positions, [], PARAMS)
    sites = law_module.survey(fit, view.neighbours.positions, [], PARAMS)
    row = int(np.argmin(np.hypot(*(sites.positions - vacancy).T)))
    assert not sites.occupied[row]
    # The vacancy: six neighbours, one of them the robot itself, which is not counted.
    assert sites.score[row] == 5
    # The robot's own site: six neighbours, one of them the vacancy.
    assert sites.score[0] == 5
    assert sites.available()[row]
    assert not sites.available()[1 if row != 1 else 2]  # an occupied neighbour site


def test_surface_tension_moves_a_dangling_robot_into_a_notch() -> None:
    # A flat top surface (the row y = 0 and those below it) with a notch at (2, 0); the robot
    # hangs above it at (1.5, 0.87), so its only neighbour is (1, 0). The notch has four.
    rows = np.array([(i + 0.5 * (j % 2), -SQRT3 / 2 * j) for j in range(4) for i in range(-5, 6)])
    rows = rows[~((rows[:, 0] == 2.0) & (rows[:, 1] == 0.0))]
    robot_at = np.array([1.5, SQRT3 / 2])
    decision = law(claim_probability=1.0).decide(perception(rows - robot_at))
    assert decision.mode == "move"
    np.testing.assert_allclose(decision.target, np.array([2.0, 0.0]) - robot_at, atol=1e-6)


def _ledge() -> tuple[np.ndarray, np.ndarray]:
    """A swarm on a wall (y = -sqrt 3) whose second row has a notch at (-2, 0) and an empty
    site at (-1, 0), and a robot on the ledge at the origin; the world as the robot sees it."""
    wall_row = [(x, -SQRT3 / 2) for x in (-4.5, -3.5, -2.5, -1.5, -0.5, 0.5)]
    above = [(-4.0, 0.0), (-3.0, 0.0), (-2.5, SQRT3 / 2), (-3.0, SQRT3), (-2.0, SQRT3)]
    return np.array(wall_row + above), np.array([(0.0, -SQRT3)])


def test_surface_drift_slides_a_ledge_robot_toward_a_notch_it_cannot_see() -> None:
    # The robot sees three robots below it: the notch's ring is beyond its sight, so the notch
    # scores 1 to it, and surface tension finds nothing worth a move.
    points, feet = _ledge()
    view = perception(points, feet=feet, tangents=[0.0])
    decision = law(claim_probability=1.0, migrate_probability=0.0).decide(view)
    assert decision.mode == "drift"
    np.testing.assert_allclose(decision.target, [-1.0, 0.0], atol=0.02)
    # One site on, the notch's whole ring is in view and scores 4 against 2: surface tension.
    view = perception(points - [-1.0, 0.0], feet=feet - [-1.0, 0.0], tangents=[0.0])
    decision = law(claim_probability=1.0, migrate_probability=0.0).decide(view)
    assert decision.mode == "move"
    np.testing.assert_allclose(decision.target, [-1.0, 0.0], atol=0.02)
    # Without the rule, the ledge robot stays where it is.
    unmoved = law(claim_probability=1.0, migrate_probability=0.0, surface_drift=False)
    assert unmoved.decide(perception(points, feet=feet, tangents=[0.0])).mode == "rest"


def test_surface_drift_leaves_a_robot_on_a_straight_edge_and_a_symmetric_ledge() -> None:
    # On the straight top edge of a lattice a robot is in four triangles: never drifts.
    rows = np.array([(i + 0.5 * (j % 2), -SQRT3 / 2 * j) for j in range(4) for i in range(-5, 6)])
    rows = rows[np.hypot(*rows.T) > 1e-6]
    robot = law(claim_probability=1.0, migrate_probability=0.0)
    assert robot.decide(perception(rows)).mode == "rest"
    # An adatom in the middle of a long top row: as many robots on either side.
    adatom = np.array([0.5, SQRT3 / 2])
    rows = np.array([(i + 0.5 * (j % 2), -SQRT3 / 2 * j) for j in range(4) for i in range(-5, 7)])
    assert robot.decide(perception(rows - adatom)).mode == "rest"


def test_surface_drift_does_not_swing_a_robot_back_over_a_mound() -> None:
    # A robot in a dimple of a mound's top row (x = -1, 0, 1) sees more robots on the far side
    # of the mound's middle wherever it stands: it drifts across once, and not back.
    mound = np.array([(x, -SQRT3 / 2 * j) for j in range(4)
                      for x in np.arange(-1.0 - 0.5 * j, 1.0 + 0.5 * j + 0.1)])
    robot = law(claim_probability=1.0, migrate_probability=0.0)
    start = np.array([-0.5, SQRT3 / 2])
    decision = robot.decide(perception(mound - start))
    assert decision.mode == "drift"
    np.testing.assert_allclose(decision.target, [1.0, 0.0], atol=0.02)
    robot.carry((np.eye(2), -np.array([1.0, 0.0])))  # the robot moved one site along +x
    assert robot.decide(perception(mound - start - [1.0, 0.0])).mode == "rest"
    # A fresh robot at the second dimple would drift back: the memory is what stops it.
    fresh = law(claim_probability=1.0, migrate_probability=0.0)
    assert fresh.decide(perception(mound - start - [1.0, 0.0])).mode == "drift"


@pytest.mark.parametrize("height", [0.6, 0.866, 1.2])
def test_p_v_holds_a_wall_row_robot_at_sqrt3_over_2(height: float) -> None:
    """Two row neighbours at +-d_u, a wall below: the target is sqrt(3)/2 above the wall."""
    neighbours = [(-1.0, SQRT3 / 2 - height), (1.0, SQRT3 / 2 - height)]
    view = perception(neighbours, feet=[(0.0, -height)], tangents=[0.0])
    decision = law().decide(view)
    # Resting means already within the stop threshold of the target.
    target = np.zeros(2) if decision.target is None else decision.target
    tolerance = PARAMS.stop_floor if decision.target is None else 1e-9
    assert target[1] + height == pytest.approx(SQRT3 / 2, abs=tolerance)
    assert target[0] == pytest.approx(0.0, abs=tolerance)


def test_without_wall_points_a_wall_only_bounds_the_sites() -> None:
    """A first-row robot 0.6 above a wall under a row of robots: with the virtual points its
    target is sqrt(3)/2 above the wall; without them only the robot-robot triangles above it
    count, and those hold it where the lattice of robots puts it."""
    height = 0.6
    # Row neighbours at +-d_u, the row above at sqrt(3)/2 over them: three robot triangles on
    # the robot's site (the wall is 0.6 below it, so the two sites below are the border's).
    neighbours = [(-1.0, 0.0), (1.0, 0.0), (-0.5, SQRT3 / 2), (0.5, SQRT3 / 2)]
    view = perception(neighbours, feet=[(0.0, -height)], tangents=[0.0])
    borders = law_module.border_lines(view, PARAMS)
    fit = law_module.fit_lattice(view.neighbours.positions, borders, PARAMS)
    sites = law_module.survey(fit, view.neighbours.positions, borders, PARAMS)
    with_points = law_module.triangle_target(0, sites, view.neighbours.positions, borders,
                                             PARAMS)
    without = law_module.triangle_target(0, sites, view.neighbours.positions, borders,
                                         law_module.LatticeParams(wall_points=False))
    # With them: the two wall triangles pull the mean apex toward sqrt(3)/2 over the wall.
    assert len(with_points.pairs) == 6
    assert with_points.target[1] > 0.05  # up, away from a wall nearer than sqrt(3)/2
    # Without them: only the three triangles of robots; their apexes are the robot's own site.
    assert len(without.pairs) == 3
    np.testing.assert_allclose(without.target, [0.0, 0.0], atol=1e-9)
    assert all(member is not None for pair in without.pairs for member in pair)


def _wall_row_view(height: float, shift: float = 0.0) -> Perception:
    """A first-row robot ``height`` above a straight wall (y = -height), ``shift`` along the
    row from its place: row neighbours at +-d_u, the row above at sqrt(3)/2 over them."""
    row = SQRT3 / 2 - height
    neighbours = [(x - shift, row) for x in (-2.0, -1.0, 1.0, 2.0)]
    neighbours += [(x - shift, row + SQRT3 / 2) for x in (-1.5, -0.5, 0.5, 1.5)]
    return perception(neighbours, feet=[(0.0, -height)], tangents=[0.0])


def test_springs_hold_a_wall_row_robot_on_its_place() -> None:
    """By a straight wall the springs' rest is the lattice's: sqrt(3)/2 above the wall, on
    the row."""
    view = _wall_row_view(SQRT3 / 2)
    borders = law_module.border_lines(view, PARAMS)
    target, bonded = law_module.spring_target(view.neighbours.positions, borders, 1.0)
    np.testing.assert_allclose(target, [0.0, 0.0], atol=1e-6)
    # Bonded: the two row neighbours and the two above, not those 2 d_u away.
    assert sorted(np.hypot(*view.neighbours.positions[bonded].T).round(3).tolist()) == [1.0] * 4


@pytest.mark.parametrize("height, shift", [(0.6, 0.0), (1.1, 0.0), (SQRT3 / 2, 0.2)])
def test_springs_send_a_displaced_wall_row_robot_back(height: float, shift: float) -> None:
    view = _wall_row_view(height, shift)
    borders = law_module.border_lines(view, PARAMS)
    target, _ = law_module.spring_target(view.neighbours.positions, borders, 1.0)
    # Its place is (-shift, sqrt(3)/2 - height) from where it stands.
    np.testing.assert_allclose(target, [-shift, SQRT3 / 2 - height], atol=0.02)


def test_springs_let_the_wall_row_leave_the_sites_of_a_grain() -> None:
    """A robot 0.45 above a wall under two neighbours 1.5 d_u apart, 0.95 above the wall
    (a row of a grain that leaves a curved wall): the lattice law puts it on the wall row's
    site, sqrt(3)/2 above the wall, crowding a neighbour; the springs keep it
    in the gap, between the bonds pulling it down toward d_u from both (0.29 above the wall)
    and the wall's push up toward 0.5 d_u."""
    neighbours = [(-0.75, 0.5), (0.75, 0.5)]
    view = perception(neighbours, feet=[(0.0, -0.45)], tangents=[0.0])
    on_site = law().decide(view).target
    assert on_site[1] + 0.45 == pytest.approx(SQRT3 / 2, abs=0.05)
    gaps = np.hypot(*(np.array(neighbours) - on_site).T)
    assert gaps.min() < 0.8
    decision = law(border_springs=1.3).decide(view)
    assert decision.mode == "spring"
    assert decision.target[0] == pytest.approx(0.0, abs=1e-9)
    assert 0.29 < decision.target[1] + 0.45 < 0.5
    assert np.hypot(*(np.array(neighbours) - decision.target).T).min() > 0.85


def test_springs_are_off_by_default_and_far_from_a_border() -> None:
    view = _wall_row_view(SQRT3 / 2, 0.2)
    assert law().decide(view).mode != "spring"
    far = perception(sites_around(np.array([0.1, 0.0])), feet=[(0.0, -2.0)], tangents=[0.0])
    assert law(border_springs=1.3).decide(far).mode != "spring"


def test_p_v_is_the_paper_midpoint_projected_on_the_wall() -> None:
    line = law_module.BorderLine(np.array([0.0, -0.9]), 0.0, 0.9, True)
    robot, neighbour = np.zeros(2), np.array([1.0, 0.0])
    # The site below the robot and its row neighbour is their midpoint, moved down the row.
    midpoint = line.project(0.5 * (robot + neighbour))[0]
    np.testing.assert_allclose(midpoint, [0.5, -0.9], atol=1e-12)
    assert line.height(np.array([[0.0, 0.0]]))[0] == pytest.approx(0.9)


def test_a_wall_aligns_the_fit_of_a_first_row_robot() -> None:
    # The neighbours' row is tilted by 8 degrees; a first-row robot takes the wall's direction.
    tilt = math.radians(8.0)
    neighbours = [rotation(tilt) @ np.array([x, 0.0]) for x in (-1.0, 1.0)]
    view = perception(neighbours, feet=[(0.0, -0.9)], tangents=[0.0])
    borders = law_module.border_lines(view, PARAMS)
    fit = law_module.fit_lattice(view.neighbours.positions, borders, PARAMS)
    assert fit.aligned is not None
    assert math.atan2(fit.basis[1, 0], fit.basis[0, 0]) == pytest.approx(0.0, abs=1e-12)
    # And the wall line is a row: the site below the robot lies on it.
    below = fit.sites(fit.nearest_index(np.array([[0.0, -0.9]])))[0]
    assert below[1] == pytest.approx(-0.9, abs=1e-9)


def test_a_bend_bounds_the_sites_but_does_not_steer_the_rows() -> None:
    """The same first-row robot as above, its wall seen to turn (a bowl or an obstacle): with
    ``bend_turn`` set, a wall turning faster is a bend. It neither snaps nor aligns the rows,
    which keep the neighbours' tilt, and gives no virtual points; its sites stay the border's.
    One turning slower, or not seen to turn (NaN), still steers."""
    tilt = math.radians(8.0)
    neighbours = [rotation(tilt) @ np.array([x, 0.0]) for x in (-1.0, 1.0)]
    params = law_module.LatticeParams(bend_turn=0.1)

    def fit_with(turn: float):
        view = perception(neighbours, feet=[(0.0, -0.9)], tangents=[0.0])
        view = Perception(view.neighbours, BorderEstimate(
            view.border.feet, view.border.tangents, view.border.distances, np.array([turn])))
        borders = law_module.border_lines(view, params)
        return borders, law_module.fit_lattice(view.neighbours.positions, borders, params)

    for turn in (0.05, -0.05, math.nan):
        borders, fit = fit_with(turn)
        assert not borders[0].bend and fit.aligned is not None
        assert math.atan2(fit.basis[1, 0], fit.basis[0, 0]) == pytest.approx(0.0, abs=1e-12)
    for turn in (0.2, -0.6):
        borders, fit = fit_with(turn)
        assert borders[0].bend and fit.aligned is None
        # The bonds' 8 degrees, pulled by a tenth of the border's weight toward 0 at most.
        rows = math.atan2(fit.basis[1, 0], fit.basis[0, 0])
        assert math.radians(6.0) < rows <= tilt + 1e-12
        sites = law_module.survey(fit, np.asarray(neighbours), borders, params)
        assert np.any(sites.border >= 0)  # the border still owns the sites next to it
        triangles = law_module.triangle_target(0, sites, np.asarray(neighbours), borders,
                                               params)
        assert all(member is not None for pair in triangles.pairs for member in pair)
        assert len(triangles.pairs) == 0  # two robots in a row form no triangle on their own
    # Off: no border is a bend, whatever it turns.
    view = perception(neighbours, feet=[(0.0, -0.9)], tangents=[0.0])
    view = Perception(view.neighbours, BorderEstimate(
        view.border.feet, view.border.tangents, view.border.distances, np.array([5.0])))
    assert not law_module.border_lines(view, law_module.LatticeParams(bend_turn=0.0))[0].bend


def test_the_mean_apex_is_unbiased_under_noise_where_one_nearest_pair_is_not() -> None:
    """The robot on its site, the six neighbours seen with 5% noise, many times.

    The mean apex over all six triangles stays centred and at d_u from the true neighbours;
    the paper's single pair, chosen by noisy nearest distance, does not (its triangle is built
    on the two neighbours whose errors happen to bring them nearest).
    """
    rng = np.random.default_rng(3)
    ring = np.array([[math.cos(a), math.sin(a)] for a in np.arange(6) * math.pi / 3])
    ours, paper = [], []
    for _ in range(400):
        seen = ring + 0.05 * rng.standard_normal(ring.shape)
        decision = law(rest_floor=0.0001, stop_floor=0.0001, stop_sigmas=0.01,
                       rest_sigmas=0.01).decide(perception(seen, sigma=0.0001))
        target = np.zeros(2) if decision.target is None else decision.target
        ours.append(np.hypot(*(ring - target).T).mean())
        # The paper's choice: the nearest neighbour, then the one minimising the path.
        distance = np.hypot(*seen.T)
        first = int(np.argmin(distance))
        path = np.hypot(*(seen - seen[first]).T) + distance
        path[first] = np.inf
        second = int(np.argmin(path))
        point = apex(seen[first], seen[second], np.zeros(2), 1.0)
        paper.append(np.hypot(*(ring[[first, second]] - point).T).mean())
    assert np.mean(ours) == pytest.approx(1.0, abs=0.004)
    assert abs(np.mean(paper) - 1.0) > 0.015


def test_a_vacancy_in_the_wall_row_draws_the_robot_above_it_down() -> None:
    # Robot in the second row; the wall-row site below-right of it is empty.
    height = SQRT3  # the robot's height above the wall
    points = wall_lattice(height)
    vacancy = np.array([0.5, -SQRT3 / 2])
    points = without(points, [vacancy])
    view = perception(points, feet=[(0.0, -height)], tangents=[0.0])
    decision = law(migrate_probability=1.0, claim_probability=0.0).decide(view)
    assert decision.mode == "migrate"
    np.testing.assert_allclose(decision.target, vacancy, atol=0.02)


def test_a_vacancy_above_the_robot_does_not_draw_it_up() -> None:
    # The same vacancy seen from the wall row below it: moving up would send the vacancy down.
    height = SQRT3 / 2
    points = wall_lattice(height)
    vacancy = np.array([0.5, SQRT3 / 2])
    points = without(points, [vacancy])
    view = perception(points, feet=[(0.0, -height)], tangents=[0.0])
    decision = law(migrate_probability=1.0, claim_probability=0.0).decide(view)
    assert decision.mode == "rest"


def test_a_hole_of_three_sites_below_draws_a_robot_of_its_rim_down() -> None:
    # Robot in the third row; the two second-row sites below it and the first-row one under
    # them are empty: every site of the hole has two empty neighbours, and its rim still
    # moves it up to the free surface one step at a time.
    height = SQRT3
    points = wall_lattice(height + SQRT3 / 2)
    points = without(points, np.array([[-0.5, -SQRT3 / 2], [0.5, -SQRT3 / 2], [0.0, -SQRT3]]))
    view = perception(points, feet=[(0.0, -height - SQRT3 / 2)], tangents=[0.0])
    assert law(migrate_probability=1.0, claim_probability=0.0).decide(view).mode == "migrate"
    # Single vacancies only (the old rule): the same robot stays.
    stays = law(migrate_probability=1.0, claim_probability=0.0, migrate_cluster=1)
    assert stays.decide(view).mode != "migrate"


def test_deep_inside_a_vacancy_is_stepped_into_either_way() -> None:
    # No border and no free surface in view: nothing says which way the free surface is, so
    # the vacancy random-walks (any robot next to it may step in) until one comes into view.
    for direction in range(6):
        angle = direction * math.pi / 3
        vacancy = np.array([math.cos(angle), math.sin(angle)])
        points = without(sites_around(np.zeros(2)), [vacancy])
        decision = law(migrate_probability=1.0, claim_probability=0.0).decide(perception(points))
        assert decision.mode == "migrate"
        np.testing.assert_allclose(decision.target, vacancy, atol=0.02)


@pytest.mark.parametrize("unseen_unknown", [False, True])
def test_a_vacancy_toward_the_free_surface_is_not_stepped_into(unseen_unknown: bool) -> None:
    # Deep in a patch whose free surface is in view beyond the vacancy: stepping in would move
    # the vacancy away from the surface. Counting the sites out of view as unknown must not
    # make the free surface an enclosed hole: what is held round it leaves half a turn open.
    vacancy = np.array([1.0, 0.0])
    points = sites_around(np.zeros(2))
    points = points[(np.hypot(*(points - vacancy).T) > 1e-6) & (points[:, 0] < 1.6)]
    decision = law(migrate_probability=1.0, claim_probability=0.0,
                   unseen_unknown=unseen_unknown).decide(perception(points))
    assert decision.mode != "migrate"


def test_a_hole_of_three_sites_whose_far_rim_is_out_of_view_is_stepped_into() -> None:
    # Deep inside, a hole of three sites: (1, 0) next to the robot and (1.5, +-sqrt3/2) beyond
    # it. Their rings reach 2.65 d_u from the robot, beyond what it sees, so the plain test
    # calls the hole open; with unseen_unknown the held sites seen round it (gaps of at most
    # 120 degrees) close it, and the robot, its own site held all round but for (1, 0),
    # steps in.
    hole = np.array([[1.0, 0.0], [1.5, SQRT3 / 2], [1.5, -SQRT3 / 2]])
    points = without(sites_around(np.zeros(2)), hole)
    view = perception(points)
    plain = law(migrate_probability=1.0, claim_probability=0.0,
                unseen_unknown=False).decide(view)
    assert plain.mode != "migrate"
    decision = law(migrate_probability=1.0, claim_probability=0.0,
                   unseen_unknown=True).decide(view)
    assert decision.mode == "migrate"
    assert np.hypot(*(hole[0] - decision.target)) < 0.02


def test_an_inferred_hole_is_not_stepped_into_by_a_robot_with_an_open_site_of_its_own() -> None:
    # A hole of three sites that takes two sites of the robot's own ring, (1, 0) and
    # (0.5, sqrt3/2), and (1.5, sqrt3/2) beyond them. Its far rim is out of view as above,
    # but the robot's own site is open on two sides, as on a growing front or a ragged edge
    # where what lies beyond is mostly the swarm's outside: it does not infer a hole.
    hole = np.array([[1.0, 0.0], [0.5, SQRT3 / 2], [1.5, SQRT3 / 2]])
    points = without(sites_around(np.zeros(2)), hole)
    decision = law(migrate_probability=1.0, claim_probability=0.0,
                   unseen_unknown=True).decide(perception(points))
    assert decision.mode != "migrate"


def test_a_robot_with_an_open_site_of_its_own_leaves_a_hole_with_its_rim_out_of_view() -> None:
    # On the free surface of a wall-aligned patch two rows deep, the robot (second row, nothing
    # above it) sees a hole of two first-row sites below it, (0.5, -sqrt3/2) and
    # (1.5, -sqrt3/2); the far one's ring has one site out of view, (2.5, -sqrt3/2). The plain
    # test forgives that one open site and the robot steps down. With unseen_unknown, a hole
    # with a site out of view round it is judged only by a robot held all round, and this
    # one's own site is open above: it stays.
    height = SQRT3
    points = wall_lattice(height)
    points = points[points[:, 1] < 0.01]
    hole = np.array([[0.5, -SQRT3 / 2], [1.5, -SQRT3 / 2]])
    view = perception(without(points, hole), feet=[(0.0, -height)], tangents=[0.0])
    plain = law(migrate_probability=1.0, claim_probability=0.0,
                unseen_unknown=False).decide(view)
    assert plain.mode == "migrate"
    assert np.hypot(*(hole[0] - plain.target)) < 0.02
    decision = law(migrate_probability=1.0, claim_probability=0.0,
                   unseen_unknown=True).decide(view)
    assert decision.mode != "migrate"


def test_a_hole_seen_from_one_side_only_is_not_taken_for_enclosed() -> None:
    # The same kind of hole pointing straight away from the robot, (1, 0), (2, 0) and the site
    # between them: beyond it nothing is in view, and what is held round it leaves about 200
    # degrees open, as a notch of the free surface would.
    hole = np.array([[1.0, 0.0], [2.0, 0.0], [1.5, SQRT3 / 2]])
    points = without(sites_around(np.zeros(2)), hole)
    decision = law(migrate_probability=1.0, claim_probability=0.0,
                   unseen_unknown=True).decide(perception(points))
    assert decision.mode != "migrate"


def test_rest_and_move_thresholds_give_hysteresis() -> None:
    robot = law()
    ring = sites_around(np.zeros(2))
    assert robot.decide(perception(ring)).mode == "rest"
    # A small offset (below the start threshold) does not wake it.
    small = np.array([0.8 * PARAMS.rest_floor, 0.0])
    assert robot.decide(perception(ring + small)).mode == "rest"
    # A larger one does; once moving it keeps going below the start threshold ...
    assert robot.decide(perception(ring + np.array([0.05, 0.0]))).mode == "triangles"
    assert robot.decide(perception(ring + small)).mode == "triangles"
    # ... until it is within the stop threshold.
    assert robot.decide(perception(ring + 0.5 * np.array([PARAMS.stop_floor, 0.0]))
                        ).mode == "rest"


def test_noisier_estimates_raise_the_start_threshold() -> None:
    ring = sites_around(np.zeros(2))
    offset = np.array([0.015, 0.0])
    calm = law()
    calm.decide(perception(ring, sigma=0.001))
    assert calm.decide(perception(ring + offset, sigma=0.001)).mode == "triangles"
    noisy = law()
    noisy.decide(perception(ring, sigma=0.02))
    assert noisy.decide(perception(ring + offset, sigma=0.02)).mode == "rest"


def test_an_interstitial_against_the_wall_leaves_away_from_it() -> None:
    # Squeezed between two wall-row robots, under a complete lattice: nothing free in view.
    height = 0.3
    points = wall_lattice(height, shift=0.5)
    view = perception(points, feet=[(0.0, -height)], tangents=[0.0])
    decision = law().decide(view)
    assert decision.mode == "squeezed"
    assert decision.target[1] > 0.9  # straight up, away from the wall


def test_a_committed_move_follows_the_robot_s_own_motion() -> None:
    robot = law()
    robot._claim = np.array([1.0, 0.0])
    # The robot drove 0.2 m forward and turned left by 0.1 rad.
    F = rotation(-0.1)
    robot.carry((F, -F @ np.array([0.2, 0.0])))
    np.testing.assert_allclose(robot._claim, F @ np.array([0.8, 0.0]), atol=1e-12)


def test_alone_it_stays_and_with_one_far_robot_it_closes_in() -> None:
    assert law().decide(perception([])).mode == "alone"
    decision = law().decide(perception([(2.0, 0.0)]))
    assert decision.mode == "approach"
    np.testing.assert_allclose(decision.target, [1.0, 0.0])


def test_params_are_validated() -> None:
    with pytest.raises(ValueError, match="move_gain"):
        law_module.LatticeParams(move_gain=0)
    with pytest.raises(ValueError, match="stop_floor"):
        law_module.LatticeParams(stop_floor=0.01, rest_floor=0.005)
    with pytest.raises(ValueError, match="bend_turn"):
        law_module.LatticeParams(bend_turn=-0.1)
    with pytest.raises(ValueError, match="border_springs"):
        law_module.LatticeParams(border_springs=-1.0)
    with pytest.raises(ValueError, match="bend_weight"):
        law_module.LatticeParams(bend_weight=math.nan)


# -- growth from the border (LatticeParams.growth) ------------------------------------------

def grown(points, motion, feet=(), tangents=()) -> Perception:
    """A perception whose neighbours' filters put their own motion at ``motion`` (m/step)."""
    seen = perception(points, feet, tangents)
    count = len(seen.neighbours.positions)
    estimate = NeighbourEstimate(seen.neighbours.positions, seen.neighbours.sigmas,
                                 seen.neighbours.hits,
                                 np.broadcast_to(np.asarray(motion, float), (count,)).copy())
    return Perception(estimate, seen.border)


STILL, MOVING = 0.002, 0.03  # m/step: below and above still_motion (0.005 d_u, d_u = 1 m)


def test_growth_a_border_in_first_row_range_anchors_at_once() -> None:
    robot = law(growth=True)
    assert robot.anchored_by is None
    robot.decide(grown([(3.0, 0.0)], MOVING, feet=[(0.0, -1.0)], tangents=[0.0]))
    assert robot.anchored and robot.anchored_by == "border"


def test_growth_two_still_neighbours_forming_a_triangle_anchor() -> None:
    pair = [(1.0, 0.0), (0.5, SQRT3 / 2)]
    moving = law(growth=True)
    decision = moving.decide(grown(pair, MOVING))
    assert not moving.anchored and decision.mode == "fluid" and moving.anchored_by is None
    apart = law(growth=True)  # still, but not adjacent to each other: no triangle
    apart.decide(grown([(1.0, 0.0), (-1.0, 0.0)], STILL))
    assert not apart.anchored
    still = law(growth=True)
    decision = still.decide(grown(pair, STILL))
    assert still.anchored and decision.mode != "fluid" and still.anchored_by == "triangle"
    still.decide(grown(pair, MOVING))
    assert still.anchored, "anchoring is for good"


def test_growth_a_robot_alone_nucleates_after_nucleation_steps() -> None:
    # Neither a border nor two still robots in view: fluid for nucleation_steps - 1 steps,
    # anchored at the last; one still robot in view does not reset the count.
    robot = law(growth=True, nucleation_steps=3)
    for _ in range(2):
        robot.decide(grown([(1.0, 0.0), (-1.0, 0.3)], [STILL, MOVING]))
        assert not robot.anchored and robot.anchored_by is None
    robot.decide(grown([(1.0, 0.0), (-1.0, 0.3)], [STILL, MOVING]))
    assert robot.anchored and robot.anchored_by == "nucleation"


def test_growth_a_fluid_robot_heads_for_the_free_apex_with_most_still_robots() -> None:
    # Three still robots in a row 1.8 m off: every apex below the row has two of them round
    # it, so the nearest one wins.
    y = 1.8 - SQRT3 / 2
    row = [(-0.5, 1.8), (0.5, 1.8), (1.5, 1.8)]
    decision = law(growth=True).decide(grown(row, STILL))
    assert decision.mode == "join" and decision.hold
    assert decision.target == pytest.approx([0.0, y])
    # Its s1 and s2 (published on `neighbours`) are the two robots of that triangle.
    assert sorted(map(tuple, np.round([decision.s1, decision.s2], 9))) == [(-0.5, 1.8),
                                                                           (0.5, 1.8)]
    # A fourth still robot next to an apex gives that one three, and it wins, though further.
    corner = [*row, (2.0, y)]
    decision = law(growth=True).decide(grown(corner, STILL))
    assert decision.target == pytest.approx([1.0, y])
    # An apex with a robot on it (moving: not part of the crystal) is not a target.
    taken = [*row, (0.0, y)]
    decision = law(growth=True).decide(grown(taken, [STILL, STILL, STILL, MOVING]))
    assert decision.mode == "join"
    assert np.hypot(*(decision.target - np.array([0.0, y]))) > 0.4


def test_growth_a_fluid_robot_with_no_still_robot_keeps_with_its_neighbours() -> None:
    # Neighbours 0.8 m off on both sides of x: the springs' rest point is the origin, so
    # the target is the drift alone, fluid_jitter long.
    robot = law(growth=True, fluid_jitter=0.2)
    decision = robot.decide(grown([(0.8, 0.0), (-0.8, 0.0)], MOVING))
    assert decision.mode == "fluid"
    assert np.hypot(*decision.target) == pytest.approx(0.2)
    # One neighbour far off: close in on it (to d_u), plus the drift.
    robot = law(growth=True, fluid_jitter=0.2)
    decision = robot.decide(grown([(2.0, 0.0)], MOVING))
    assert np.hypot(*(decision.target - np.array([1.0, 0.0]))) == pytest.approx(0.2)


def test_growth_is_off_without_a_motion_estimate() -> None:
    # Raw readings: nobody can be seen to be still, so the robot follows the plain law at
    # once instead of staying fluid for ever.
    robot = law(growth=True)
    decision = robot.decide(perception([(1.0, 0.0), (0.5, SQRT3 / 2)]))
    assert decision.mode not in ("fluid", "join")


def test_bond_waypoint_keeps_a_clear_straight_way() -> None:
    # Along 30 degrees the way runs through the middle of the bond (1, 0)-(0.5, 0.87), half a
    # spacing from both; the robot at its end, (1.5, 0.87), is the target's neighbour.
    points = sites_around(np.zeros(2))
    target = np.array([SQRT3, 1.0])
    np.testing.assert_array_equal(law_module.bond_waypoint(target, points, 1.0, 0.45), target)


def test_bond_waypoint_goes_round_a_robot_in_the_way_through_a_bond() -> None:
    # Straight along x the robot at (1, 0) is in the way: head for the middle of one of its
    # bonds ahead, half a spacing from both its ends, the way there clear of every robot.
    points = sites_around(np.zeros(2))
    waypoint = law_module.bond_waypoint(np.array([2.0, 0.0]), points, 1.0, 0.45)
    gaps = np.sort(np.hypot(*(points - waypoint).T))
    np.testing.assert_allclose(gaps[:2], [0.5, 0.5], atol=1e-9)
    assert gaps[2] > 0.5
    along = np.linspace(0.0, 1.0, 50)[:, None] * waypoint
    assert np.min(np.hypot(*(points[:, None, :] - along[None]).T)) >= 0.43


def test_bond_waypoint_does_not_squeeze_through_a_short_bond() -> None:
    # Two robots 0.85 apart straddle the way: their middle is 0.425 from each, under the
    # clearance; with nothing else in view there is no bond to take, and the target stays.
    points = np.array([[1.0, 0.425], [1.0, -0.425]])
    target = np.array([2.0, 0.0])
    np.testing.assert_array_equal(law_module.bond_waypoint(target, points, 1.0, 0.45), target)
    wide = np.array([[1.0, 0.5], [1.0, -0.5]])
    np.testing.assert_allclose(law_module.bond_waypoint(target, wide, 1.0, 0.45), target)


def test_bond_routes_take_a_forced_robot_round_the_robot_in_its_way() -> None:
    # The robot's site is taken by the robot half a spacing behind it; the vacancy it is
    # forced to lies two sites on, straight through the robot half a spacing ahead of it.
    # With bond routes it heads for the middle of a bond of that robot instead, half a
    # spacing from both its ends.
    site = np.array([-0.5, 0.0])
    vacancy = site + np.array([2.0, 0.0])
    points = np.vstack((without(sites_around(site), [vacancy]), [site]))
    view = perception(points)
    plain = law(claim_probability=0.0, migrate_probability=0.0).decide(view)
    assert plain.mode == "forced"
    np.testing.assert_allclose(plain.target, vacancy, atol=1e-9)
    routed = law(claim_probability=0.0, migrate_probability=0.0, bond_routes=True).decide(view)
    assert routed.mode == "forced"
    np.testing.assert_allclose(np.abs(routed.target), [0.25, SQRT3 / 4], atol=1e-9)
    gaps = np.sort(np.hypot(*(points - routed.target).T))
    np.testing.assert_allclose(gaps[:2], [0.5, 0.5], atol=1e-9)


def test_a_crowded_robot_leaves_for_a_vacancy_in_view() -> None:
    # A robot on its site with another 0.4 d_u from it, on nobody's site: each fits the
    # lattice round itself and keeps its site, and no rule sees the squeeze. With
    # crowd_distance the robot leaves for the vacancy in view.
    vacancy = np.array([-2.0, 0.0])
    points = np.vstack((without(sites_around(np.zeros(2)), [vacancy]), [[0.0, 0.4]]))
    view = perception(points)
    stays = law(claim_probability=0.0, migrate_probability=1.0).decide(view)
    assert stays.mode in ("rest", "triangles")
    leaves = law(claim_probability=0.0, migrate_probability=1.0, crowd_distance=0.6).decide(view)
    assert leaves.mode == "forced"
    np.testing.assert_allclose(leaves.target, vacancy, atol=0.05)


@pytest.mark.parametrize("settings", [{"crowd_distance": -0.1}, {"route_clearance": 0.5},
                                      {"route_clearance": 0.0}])
def test_bad_route_and_crowd_settings_are_refused(settings) -> None:
    with pytest.raises(ValueError, match=next(iter(settings))):
        law_module.LatticeParams(**settings)
