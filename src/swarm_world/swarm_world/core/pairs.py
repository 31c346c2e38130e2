"""Pairs of bodies closer than a distance: a k-d tree, and a Verlet list kept across steps.

Sensing (who sees whom within SB), the contact check of the kinematics and the running smallest
distance all ask which bodies are near which. Positions are in the ``world`` frame, metres;
bodies are rows of an (m, 2) array whose first ``count`` rows are the live robots (observers)
and the rest static bodies (dead robots kept as obstacles).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

# Pairs per chunk where sensing works through them in pieces: small enough that the
# temporaries (128 KB each) stay in cache and are reused by the allocator from one chunk to
# the next, large enough that the per-call cost of ~30 numpy calls a chunk stays small (at
# 10 000 robots 4 000: 46.8 ms a sense, 8 000: 44.1, 16 000: 43.1, 32 000: 43.6).
CHUNK = 16000


def pairs_within(observers: np.ndarray, bodies: np.ndarray, radius: float,
                 tree: cKDTree | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Every (observer, target) pair closer than ``radius`` metres, observer != target.

    ``observers`` (n, 2) are the first n rows of ``bodies`` (m, 2). Pairs come sorted by
    observer, then target (the order of ``np.nonzero`` over the all-pairs matrix), and "closer"
    is decided on ``hypot`` of the world-frame gap, exactly as the all-pairs version did, so
    the noise draws that follow are the same. A k-d tree finds the candidates: O(n log n)
    instead of the n x m distance matrix (800 MB at 10 000 robots). ``tree``, if given, is
    used only if its points are exactly ``bodies``.
    """
    count = observers.shape[0]
    total = bodies.shape[0]
    if count == 0 or total < 2:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty
    if total >= 2**31:
        raise ValueError(f"pairs_within: at most 2**31 - 1 bodies, got {total}")
    bodies = np.asarray(bodies, dtype=float)
    # The tree's own distance may differ from hypot in the last bit: ask a hair further, then
    # decide as hypot does. An unbalanced tree builds in half the time and finds the same pairs.
    if tree is None or tree.n != total or not np.array_equal(tree.data, bodies):
        tree = cKDTree(bodies, balanced_tree=False, compact_nodes=False)
    found = tree.query_pairs(radius * (1.0 + 1e-9), output_type="ndarray")
    first, second = found[:, 0], found[:, 1]  # first < second
    # Decided once per unordered pair: the gap one way is exactly minus the gap the other way
    # (IEEE subtraction), and hypot ignores signs, so both directions get the same answer.
    body_x, body_y = np.ascontiguousarray(bodies[:, 0]), np.ascontiguousarray(bodies[:, 1])
    close = closer_than(body_x.take(second) - body_x.take(first),
                        body_y.take(second) - body_y.take(first), radius)
    first, second = first[close], second[close]
    # Both directions, where the observer is a live robot (not a static body), as one key
    # observer << bits | target: sorting the keys (no argsort, nothing to gather) gives the
    # order of np.lexsort((target, observer)) at a fraction of its cost, and 32-bit keys
    # (up to 65 536 bodies) sort twice as fast as 64-bit ones.
    bits, kind = (16, np.uint32) if total <= 2**16 else (32, np.int64)
    first, second = first.astype(kind), second.astype(kind)
    if total > count:
        forward, backward = first < count, second < count
        first, second, first_back, second_back = (first[forward], second[forward],
                                                  first[backward], second[backward])
    else:
        first_back, second_back = first, second
    keys = np.concatenate(((first << kind(bits)) | second,
                           (second_back << kind(bits)) | first_back))
    keys.sort()
    return ((keys >> kind(bits)).astype(np.intp),
            (keys & kind((1 << bits) - 1)).astype(np.intp))


class PairList:
    """The pairs of :func:`pairs_within`, from candidates kept while the bodies move little.

    A Verlet list: every pair closer than ``radius + skin`` metres is found once (k-d tree)
    and kept, with the positions of that moment. While no body has moved more than
    ``skin / 2`` since, every pair now closer than ``radius`` is among the candidates
    (triangle inequality), so a step only decides closeness on the candidates, exactly as
    :func:`pairs_within` does (:func:`closer_than` of the same world-frame gaps), and keeps
    them in the order sorted once: no tree query and no sort. Any other call (more or fewer
    bodies, another radius, a body moved too far) builds the candidates again. Only the
    rows' positions matter, not which robot a row is, so removals and spawns need no notice.

    Attributes:
        skin_fraction: the skin as a fraction of the radius. Larger: more candidates to decide
            each step, fewer rebuilds (at 0.2 and SB = 2.5 m, 1.44 times the pairs, and a
            rebuild after 5 steps of every robot at 0.5 m/s, dt = 0.1 s).
        rebuilds: how many times the candidates were built (for tests and benchmarks).
    """

    def __init__(self, skin_fraction: float = 0.2) -> None:
        if not 0.0 < skin_fraction < 1e3:
            raise ValueError(f"PairList: skin_fraction must be in (0, 1000), got {skin_fraction}")
        self.skin_fraction = float(skin_fraction)
        self.rebuilds = 0
        self._key: tuple[int, int, float] | None = None
        self._anchor = np.zeros((0, 2))  # positions when the candidates were built, metres
        self._limit = -1.0  # squared displacement allowed before a rebuild, m^2
        self._first = self._second = np.zeros(0, dtype=np.intp)  # unordered, first < second
        self._observer = self._target = np.zeros(0, dtype=np.intp)  # directed, sorted
        self._undirected = np.zeros(0, dtype=np.intp)  # directed pair -> its unordered row
        # The candidates' gaps (x, y, squared length) at the positions (x, y) last asked about.
        self._gap = (np.zeros(0), np.zeros(0), np.zeros(0))
        self._gaps_x = self._gaps_y = np.zeros(0)

    def pairs(self, count: int, bodies: np.ndarray, radius: float,
              tree: cKDTree | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``pairs_within(bodies[:count], bodies, radius, tree)``: the same arrays.

        Args:
            count: how many of the first rows of ``bodies`` are observers (live robots).
            bodies: (m, 2) positions, world frame, metres.
            radius: sensing radius, metres.
            tree: a k-d tree over exactly ``bodies``, used if the candidates are rebuilt.
        """
        bodies = np.asarray(bodies, dtype=float).reshape(-1, 2)
        radius = float(radius)
        total = bodies.shape[0]
        if count == 0 or total < 2 or not 0.0 < radius < np.inf:
            return pairs_within(bodies[:count], bodies, radius, tree)
        body_x, body_y = np.ascontiguousarray(bodies[:, 0]), np.ascontiguousarray(bodies[:, 1])
        if not (self._key == (count, total, radius) and self._still(body_x, body_y)):
            self._build(count, bodies, radius, tree)
        gap_x, gap_y, squared = self._gaps(body_x, body_y)
        close = closer_than(gap_x, gap_y, radius, squared)
        keep = close.take(self._undirected)
        return np.compress(keep, self._observer), np.compress(keep, self._target)

    def near(self, count: int, bodies: np.ndarray, within: float
             ) -> tuple[np.ndarray, np.ndarray] | None:
        """Unordered pairs of rows (first < second, first an observer) among which is every
        pair of ``bodies`` at most ``within`` metres apart: the candidates that may be (a
        millionth of slack); None if the candidates may not hold them all (nothing is rebuilt).

        They hold while the candidates were last built for as many observers (``count``) and
        bodies, ``within`` is below the radius they were built for, and no body has moved
        further than the skin allows. A pair of two static bodies is never among them. The
        gaps are kept for the positions last asked about, so the next sense at the same
        positions does not compute them again.
        """
        bodies = np.asarray(bodies, dtype=float).reshape(-1, 2)
        if self._key is None or self._key[:2] != (count, bodies.shape[0]):
            return None
        if not float(within) < self._key[2]:
            return None
        body_x, body_y = np.ascontiguousarray(bodies[:, 0]), np.ascontiguousarray(bodies[:, 1])
        if not self._still(body_x, body_y):
            return None
        squared = self._gaps(body_x, body_y)[2]
        limit = (float(within) * (1.0 + 1e-6)) ** 2
        # Written so that a NaN gap (no comparison holds) counts as near.
        near = np.flatnonzero(~(squared > limit))
        return self._first[near], self._second[near]

    def _gaps(self, body_x: np.ndarray, body_y: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(gap_x, gap_y, squared length) of every candidate at these positions, metres:
        kept from the last call when the positions are the same (the world's contact check
        and the next sense see the same positions whenever nothing touched)."""
        if np.array_equal(self._gaps_x, body_x) and np.array_equal(self._gaps_y, body_y):
            return self._gap
        first, second = self._first, self._second
        gap = self._gap
        if gap[0].size != first.size:  # otherwise the buffers are rewritten: no page faults
            gap = (np.empty(first.size), np.empty(first.size), np.empty(first.size))
        for begin in range(0, first.size, CHUNK):  # small temporaries, as in sense_robots
            one, other = first[begin:begin + CHUNK], second[begin:begin + CHUNK]
            part = slice(begin, begin + CHUNK)
            gap_x = np.subtract(body_x.take(other), body_x.take(one), out=gap[0][part])
            gap_y = np.subtract(body_y.take(other), body_y.take(one), out=gap[1][part])
            squared = np.multiply(gap_x, gap_x, out=gap[2][part])
            squared += gap_y * gap_y
        self._gap = gap
        self._gaps_x, self._gaps_y = body_x.copy(), body_y.copy()
        return gap

    def _still(self, body_x: np.ndarray, body_y: np.ndarray) -> bool:
        """Whether no body moved more than the skin allows since the candidates were built."""
        moved_x = body_x - self._anchor[:, 0]
        moved_y = body_y - self._anchor[:, 1]
        moved_x *= moved_x
        moved_y *= moved_y
        moved_x += moved_y
        # Written so that NaN (a comparison that fails) rebuilds.
        return bool(moved_x.max() <= self._limit)

    def _build(self, count: int, bodies: np.ndarray, radius: float,
               tree: cKDTree | None) -> None:
        total = bodies.shape[0]
        skin = self.skin_fraction * radius
        # Rounding of the coordinates (~1e-16 of their size) and of the tree's distances is
        # covered by a margin far above it: asked a hair further, the moves allowed a hair
        # less. Where the coordinates are so large that the margin eats the skin, every call
        # rebuilds (still exact).
        size = float(np.max(np.abs(bodies))) + radius + skin
        if not np.isfinite(size):  # no bound holds: the candidates are only this call's pairs
            size, skin = 0.0, 0.0
        margin = 1e-6 * skin + 1e-12 * size
        reach = (radius + skin) * (1.0 + 1e-9) + margin
        half = 0.5 * skin - margin
        if tree is None or tree.n != total or not np.array_equal(tree.data, bodies):
            tree = cKDTree(bodies, balanced_tree=False, compact_nodes=False)
        found = tree.query_pairs(reach, output_type="ndarray")
        first, second = found[:, 0], found[:, 1]  # first < second
        live = first < count  # a pair of two static bodies has no observer
        first, second = first[live].astype(np.intp), second[live].astype(np.intp)
        backward = np.flatnonzero(second < count)
        rows = first.size
        # Directed candidates sorted by (observer, target), each with its unordered row: one
        # integer per pair (observer, target, row), sorted.
        observer = np.concatenate((first, second[backward]))
        target = np.concatenate((second, first[backward]))
        undirected = np.concatenate((np.arange(rows), backward))
        body_bits = max(int(total - 1).bit_length(), 1)
        row_bits = max(int(rows).bit_length(), 1)
        if 2 * body_bits + row_bits <= 64:
            keys = observer.astype(np.uint64) << np.uint64(body_bits + row_bits)
            keys |= target.astype(np.uint64) << np.uint64(row_bits)
            keys |= undirected.astype(np.uint64)
            keys.sort()
            observer = (keys >> np.uint64(body_bits + row_bits)).astype(np.intp)
            target = ((keys >> np.uint64(row_bits))
                      & np.uint64((1 << body_bits) - 1)).astype(np.intp)
            undirected = (keys & np.uint64((1 << row_bits) - 1)).astype(np.intp)
        else:
            order = np.lexsort((target, observer))
            observer, target, undirected = observer[order], target[order], undirected[order]
        self._first, self._second = first, second
        self._observer, self._target, self._undirected = observer, target, undirected
        self._gaps_x = self._gaps_y = np.zeros(0)  # the kept gaps were of other candidates
        self._anchor = bodies.copy()
        self._limit = half * half if half > 0.0 else -1.0
        self._key = (count, total, radius)
        self.rebuilds += 1


def closer_than(gap_x: np.ndarray, gap_y: np.ndarray, radius: float,
                squared: np.ndarray | None = None) -> np.ndarray:
    """``np.hypot(gap_x, gap_y) < radius``, the same booleans, mostly without the hypot.

    The squared length decides wherever it is clearly on one side (its rounding error is a
    few 1e-16 of it; hypot's is below one unit in the last place): only the gaps within
    1e-12 (relative) of the radius go through hypot, which costs 30 times a multiplication.
    ``squared``, if given, is ``gap_x * gap_x + gap_y * gap_y``, already computed.
    """
    radius = float(radius)
    if not 1e-100 < radius < 1e100:
        return np.hypot(gap_x, gap_y) < radius
    if squared is None:
        squared = gap_x * gap_x
        squared += gap_y * gap_y
    close = squared < radius * radius * (1.0 - 1e-12)
    unsure = np.flatnonzero(~close & (squared <= radius * radius * (1.0 + 1e-12)))
    close[unsure] = np.hypot(gap_x[unsure], gap_y[unsure]) < radius
    return close
