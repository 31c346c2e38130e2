"""The sensor model: range limit, body frame, anonymity, noise, border readings."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree
from shapely.geometry import box
from shapely.geometry.polygon import orient

from swarm_world.core.geometry import FreeSpace
from swarm_world.core.pairs import PairList, closer_than, pairs_within
from swarm_world.core.sensing import (
    NoiseModel,
    _shuffle_within,
    border_readings,
    sense_border,
    sense_robots,
    split_rows,
)

EXACT = NoiseModel(0.0, 0.0)


def test_detections_are_relative_in_the_body_frame_and_range_limited() -> None:
    poses = np.array([[0.0, 0.0, np.pi / 2], [0.0, 1.0, 0.0], [3.0, 0.0, 0.0]])
    seen = sense_robots(poses, 2.5, EXACT, np.random.default_rng(0))
    # Robot 0 faces +y: robot 1, straight ahead at 1 m, is at x = 1 in its body frame.
    np.testing.assert_allclose(seen[0], [[1.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(seen[1], [[0.0, -1.0]], atol=1e-12)
    assert seen[2].shape == (0, 2)


def test_order_does_not_leak_identity() -> None:
    rng = np.random.default_rng(1)
    poses = np.column_stack((np.arange(8) * 0.3, np.zeros(8), np.zeros(8)))
    orders = {tuple(np.argsort(sense_robots(poses, 5.0, EXACT, rng)[0][:, 0]))
              for _ in range(20)}
    assert len(orders) > 10  # the true order (by index) is not kept


def test_range_noise_is_ten_percent_of_the_range() -> None:
    rng = np.random.default_rng(2)
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    ranges = [np.hypot(*sense_robots(poses, 5.0, NoiseModel(0.10, 0.0), rng)[0][0])
              for _ in range(4000)]
    assert np.mean(ranges) == pytest.approx(2.0, abs=0.01)
    assert np.std(ranges) == pytest.approx(0.2, rel=0.05)


def test_border_readings_give_the_nearest_point_and_the_direction() -> None:
    room = FreeSpace(orient(box(-10, 0, 10, 10), 1.0))
    poses = np.array([[1.0, 0.8, np.pi / 2], [0.0, 5.0, 0.0]])
    readings = sense_border(poses, room, 2.5, EXACT, np.random.default_rng(0))
    feet, tangents = readings[0]
    # Facing +y, the wall below is behind: at x = -0.8 in the body frame.
    np.testing.assert_allclose(feet, [[-0.8, 0.0]], atol=1e-9)
    # Along the wall, free space (ahead of the robot) lies on the left: world +x, body -y.
    assert np.cos(tangents[0] - (-np.pi / 2)) == pytest.approx(1.0)
    assert readings[1][0].shape == (0, 2)  # 5 m from every wall


def _all_pairs_reference(poses, radius, noise, rng, static_xy):
    """The former all-pairs implementation, kept here as the reference of the k-d tree one."""
    bodies = np.vstack((poses[:, :2], static_xy))
    gaps = bodies[None, :, :] - poses[:, None, :2]
    seen = np.hypot(gaps[..., 0], gaps[..., 1]) < radius
    seen[np.arange(poses.shape[0]), np.arange(poses.shape[0])] = False
    cos, sin = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    body_x = cos * gaps[..., 0] + sin * gaps[..., 1]
    body_y = -sin * gaps[..., 0] + cos * gaps[..., 1]
    observer, target = np.nonzero(seen)
    xy = np.column_stack((body_x[observer, target], body_y[observer, target]))
    rng_range, bearing = np.hypot(xy[:, 0], xy[:, 1]), np.arctan2(xy[:, 1], xy[:, 0])
    draws = rng.standard_normal((xy.shape[0], 2))
    measured = np.maximum(rng_range * (1.0 + noise.range_fraction * draws[:, 0]), 0.0)
    angle = bearing + noise.bearing * draws[:, 1]
    noisy = np.column_stack((measured * np.cos(angle), measured * np.sin(angle)))
    noisy = noisy[np.lexsort((rng.random(observer.size), observer))]
    return np.split(noisy, np.cumsum(np.bincount(observer, minlength=poses.shape[0]))[:-1])


@pytest.mark.parametrize("count", [1, 2, 30, 400])
def test_the_spatial_index_gives_what_all_pairs_gave(count: int) -> None:
    layout = np.random.default_rng(count)
    side = np.sqrt(count) * 1.1
    poses = np.column_stack((layout.uniform(0, side, (count, 2)),
                             layout.uniform(-np.pi, np.pi, count)))
    # A pair exactly at the radius (not seen: strictly closer only) and static bodies.
    poses = np.vstack((poses, [[-5.0, -5.0, 0.3], [-5.0, -2.5, 1.0]]))
    static_xy = np.vstack((layout.uniform(0, side, (5, 2)), [[-5.0, -3.0]]))
    noise = NoiseModel(0.10, 0.02)
    fast = sense_robots(poses, 2.5, noise, np.random.default_rng(7), static_xy)
    slow = _all_pairs_reference(poses, 2.5, noise, np.random.default_rng(7), static_xy)
    assert len(fast) == len(slow) == poses.shape[0]
    for mine, theirs in zip(fast, slow):
        assert mine.shape == theirs.shape
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-12)
    assert fast[-2].shape == (1, 2)  # the static body at 2 m, not the robot at 2.5 m


# ----------------------------------------------------- the fast paths, each against the plain one


def _brute_pairs(observers: np.ndarray, bodies: np.ndarray, radius: float):
    gaps = bodies[None, :, :] - observers[:, None, :]
    seen = np.hypot(gaps[..., 0], gaps[..., 1]) < radius
    seen[np.arange(len(observers)), np.arange(len(observers))] = False
    return np.nonzero(seen)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pairs_within_is_brute_force_on_a_grid_with_pairs_exactly_at_the_radius(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # Points on a 0.5 m grid (many gaps of exactly 2.5 m: not seen) and on cell-sized steps,
    # plus random ones and static bodies after the robots.
    grid = np.stack(np.meshgrid(np.arange(12) * 0.5, np.arange(9) * 0.5), -1).reshape(-1, 2)
    robots = np.vstack((grid, rng.uniform(0, 6, (150, 2)), [[10.0, 10.0], [12.5, 10.0]]))
    bodies = np.vstack((robots, rng.uniform(0, 6, (7, 2)), [[10.0, 7.5]]))
    observer, target = pairs_within(robots, bodies, 2.5)
    expected = _brute_pairs(robots, bodies, 2.5)
    np.testing.assert_array_equal(observer, expected[0])
    np.testing.assert_array_equal(target, expected[1])
    assert observer.dtype == target.dtype == np.intp
    # A tree over other points is not trusted; one over these points gives the same pairs.
    stale = cKDTree(bodies + 0.01)
    for tree in (stale, cKDTree(bodies)):
        again = pairs_within(robots, bodies, 2.5, tree)
        np.testing.assert_array_equal(again[0], expected[0])
        np.testing.assert_array_equal(again[1], expected[1])


def test_pairs_within_past_65536_bodies_uses_wide_keys_and_gives_the_same_order() -> None:
    rng = np.random.default_rng(3)
    bodies = rng.uniform(0, 1500, (70_000, 2))  # sparse: ~1 neighbour within 3 m each
    observer, target = pairs_within(bodies, bodies, 3.0)
    tree = cKDTree(bodies)
    reference = tree.sparse_distance_matrix(tree, 3.0, output_type="ndarray")
    i, j = reference["i"], reference["j"]
    gap = bodies[j] - bodies[i]
    keep = (i != j) & (np.hypot(gap[:, 0], gap[:, 1]) < 3.0)
    order = np.lexsort((j[keep], i[keep]))
    np.testing.assert_array_equal(observer, i[keep][order])
    np.testing.assert_array_equal(target, j[keep][order])


def test_closer_than_is_hypot_including_gaps_a_hair_either_side_of_the_radius() -> None:
    rng = np.random.default_rng(4)
    radius = 2.5
    angle = rng.uniform(-np.pi, np.pi, 20_000)
    length = radius * (1.0 + rng.choice([-1, 1], angle.size) * 10.0 ** rng.uniform(-17, -10,
                                                                                    angle.size))
    gap_x, gap_y = length * np.cos(angle), length * np.sin(angle)
    gap_x = np.concatenate((gap_x, [2.5, 0.0, -2.5, 1.5, 0.0], rng.uniform(-5, 5, 1000)))
    gap_y = np.concatenate((gap_y, [0.0, 2.5, 0.0, 2.0, 0.0], rng.uniform(-5, 5, 1000)))
    expected = np.hypot(gap_x, gap_y) < radius
    np.testing.assert_array_equal(closer_than(gap_x, gap_y, radius), expected)
    assert 0 < expected.sum() < expected.size  # both sides are present
    for odd in (0.0, 1e-120, np.inf):
        np.testing.assert_array_equal(closer_than(gap_x, gap_y, odd), np.hypot(gap_x, gap_y) < odd)


def test_the_pair_list_gives_what_pairs_within_gives_while_bodies_move_appear_and_vanish() -> None:
    rng = np.random.default_rng(8)
    robots = rng.uniform(0, 12, (300, 2))
    static = rng.uniform(0, 12, (6, 2))
    pair_list = PairList()
    for step in range(60):
        # Small moves (the candidates are kept) and, now and then, large ones (rebuilt).
        robots = robots + rng.normal(0.0, 0.3 if step % 7 == 3 else 0.01, robots.shape)
        if step == 20:
            robots = np.delete(robots, 17, axis=0)  # a removal: every later row shifts
        if step == 30:
            static = np.vstack((static, robots[:2]))  # static bodies on top of robots
        if step == 40:
            robots = np.vstack((robots, rng.uniform(0, 12, (3, 2))))
        bodies = np.vstack((robots, static))
        mine = pair_list.pairs(robots.shape[0], bodies, 2.5)
        expected = pairs_within(robots, bodies, 2.5)
        np.testing.assert_array_equal(mine[0], expected[0])
        np.testing.assert_array_equal(mine[1], expected[1])
        assert mine[0].dtype == mine[1].dtype == np.intp
    assert 5 < pair_list.rebuilds < 40  # kept across most small steps
    # Gaps exactly at the radius and a body that jumps just past the skin.
    grid = np.stack(np.meshgrid(np.arange(12) * 0.5, np.arange(9) * 0.5), -1).reshape(-1, 2)
    for shift in (0.0, 0.2 * 2.5 / 2, 0.26, 1e-13):
        moved = grid.copy()
        moved[5] += shift
        mine = pair_list.pairs(len(grid), moved, 2.5)
        expected = pairs_within(moved, moved, 2.5)
        np.testing.assert_array_equal(mine[0], expected[0])
        np.testing.assert_array_equal(mine[1], expected[1])


def test_the_pair_list_names_every_near_pair_while_it_holds_and_none_after() -> None:
    rng = np.random.default_rng(21)
    robots = rng.uniform(0, 10, (200, 2))
    static = rng.uniform(0, 10, (4, 2))
    pair_list = PairList()
    assert pair_list.near(200, np.vstack((robots, static)), 0.3) is None  # nothing built yet
    for step in range(30):
        robots = robots + rng.normal(0.0, 0.01, robots.shape)
        bodies = np.vstack((robots, static))
        everyone = np.hypot(*(bodies[:, None, :] - bodies[None, :, :]).T) <= 0.3
        everyone[200:, 200:] = False  # two static bodies are never a pair
        expected = set(zip(*np.nonzero(np.triu(everyone, 1))))
        # Sensing first (the world's order), or near first: its gaps are kept for sensing.
        for turn in ((1, 0) if step % 2 else (0, 1)):
            if turn:
                first, second = pair_list.near(200, bodies, 0.3)
                assert set(zip(first.tolist(), second.tolist())) == expected
            else:
                mine, theirs = pair_list.pairs(200, bodies, 2.5), pairs_within(robots, bodies, 2.5)
                np.testing.assert_array_equal(mine[0], theirs[0])
                np.testing.assert_array_equal(mine[1], theirs[1])
    assert pair_list.near(199, bodies[1:], 0.3) is None  # another count of bodies
    assert pair_list.near(200, bodies, 2.5) is None  # not below the radius kept
    jumped = bodies.copy()
    jumped[7] += 0.3  # further than half the skin (0.25 m)
    assert pair_list.near(200, jumped, 0.3) is None


def _plain_sense_robots(poses, radius, noise, rng, static_xy):
    """sense_robots as it was before the pair list, the chunks and the 32-bit shuffle: one
    pass over all pairs from pairs_within, the shuffle by lexsort."""
    bodies = np.vstack((poses[:, :2], static_xy))
    observer, target = pairs_within(poses[:, :2], bodies, radius)
    cos, sin = np.cos(poses[:, 2])[observer], np.sin(poses[:, 2])[observer]
    gap_x = bodies[target, 0] - bodies[observer, 0]
    gap_y = bodies[target, 1] - bodies[observer, 1]
    x, y = cos * gap_x + sin * gap_y, cos * gap_y - sin * gap_x
    draws = rng.standard_normal((observer.size, 2))
    scale = np.maximum(noise.range_fraction * draws[:, 0] + 1.0, 0.0)
    turn = noise.bearing * draws[:, 1]
    x, y = x * scale, y * scale
    noisy = np.column_stack((np.cos(turn) * x - np.sin(turn) * y,
                             np.sin(turn) * x + np.cos(turn) * y))
    noisy = noisy[np.lexsort((rng.random(observer.size), observer))]
    return np.split(noisy, np.cumsum(np.bincount(observer, minlength=poses.shape[0]))[:-1])


def test_sensing_over_steps_is_bit_for_bit_the_plain_version() -> None:
    # Enough pairs for several chunks and the 32-bit shuffle, bodies moving (the pair list
    # kept and rebuilt), static bodies: every reading equal, bit for bit, and the generator
    # left in the same state.
    layout = np.random.default_rng(12)
    row, column = np.divmod(np.arange(1600), 40)
    xy = np.column_stack((column + 0.5 * (row % 2), row * np.sqrt(3.0) / 2.0))
    poses = np.column_stack((xy + layout.normal(0.0, 0.05, xy.shape),
                             layout.uniform(-np.pi, np.pi, len(xy))))
    static_xy = layout.uniform(0.0, 40.0, (5, 2))
    noise = NoiseModel(0.10, 0.02)
    mine, theirs = np.random.default_rng(13), np.random.default_rng(13)
    pair_list = PairList()
    for step in range(12):
        poses[:, :2] += layout.normal(0.0, 0.2 if step == 6 else 0.02, (len(poses), 2))
        fast = sense_robots(poses, 2.5, noise, mine, static_xy, pair_list=pair_list)
        slow = _plain_sense_robots(poses, 2.5, noise, theirs, static_xy)
        assert sum(len(piece) for piece in fast) > 16_000  # two chunks or more
        for a, b in zip(fast, slow, strict=True):
            assert a.shape == b.shape
            assert a.tobytes() == b.tobytes()
    assert 2 <= pair_list.rebuilds < 12
    assert mine.random() == theirs.random()


@pytest.mark.parametrize("top", [30, 2**20])
def test_the_shuffle_is_lexsort_by_observer_then_key(top: int) -> None:
    # top = 2**20 leaves too few bits for the index: the other (stable argsort) path.
    rng = np.random.default_rng(5)
    observer = np.sort(rng.integers(0, top, 5000))
    keys = rng.random(5000)
    np.testing.assert_array_equal(_shuffle_within(observer, keys), np.lexsort((keys, observer)))
    # Equal keys of one observer (a tie the integers cannot separate) fall back to lexsort.
    keys[10:14] = keys[10]
    observer[10:14] = observer[10]
    np.testing.assert_array_equal(_shuffle_within(observer, keys), np.lexsort((keys, observer)))
    # Keys one unit in the last place apart: equal in their leading bits, unequal in full.
    keys[1::2] = np.nextafter(keys[0::2], 1.0)
    np.testing.assert_array_equal(_shuffle_within(observer, keys), np.lexsort((keys, observer)))
    assert _shuffle_within(observer[:0], keys[:0]).size == 0


@pytest.mark.parametrize("counts", [[3, 0, 2, 1, 4], [0, 0, 2, 0, 0, 0, 1, 0], [0, 0], []])
def test_split_rows_is_np_split_dense_or_sparse(counts: list[int]) -> None:
    counts = np.array(counts, dtype=int)
    array = np.arange(2 * counts.sum(), dtype=float).reshape(-1, 2)
    mine = split_rows(array, counts)
    theirs = np.split(array, np.cumsum(counts)[:-1]) if counts.size else []
    assert len(mine) == len(theirs) == counts.size
    for a, b in zip(mine, theirs):
        assert a.shape == b.shape
        np.testing.assert_array_equal(a, b)


def test_border_readings_are_sense_border_as_two_lists() -> None:
    room = FreeSpace(orient(box(-10, 0, 10, 10), 1.0))
    poses = np.array([[1.0, 0.8, np.pi / 2], [0.0, 5.0, 0.0], [-9.0, 9.5, 1.0]])
    noise = NoiseModel(0.10, 0.02)
    pairs = sense_border(poses, room, 2.5, noise, np.random.default_rng(6))
    feet, tangents = border_readings(poses, room, 2.5, noise, np.random.default_rng(6))
    assert [f.shape[0] for f in feet] == [1, 0, 1]  # one reading per ring: the nearest point
    for (foot, tangent), mine_foot, mine_tangent in zip(pairs, feet, tangents):
        np.testing.assert_array_equal(foot, mine_foot)
        np.testing.assert_array_equal(tangent, mine_tangent)
