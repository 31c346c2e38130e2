"""The sensor model: what each robot perceives of the others and of the border.

Every robot sees the others within its sensing radius SB, in its own body frame (x forward,
y left, metres), as anonymous points in random order, with range noise proportional to the range
(the paper's sonar: sigma = 10% of the range) and Gaussian bearing noise. It also sees, for each
border ring (the wall, each obstacle) closer than SB, the nearest point of that ring and the
border's direction there, with the same noise on the point and the bearing noise on the
direction. All draws come from the one generator passed in, in a fixed order, so a seed fixes
the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from swarm_world.core.geometry import FreeSpace
from swarm_world.core.kinematics import wrap_angle
from swarm_world.core.pairs import CHUNK, PairList, pairs_within


@dataclass(frozen=True)
class NoiseModel:
    """Sensor noise.

    Attributes:
        range_fraction: range standard deviation as a fraction of the true range.
        bearing: bearing standard deviation, radians.
    """

    range_fraction: float = 0.10
    bearing: float = 0.02


def to_body(poses: np.ndarray, index: int, world_xy: np.ndarray) -> np.ndarray:
    """World points (m, 2) into the body frame of robot ``index`` (poses (n, 3))."""
    x, y, theta = poses[index]
    cos, sin = np.cos(theta), np.sin(theta)
    relative = np.asarray(world_xy, dtype=float).reshape(-1, 2) - (x, y)
    return np.column_stack((cos * relative[:, 0] + sin * relative[:, 1],
                            -sin * relative[:, 0] + cos * relative[:, 1]))


def _noisy_polar(body_xy: np.ndarray, noise: NoiseModel, rng: np.random.Generator) -> np.ndarray:
    """Range scaled by (1 + range_fraction * n1), bearing turned by bearing * n2.

    Without going through polar coordinates: the point scaled, then rotated by the bearing
    error (the same numbers as hypot/arctan2 and back, to rounding, at a third of the cost).
    """
    return _noisy_xy(body_xy[:, 0].copy(), body_xy[:, 1].copy(), noise, rng)


def _noisy_xy(body_x: np.ndarray, body_y: np.ndarray, noise: NoiseModel,
              rng: np.random.Generator, out: np.ndarray | None = None) -> np.ndarray:
    """:func:`_noisy_polar` of the points (body_x, body_y) (1-d, overwritten), as one (k, 2)
    array (``out`` if given): the same operations in the same order, with fewer temporaries."""
    size = body_x.shape[0]
    draws = rng.standard_normal((size, 2))
    scale = np.multiply(draws[:, 0], noise.range_fraction)
    scale += 1.0
    np.maximum(scale, 0.0, out=scale)
    turn = np.multiply(draws[:, 1], noise.bearing)
    cos = np.cos(turn)
    sin = np.sin(turn, out=turn)
    x = np.multiply(body_x, scale, out=body_x)
    y = np.multiply(body_y, scale, out=body_y)
    noisy = np.empty((size, 2)) if out is None else out
    # cos x - sin y, then sin x + cos y, each written once into its column.
    np.subtract(np.multiply(cos, x, out=draws[:, 0]), np.multiply(sin, y, out=scale),
                out=noisy[:, 0])
    np.add(np.multiply(sin, x, out=scale), np.multiply(cos, y, out=sin), out=noisy[:, 1])
    return noisy


def split_rows(array: np.ndarray, counts: np.ndarray) -> list[np.ndarray]:
    """``array`` cut into consecutive pieces of ``counts`` rows (views), like ``np.split`` at
    the cumulative counts, without its per-piece overhead (10 000 pieces a step).

    Where most counts are zero (border readings: only robots near a wall have any), only the
    non-empty pieces are cut; the others are all the same empty view.
    """
    counts = np.asarray(counts)
    empty = array[:0]
    ends = np.cumsum(counts)
    filled = np.flatnonzero(counts)
    if 2 * filled.size < counts.size:
        pieces = [empty] * counts.size
        for row, end, size in zip(filled.tolist(), ends[filled].tolist(),
                                  counts[filled].tolist()):
            pieces[row] = array[end - size:end]
        return pieces
    ends = ends.tolist()
    starts = [0, *ends[:-1]]
    return [array[a:b] if b > a else empty for a, b in zip(starts, ends)]


def sense_robots(poses: np.ndarray, radius: float, noise: NoiseModel,
                 rng: np.random.Generator, static_xy: np.ndarray | None = None,
                 tree: cKDTree | None = None, pair_list: PairList | None = None
                 ) -> list[np.ndarray]:
    """Detections of every robot, each (k_i, 2) in its own body frame, shuffled.

    Args:
        poses: (n, 3) true poses of the live robots, world frame.
        radius: sensing radius SB, metres (compared with the true distance).
        noise: sensor noise.
        rng: the world's generator.
        static_xy: (m, 2) other detectable bodies (dead robots kept as obstacles), world frame.
        tree: a k-d tree to reuse, used only if its points are exactly the robots' positions
            followed by ``static_xy`` (the world's contact check built one over them).
        pair_list: candidate pairs kept from earlier calls (:class:`PairList`); the same
            pairs as without it, found more cheaply while the bodies move little.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    static_xy = np.zeros((0, 2)) if static_xy is None else np.asarray(static_xy).reshape(-1, 2)
    count = poses.shape[0]
    if count == 0:
        return []
    bodies = np.vstack((poses[:, :2], static_xy))
    observer, target = (pairs_within(poses[:, :2], bodies, radius, tree) if pair_list is None
                        else pair_list.pairs(count, bodies, radius, tree))
    # Everything at once (the per-robot loop cost ~20 ms a step at 100 robots): each pair in
    # the observer's body frame, noise for the pairs in range, then a shuffle within each
    # observer's readings (random keys, sorted per observer) so order leaks no identity.
    # What depends on the observer only (its heading's cosine and sine) once per robot, then
    # gathered; gathers with take from contiguous columns (2-d fancy indexing costs up to
    # 30 times more).
    #
    # In chunks of the pairs: the temporaries stay small (in cache, and reused by the
    # allocator: whole-size ones cost ~5 000 page faults a step at 10 000 robots, as the heap
    # grew and was trimmed back each step, ~9 ms of CPU). The normal draws come chunk after
    # chunk, which is the same stream as one draw of them all.
    body_x, body_y = np.ascontiguousarray(bodies[:, 0]), np.ascontiguousarray(bodies[:, 1])
    heading = np.ascontiguousarray(poses[:, 2])
    cos_heading, sin_heading = np.cos(heading), np.sin(heading)
    size = observer.size
    noisy = np.empty((size, 2))
    for begin in range(0, size, CHUNK):
        end = min(begin + CHUNK, size)
        seer, seen = observer[begin:end], target[begin:end]
        cos, sin = cos_heading.take(seer), sin_heading.take(seer)
        gap_x = body_x.take(seen)
        gap_x -= body_x.take(seer)
        gap_y = body_y.take(seen)
        gap_y -= body_y.take(seer)
        along = cos * gap_x
        along += sin * gap_y
        across = np.multiply(cos, gap_y, out=cos)
        across -= np.multiply(sin, gap_x, out=sin)  # = -sin gap_x + cos gap_y, bit for bit
        _noisy_xy(along, across, noise, rng, out=noisy[begin:end])
    noisy = np.take(noisy, _shuffle_within(observer, rng.random(size)), axis=0)
    # observer is sorted: its counts are the steps of a search, cheaper than a bincount.
    ends = np.searchsorted(observer, np.arange(1, count + 1))
    return split_rows(noisy, np.diff(ends, prepend=0))


def _shuffle_within(observer: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """The order of ``np.lexsort((keys, observer))`` (``observer`` sorted, ``keys`` in [0, 1)):
    by observer, then by key.

    One 32-bit integer per reading where it fits (a 32-bit sort costs a third of a 64-bit
    one): the observer in the high bits, then the key's leading bits, then the reading's
    position among its observer's readings (a few bits, where the whole index would take 18).
    Truncating a key keeps the order of unequal keys or makes them equal, never swaps them;
    the readings of one observer whose leading bits are equal (a few hundred a step at
    10 000 robots) are then put in the order of their whole keys, ties by position, as the
    stable lexsort does. Otherwise :func:`_shuffle_within_wide`.
    """
    size = observer.size
    if size < 2048:  # a few calls more than the wide path: cheaper only for many readings
        return _shuffle_within_wide(observer, keys)
    observer = np.asarray(observer)
    observer_bits = max(int(observer[-1]).bit_length(), 1)
    # Where each observer's readings start (observer is sorted), for every reading.
    new = np.flatnonzero(observer[1:] != observer[:-1])
    new += 1
    lengths = np.diff(new, prepend=0, append=size)
    start = np.repeat(np.concatenate(([0], new)), lengths)
    longest = int(lengths.max())
    position_bits = max(int(longest - 1).bit_length(), 1)
    key_bits = 32 - observer_bits - position_bits
    # About size * longest / 2**key_bits readings tie on their leading bits: beyond a few
    # percent, the wide keys are cheaper.
    if key_bits < 10 or longest > 2 ** (key_bits - 5):
        return _shuffle_within_wide(observer, keys)
    keys = np.asarray(keys, dtype=float)
    # floor(key * 2**key_bits), exactly (a power of two scales without rounding): the key's
    # leading bits.
    combined = observer.astype(np.uint32)
    combined <<= np.uint32(key_bits + position_bits)
    combined |= (keys * 2.0**key_bits).astype(np.int32).view(np.uint32) << np.uint32(
        position_bits)
    position = np.arange(size, dtype=np.intp)
    position -= start
    combined |= position.astype(np.uint32)
    combined.sort()
    order = (combined & np.uint32((1 << position_bits) - 1)).astype(np.intp)
    order += start  # each observer's readings stay where they were
    leading = combined >> np.uint32(position_bits)
    tied = np.flatnonzero(leading[1:] == leading[:-1])
    if tied.size:
        rows = np.union1d(tied, tied + 1)  # runs of equal leading bits, each contiguous
        within = order[rows]
        order[rows] = within[np.lexsort((keys[within], leading[rows]))]
    return order


def _shuffle_within_wide(observer: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """:func:`_shuffle_within` with 64-bit keys.

    One 64-bit integer per reading: the observer in the high bits, then the key's leading
    bits, then (where they fit) the reading's own index, so that a plain sort (no argsort)
    gives the order; otherwise a stable argsort, which exploits that the observers are already
    in order. Truncating a key keeps the order of unequal keys or makes them equal, never swaps
    them, so the result is exact unless two readings of one observer end up with the same
    integer (odds ~4e-4 a step at 10 000 robots); then the exact lexsort decides.
    """
    size = observer.size
    if size == 0:
        return np.zeros(0, dtype=np.intp)
    observer_bits = max(int(observer[-1]).bit_length(), 1)
    index_bits = max(int(size - 1).bit_length(), 1)
    # rng.random's doubles are multiples of 2**-53: key * 2**53 is their exact integer.
    whole = (np.asarray(keys) * 2.0**53).astype(np.uint64)
    if 64 - observer_bits - index_bits >= 32:
        key_bits = 64 - observer_bits - index_bits
        whole >>= np.uint64(53 - key_bits) if key_bits < 53 else np.uint64(0)
        combined = observer.astype(np.uint64) << np.uint64(64 - observer_bits)
        combined |= whole << np.uint64(index_bits)
        combined |= np.arange(size, dtype=np.uint64)
        combined.sort()
        leading = combined >> np.uint64(index_bits)
        if np.any(leading[1:] == leading[:-1]):
            return np.lexsort((keys, observer))
        return (combined & np.uint64((1 << index_bits) - 1)).astype(np.intp)
    key_bits = 64 - observer_bits
    if key_bits < 32:  # too many observers for the keys' leading bits to separate readings
        return np.lexsort((keys, observer))
    whole >>= np.uint64(53 - key_bits) if key_bits < 53 else np.uint64(0)
    combined = (observer.astype(np.uint64) << np.uint64(key_bits)) | whole
    order = np.argsort(combined, kind="stable")
    in_order = combined[order]
    if np.any(in_order[1:] == in_order[:-1]):
        return np.lexsort((keys, observer))
    return order


def sense_border(poses: np.ndarray, free_space: FreeSpace, radius: float, noise: NoiseModel,
                 rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Border readings of every robot: ((m_i, 2) nearest points, (m_i,) directions), body frame.

    One reading per ring closer than SB, ordered by ring (wall first). The direction is the
    border's tangent, oriented so that free space is on its left, in radians in the body frame.
    """
    return list(zip(*border_readings(poses, free_space, radius, noise, rng)))


def border_readings(poses: np.ndarray, free_space: FreeSpace, radius: float,
                    noise: NoiseModel, rng: np.random.Generator
                    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """:func:`sense_border` as two lists (every robot's points, every robot's directions),
    without a tuple per robot: the world puts them straight into its readings."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    near = free_space.nearest_border(poses[:, :2], within=radius)
    if poses.shape[0] == 0:
        return [], []
    # Per reading, vectorised; a stable sort by robot keeps each robot's rings in ring order.
    order = np.argsort(near.robot, kind="stable")
    robots = np.asarray(near.robot, dtype=int)[order]
    points = np.asarray(near.points, dtype=float).reshape(-1, 2)[order]
    relative = points - poses[robots, :2]
    cos, sin = np.cos(poses[robots, 2]), np.sin(poses[robots, 2])
    body_xy = np.column_stack((cos * relative[:, 0] + sin * relative[:, 1],
                               -sin * relative[:, 0] + cos * relative[:, 1]))
    noisy = _noisy_polar(body_xy, noise, rng)
    tangents = wrap_angle(np.asarray(near.tangents)[order] - poses[robots, 2]
                          + noise.bearing * rng.standard_normal(robots.size))
    counts = np.bincount(robots, minlength=poses.shape[0])
    return split_rows(noisy, counts), split_rows(tangents, counts)
