"""Ground-truth quality metrics for a swarm spreading into a triangular lattice.

The swarm is ``n`` robots with planar positions ``xy`` of shape ``(n, 2)``, in metres, in the world
frame. The goal configuration is a uniform equilateral-triangle lattice of side ``d_u`` (metres)
spread over the free space ``F``: a shapely ``Polygon`` whose holes are walls and obstacles. All
functions are pure (numpy, scipy and shapely only; never rclpy) and vectorised, because they run
every few simulation steps for ``n`` up to about 130 and once per frame when analysing a recording.

Definitions (distances in metres unless a name says "/ d_u"):

* **Nearest distances**: for each robot, the distances to its ``k`` nearest other robots, ``inf``
  where fewer than ``k`` others exist.
* **within share** (``within5``, ``within1``): share of robots whose two nearest neighbours are
  both at a distance in ``[d_u (1 - tol), d_u (1 + tol)]`` (``tol`` = 0.05 and 0.01). A robot with
  fewer than two others fails. Zero robots give 0.0.
* **Coordination**: number of other robots within ``COORDINATION_RADIUS * d_u`` (inclusive); 6 in
  the interior of a perfect lattice, 4 on its straight edges, 2 or 3 at its corners.
* **Components**: connected components of the graph that links two robots closer (strictly) than
  the link distance, normally the sensing radius.
* **Outside free space**: robots whose disc of radius ``robot_radius`` is not inside the closed
  free space, i.e. whose centre is not in ``F`` or is closer than ``robot_radius`` to its boundary.
* **Holes** (enclosed vacancies a robot would fit in). Candidates are the circumcentres ``c`` of
  the Delaunay triangles of the robot positions (fewer than 3 robots or collinear input: no
  holes). A candidate is *empty* if its distance to the nearest robot (its empty radius, equal to
  the circumradius) exceeds ``HOLE_EMPTY_RADIUS * d_u`` and ``c`` lies strictly inside ``F``. It
  is *enclosed* if, looking from ``c`` at every robot within ``reach * d_u`` of ``c`` and at every
  sample of the free-space boundary (exterior and obstacles, sampled every
  ``BOUNDARY_SAMPLE_SPACING * d_u``, plus the boundary point nearest to ``c``) within
  ``reach * d_u`` of ``c``, the largest angular gap between consecutive directions is below
  ``max_gap_deg`` (no direction at all is a 360 deg gap). So a notch on the swarm's free outer
  edge is not a hole (its open side leaves a gap of at least 180 deg), a missing robot inside the
  lattice is one (gaps of 60 deg), and so is a missing robot in the row along a wall (the wall
  closes the open side). An empty region wider than about ``reach * d_u`` sees nothing from its
  middle and counts as open space, not as a hole; coverage penalises it. Enclosed empty
  candidates whose empty circles overlap (centre distance strictly below the sum of the radii)
  are merged into one hole (connected components). A hole's radius is the largest empty radius
  among its candidates and its centre is that candidate's circumcentre.
* **Wall row**: robots with their centre in ``F`` whose distance to the boundary of ``F``
  (exterior or any obstacle) is below ``WALL_ROW_DISTANCE * d_u`` = 1.3 d_u, which lies between
  the ideal first row at sqrt(3)/2 d_u and the second row at sqrt(3) d_u. Its quality is the mean
  and standard deviation of distance / d_u and the share of wall-row robots with
  ``|distance / d_u - sqrt(3)/2| <= WALL_ROW_TOLERANCE``.
* **Coverage** of the free space near the swarm: ``area(F & H & U) / area(F & H)``, where ``U`` is
  the union of discs of radius ``d_u / sqrt(3)`` around the robots (the circumradius of a lattice
  triangle, so a perfect lattice covers its own interior without gaps) and ``H`` is the convex
  hull of the robots buffered by ``COVERAGE_HULL_MARGIN * d_u = d_u / (2 sqrt(3))``. That margin
  is the depth to which the discs of two neighbours ``d_u`` apart reach beyond the line joining
  them, so the straight edges of a perfect lattice, and a perfect wall row, are covered exactly:
  a compact hole-free lattice scores 1.0 whatever its size, holes and ragged edges score less.
  The discs are true circles (the covered area is integrated in closed form over each robot's
  Voronoi cell); ``H`` is a polygon with 32 segments per turn at its round corners. Zero robots
  give 0.0.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.spatial import Delaunay, QhullError, cKDTree
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

COORDINATION_RADIUS = 1.15  # in units of d_u; between the 1st (1) and 2nd (sqrt 3) lattice shell
HOLE_EMPTY_RADIUS = 0.8  # in units of d_u; a lattice triangle's empty radius is 1/sqrt(3) ~ 0.577
HOLE_REACH = 3.0  # in units of d_u; how far an enclosure check looks from a candidate
HOLE_MAX_GAP_DEG = 100.0  # degrees; largest angular gap that still encloses a candidate
BOUNDARY_SAMPLE_SPACING = 0.05  # in units of d_u; spacing of the free-space boundary samples
WALL_ROW_DISTANCE = 1.3  # in units of d_u; first row ideal at sqrt(3)/2, second at sqrt(3)
WALL_ROW_TOLERANCE = 0.05  # in units of d_u; |distance - sqrt(3)/2| allowed for a good wall robot
WITHIN_TOLERANCES = (0.05, 0.01)  # relative tolerances reported as within5 and within1
COVERAGE_DISC_RADIUS = 1.0 / math.sqrt(3.0)  # in units of d_u; circumradius of a lattice triangle
COVERAGE_HULL_MARGIN = 0.5 / math.sqrt(3.0)  # in units of d_u; see module docstring
COORDINATION_HISTOGRAM_MAX = 8  # last histogram bucket collects counts >= this
IDEAL_WALL_DISTANCE = math.sqrt(3.0) / 2.0  # in units of d_u

# Only for the rare fallback of coverage (see _covered_area): discs as circumscribing 32-gons.
_DISC_QUAD_SEGS = 8
# The round corners of the buffered hull H as 4 * 8 segments per full turn: fewer edges to clip.
_HULL_QUAD_SEGS = 8
_CACHE_SIZE = 16
# A robot exactly touching the boundary is still inside; allow for rounding in the distance.
_CLEARANCE_EPS = 1e-9


@dataclass(frozen=True)
class Hole:
    """An enclosed vacancy in the swarm.

    Attributes:
        centre: (x, y) of the emptiest candidate of the hole, metres, world frame.
        radius: its empty radius (distance to the nearest robot), metres.
    """

    centre: tuple[float, float]
    radius: float


@dataclass(frozen=True, eq=False)
class WallRow:
    """The robots forming the first row along the free-space boundary.

    Attributes:
        count: number of wall-row robots.
        indices: (count,) indices of the wall-row robots into ``xy``.
        distances: (count,) distance of each wall-row robot to the free-space boundary, metres.
        mean: mean of distance / d_u, None if the row is empty.
        std: standard deviation of distance / d_u, None if the row is empty.
        share_ok: share of wall-row robots with |distance / d_u - sqrt(3)/2| <= 0.05, None if
            the row is empty.
    """

    count: int
    indices: np.ndarray
    distances: np.ndarray
    mean: float | None
    std: float | None
    share_ok: float | None


@dataclass
class _FreeSpace:
    """Per-free-space data computed once and cached.

    Attributes:
        geometry: the caller's geometry, kept alive so that its id cannot be reused while cached.
        prepared: a prepared copy for fast point-in-polygon tests (the caller's object is left
            untouched).
        boundary: exterior and interior rings as one geometry.
        samples: boundary samples (points (m, 2), metres, and their KD-tree) by spacing, metres.
    """

    geometry: BaseGeometry
    prepared: BaseGeometry
    boundary: BaseGeometry
    samples: dict[float, tuple[np.ndarray, cKDTree]] = field(default_factory=dict)


# Caches: by id for the common case of the same object every step, by WKB for equal geometries
# rebuilt per call (e.g. when analysing a recording). Bounded, least recently used evicted.
_BY_ID: OrderedDict[int, _FreeSpace] = OrderedDict()
_BY_WKB: OrderedDict[bytes, _FreeSpace] = OrderedDict()


def _remember(cache: OrderedDict, key: int | bytes, value: _FreeSpace) -> None:
    cache[key] = value
    cache.move_to_end(key)
    while len(cache) > _CACHE_SIZE:
        cache.popitem(last=False)


def _free_space_data(free_space: BaseGeometry) -> _FreeSpace:
    """Return the cached per-free-space data, building it on the first call."""
    data = _BY_ID.get(id(free_space))
    if data is not None and data.geometry is free_space:
        _BY_ID.move_to_end(id(free_space))
        return data
    wkb = shapely.to_wkb(free_space)
    data = _BY_WKB.get(wkb)
    if data is None:
        prepared = shapely.from_wkb(wkb)
        shapely.prepare(prepared)
        data = _FreeSpace(geometry=free_space, prepared=prepared, boundary=prepared.boundary)
        _remember(_BY_WKB, wkb, data)
    else:
        # Same shape, other object: share the derived data but pin this object for its id.
        data = _FreeSpace(free_space, data.prepared, data.boundary, data.samples)
    _remember(_BY_ID, id(free_space), data)
    return data


def _boundary_samples(data: _FreeSpace, spacing: float) -> tuple[np.ndarray, cKDTree]:
    """Points along the whole free-space boundary at most ``spacing`` metres apart, cached."""
    cached = data.samples.get(spacing)
    if cached is None:
        dense = shapely.segmentize(data.boundary, spacing)
        points = shapely.get_coordinates(dense)
        cached = (points, cKDTree(points))
        data.samples[spacing] = cached
    return cached


def _as_xy(xy: np.ndarray) -> np.ndarray:
    """Positions as a float (n, 2) array (an empty input gives shape (0, 2))."""
    arr = np.asarray(xy, dtype=float)
    return arr.reshape(-1, 2)


# Spelled out: numpy reductions over a last axis of length 2 are slow.
def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]


# ----------------------------------------------------------------------------------- neighbours


def nearest_distances(xy: np.ndarray, k: int = 2) -> np.ndarray:
    """Distances from each robot to its ``k`` nearest other robots.

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        k: number of neighbours.

    Returns:
        (n, k) distances in metres, ascending per row, ``inf`` where fewer than k others exist.
    """
    pts = _as_xy(xy)
    n = len(pts)
    if n < 2:
        return np.full((n, k), np.inf)
    dist, _ = cKDTree(pts).query(pts, k=k + 1)
    # Column 0 is the robot itself (or a coincident twin, which is also distance 0: either way
    # dropping one zero leaves the distances to the others).
    return np.asarray(dist, dtype=float).reshape(n, k + 1)[:, 1:]


def _within_share_of(nearest2: np.ndarray, d_u: float, tolerance: float) -> float:
    if len(nearest2) == 0:
        return 0.0
    ok = np.all(np.abs(nearest2 - d_u) <= tolerance * d_u, axis=1)
    return float(np.mean(ok))


def within_share(xy: np.ndarray, d_u: float, tolerance: float) -> float:
    """Share of robots whose two nearest neighbours are both at ``d_u (1 +- tolerance)``.

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        d_u: lattice side, metres.
        tolerance: relative tolerance (0.05 for 5 %).

    Returns:
        Share in [0, 1]; a robot with fewer than two others fails; 0.0 for no robots.
    """
    return _within_share_of(nearest_distances(xy, 2), d_u, tolerance)


def still_share(previous_xy: np.ndarray, xy: np.ndarray, limit: float) -> float:
    """Share of robots that moved less than ``limit`` between two snapshots.

    Args:
        previous_xy: (n, 2) robot positions at the earlier snapshot, metres, world frame.
        xy: (n, 2) the same robots' positions now, in the same order.
        limit: metres.

    Returns:
        Share in [0, 1]; 1.0 for no robots (nobody moved). A robot whose displacement is not
        finite has not stayed still.
    """
    previous_xy, xy = _as_xy(previous_xy), _as_xy(xy)
    if previous_xy.shape != xy.shape:
        raise ValueError(f"snapshots of different swarms: {previous_xy.shape} and {xy.shape}")
    if len(xy) == 0:
        return 1.0
    moved = np.hypot(*(xy - previous_xy).T)
    return float(np.count_nonzero(moved < limit)) / len(xy)


def coordination(xy: np.ndarray, d_u: float, radius: float = COORDINATION_RADIUS) -> np.ndarray:
    """Number of other robots within ``radius * d_u`` of each robot (inclusive).

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        d_u: lattice side, metres.
        radius: neighbourhood radius in units of d_u.

    Returns:
        (n,) integer counts.
    """
    pts = _as_xy(xy)
    if len(pts) == 0:
        return np.zeros(0, dtype=int)
    counts = cKDTree(pts).query_ball_point(pts, radius * d_u, return_length=True)
    return np.asarray(counts, dtype=int) - 1


def components(xy: np.ndarray, link_distance: float) -> int:
    """Connected components of the graph linking robots closer than ``link_distance``.

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        link_distance: strict link threshold, metres (normally the sensing radius).

    Returns:
        Number of components; 0 for no robots.
    """
    pts = _as_xy(xy)
    n = len(pts)
    if n == 0:
        return 0
    pairs = cKDTree(pts).query_pairs(link_distance, output_type="ndarray")
    step = pts[pairs[:, 0]] - pts[pairs[:, 1]]
    pairs = pairs[_dot(step, step) < link_distance**2]  # query_pairs is inclusive; be strict
    labels = _component_labels(n, pairs[:, 0], pairs[:, 1])
    return int(np.count_nonzero(labels == np.arange(n)))


def _component_labels(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected components of the undirected graph with edges (i, j) on n nodes.

    Union-find by hooking and pointer jumping, vectorised over the edges (scipy's csgraph pays
    a sparse-matrix set-up that is slower than the whole job for a hundred robots).

    Returns:
        (n,) label of each node: the smallest node index of its component.
    """
    parent = np.arange(n)
    while True:
        lo, hi = np.minimum(parent[i], parent[j]), np.maximum(parent[i], parent[j])
        join = lo != hi
        if not np.any(join):
            return parent
        # Hook roots onto smaller roots (parents only decrease: no cycles), then flatten.
        np.minimum.at(parent, hi[join], lo[join])
        while True:
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand


def min_pairwise_distance(xy: np.ndarray) -> float:
    """Smallest distance between two robots, metres; ``inf`` for fewer than two robots."""
    nearest = nearest_distances(xy, 1)
    return float(nearest.min()) if len(nearest) else math.inf


def min_pairwise_distance_below(xy: np.ndarray, below: float,
                                tree: cKDTree | None = None,
                                candidates: tuple[np.ndarray, np.ndarray] | None = None
                                ) -> float:
    """``min(below, min_pairwise_distance(xy))``, the same number, for a running minimum.

    Only the pairs closer than ``below`` metres are looked at, and usually there are none:
    at 10 000 robots this is a few times cheaper than every robot's nearest neighbour.

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        below: the minimum so far, metres (``inf``: none yet).
        tree: a ``cKDTree`` over exactly ``xy``, to reuse one already built.
        candidates: pairs of rows of ``xy`` among which is every pair closer than ``below``
            (those the world's pair list names near): then no tree is needed at all.
    """
    below = float(below)
    pts = _as_xy(xy)
    if not below < math.inf:
        return min(below, min_pairwise_distance(pts))
    if below <= 0.0 or len(pts) < 2:
        return below
    if candidates is not None:
        first, second = candidates
        gap = pts[second] - pts[first]
        # The k-d tree's own arithmetic (a sum of squares, then its root): the distance
        # min_pairwise_distance reports, bit for bit (np.hypot differs in the last bit).
        closest = np.sqrt(gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1]).min(initial=np.inf)
        return min(below, float(closest))
    tree = cKDTree(pts) if tree is None else tree
    # A hair further than asked (the tree's own distance test may round the other way), then
    # the distances themselves from the nearest-neighbour query that min_pairwise_distance
    # makes, for the robots concerned only: the same numbers, bit for bit.
    pairs = tree.query_pairs(below * (1.0 + 1e-9), output_type="ndarray")
    if pairs.size == 0:
        return below
    distances, _ = tree.query(pts[np.unique(pairs)], k=2)
    return min(below, float(np.min(distances[:, 1])))


# ---------------------------------------------------------------------------------- free space


def _inside_and_clearance(xy: np.ndarray, data: _FreeSpace) -> tuple[np.ndarray, np.ndarray]:
    """Whether each centre is in the closed free space, and its distance to the boundary, m."""
    if len(xy) == 0:
        return np.zeros(0, dtype=bool), np.zeros(0)
    inside = shapely.intersects_xy(data.prepared, xy[:, 0], xy[:, 1])
    clearance = shapely.distance(data.boundary, shapely.points(xy))
    return np.asarray(inside, dtype=bool), np.asarray(clearance, dtype=float)


def _outside_count(inside: np.ndarray, clearance: np.ndarray, robot_radius: float) -> int:
    bad = ~inside
    if robot_radius > 0.0:
        bad |= clearance < robot_radius - _CLEARANCE_EPS
    return int(np.count_nonzero(bad))


def outside_free_space(xy: np.ndarray, free_space: Polygon, robot_radius: float = 0.0) -> int:
    """Number of robots whose disc is not inside the (closed) free space.

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        free_space: free space polygon (holes are obstacles), metres, world frame.
        robot_radius: robot disc radius, metres; 0 tests the centres only.

    Returns:
        Count of robots with the centre outside free space or closer than robot_radius to its
        boundary (touching counts as inside).
    """
    pts = _as_xy(xy)
    inside, clearance = _inside_and_clearance(pts, _free_space_data(free_space))
    return _outside_count(inside, clearance, robot_radius)


def _wall_row_of(inside: np.ndarray, clearance: np.ndarray, d_u: float) -> WallRow:
    idx = np.flatnonzero(inside & (clearance < WALL_ROW_DISTANCE * d_u))
    dist = clearance[idx]
    if len(idx) == 0:
        return WallRow(0, idx, dist, None, None, None)
    rel = dist / d_u
    ok = np.abs(rel - IDEAL_WALL_DISTANCE) <= WALL_ROW_TOLERANCE
    return WallRow(
        count=len(idx),
        indices=idx,
        distances=dist,
        mean=float(rel.mean()),
        std=float(rel.std()),
        share_ok=float(ok.mean()),
    )


def wall_row(xy: np.ndarray, d_u: float, free_space: Polygon) -> WallRow:
    """The robots within 1.3 d_u of the free-space boundary and their distances to it.

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        d_u: lattice side, metres.
        free_space: free space polygon (holes are obstacles), metres, world frame.

    Returns:
        The wall row; robots with their centre outside free space are never part of it.
    """
    pts = _as_xy(xy)
    inside, clearance = _inside_and_clearance(pts, _free_space_data(free_space))
    return _wall_row_of(inside, clearance, d_u)


# --------------------------------------------------------------------------------------- holes


def _circumcentres(pts: np.ndarray, simplices: np.ndarray) -> np.ndarray:
    """(m, 2) circumcentres of the triangles; non-finite for degenerate ones."""
    a = pts[simplices[:, 0]]
    b = pts[simplices[:, 1]] - a
    c = pts[simplices[:, 2]] - a
    b2 = np.einsum("ij,ij->i", b, b)
    c2 = np.einsum("ij,ij->i", c, c)
    den = 2.0 * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = (c[:, 1] * b2 - b[:, 1] * c2) / den
        uy = (b[:, 0] * c2 - c[:, 0] * b2) / den
    return a + np.column_stack((ux, uy))


def _max_angular_gaps(
    centres: np.ndarray, targets: list[tuple[np.ndarray, cKDTree]], reach: float
) -> np.ndarray:
    """Largest angular gap (rad) between the directions from each centre to the targets.

    Args:
        centres: (m, 2) viewpoints, metres.
        targets: point sets (points, KD-tree of them), metres.
        reach: only targets within this distance of a centre are seen, metres.

    Returns:
        (m,) gaps in radians; 2 pi where a centre sees at most one target.
    """
    m = len(centres)
    centre_tree = cKDTree(centres)
    groups, vectors = [], []
    for points, tree in targets:
        if len(points) == 0:
            continue
        pairs = centre_tree.sparse_distance_matrix(tree, reach, output_type="ndarray")
        i, j = np.ascontiguousarray(pairs["i"]), np.ascontiguousarray(pairs["j"])
        groups.append(i)
        vectors.append(points[j] - centres[i])
    gaps = np.full(m, 2.0 * math.pi)
    if not groups:
        return gaps
    group = np.concatenate(groups).astype(np.intp)
    vec = np.concatenate(vectors)
    angle = np.arctan2(vec[:, 1], vec[:, 0])
    # Sort all directions by (centre, angle) in one go, with angle + pi in [0, 2 pi] < 8 as the
    # fraction of a single float key (much faster than lexsort), then work on the runs.
    order = np.argsort(group * 8.0 + (angle + math.pi), kind="stable")
    group, angle = group[order], angle[order]
    counts = np.bincount(group, minlength=m)
    seen = counts > 0
    ends = np.cumsum(counts)
    starts = ends - counts
    gaps[seen] = angle[starts[seen]] + 2.0 * math.pi - angle[ends[seen] - 1]
    steps = np.zeros(len(angle))
    steps[:-1] = np.diff(angle)
    steps[ends[seen] - 1] = 0.0  # the step from one centre's run into the next is no gap
    gaps[seen] = np.maximum(gaps[seen], np.maximum.reduceat(steps, starts[seen]))
    return gaps


def _holes(
    pts: np.ndarray,
    d_u: float,
    data: _FreeSpace,
    empty_radius: float,
    reach: float,
    max_gap_deg: float,
) -> list[Hole]:
    if len(pts) < 3:
        return []
    try:
        tri = Delaunay(pts)
    except (QhullError, ValueError):
        # Collinear or coincident robots: no triangle, hence no enclosed vacancy.
        return []
    centres = _circumcentres(pts, tri.simplices)
    centres = centres[np.isfinite(centres[:, 0]) & np.isfinite(centres[:, 1])]
    if len(centres) == 0:
        return []
    robot_tree = cKDTree(pts)
    # The distance to the nearest robot, not the circumradius formula, is what must be empty and
    # it stays right for the thin triangles along the hull.
    radius, _ = robot_tree.query(centres)
    empty = radius > empty_radius * d_u
    if not np.any(empty):
        return []
    centres, radius = centres[empty], radius[empty]
    inside = shapely.contains_xy(data.prepared, centres[:, 0], centres[:, 1])
    centres, radius = centres[inside], radius[inside]
    if len(centres) == 0:
        return []

    # More directions can only shrink a gap, so candidates the robots alone enclose are settled;
    # only the others (few, near walls) pay for the many boundary samples.
    max_gap = math.radians(max_gap_deg)
    enclosed = _max_angular_gaps(centres, [(pts, robot_tree)], reach * d_u) < max_gap
    if not np.all(enclosed):
        open_ = np.flatnonzero(~enclosed)
        samples = _boundary_samples(data, BOUNDARY_SAMPLE_SPACING * d_u)
        # Each candidate's nearest boundary point too: seen from very close to a wall, the
        # samples either side of the foot would leave a spurious gap of up to 180 deg; with the
        # foot it stays below 90 deg.
        lines = shapely.shortest_line(data.boundary, shapely.points(centres[open_]))
        feet = shapely.get_coordinates(lines)[0::2]
        targets = [(pts, robot_tree), samples, (feet, cKDTree(feet))]
        enclosed[open_] = _max_angular_gaps(centres[open_], targets, reach * d_u) < max_gap
    centres, radius = centres[enclosed], radius[enclosed]
    if len(centres) == 0:
        return []

    # Merge candidates whose empty circles overlap: several triangles share one vacancy.
    step = centres[:, None, :] - centres[None, :, :]
    first, second = np.nonzero(_dot(step, step) < (radius[:, None] + radius[None, :]) ** 2)
    labels = _component_labels(len(centres), first, second)
    holes = []
    for label in np.unique(labels):
        members = np.flatnonzero(labels == label)
        best = members[np.argmax(radius[members])]
        holes.append(Hole((float(centres[best, 0]), float(centres[best, 1])), float(radius[best])))
    holes.sort(key=lambda h: (-h.radius, h.centre))
    return holes


def find_holes(
    xy: np.ndarray,
    d_u: float,
    free_space: Polygon,
    empty_radius: float = HOLE_EMPTY_RADIUS,
    reach: float = HOLE_REACH,
    max_gap_deg: float = HOLE_MAX_GAP_DEG,
) -> list[Hole]:
    """Enclosed vacancies a robot would fit in (see the module docstring for the definition).

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        d_u: lattice side, metres.
        free_space: free space polygon (holes are obstacles), metres, world frame.
        empty_radius: a candidate must be farther than this from every robot, units of d_u.
        reach: robots and boundary samples farther than this from a candidate are not looked
            at, units of d_u.
        max_gap_deg: a candidate is enclosed if its largest angular gap is below this, degrees.

    Returns:
        Holes sorted by decreasing radius.
    """
    return _holes(_as_xy(xy), d_u, _free_space_data(free_space), empty_radius, reach, max_gap_deg)


# ------------------------------------------------------------------------------------ coverage


def _circle_edge_areas(p: np.ndarray, q: np.ndarray, radius: float) -> np.ndarray:
    """Signed area of circle & triangle (0, p, q) for each directed edge p -> q.

    Summed over the directed boundary of a region (in any order), these give the area of
    circle & region: the part of an edge inside the circle adds its triangle with the centre,
    the parts outside add the circular sector they subtend.

    Args:
        p: (..., 2) edge starts relative to the circle centre, metres.
        q: (..., 2) edge ends relative to the circle centre, metres.
        radius: circle radius, metres.

    Returns:
        (e,) signed areas, flattened, square metres (positive for counter-clockwise edges).
    """
    p, q = p.reshape(-1, 2), q.reshape(-1, 2)
    d = q - p
    # |p + t d| = radius at t = s1 <= s2; the edge is inside the circle for t in [s1, s2].
    qa = np.einsum("ij,ij->i", d, d)
    qb = np.einsum("ij,ij->i", p, d)
    qc = np.einsum("ij,ij->i", p, p) - radius * radius
    disc = qb * qb - qa * qc
    crosses = (disc > 0.0) & (qa > 0.0)
    root = np.sqrt(np.where(crosses, disc, 0.0))
    safe_qa = np.where(crosses, qa, 1.0)
    t1 = np.where(crosses, np.clip((-qb - root) / safe_qa, 0.0, 1.0), 1.0)[:, None]
    t2 = np.where(crosses, np.clip((-qb + root) / safe_qa, 0.0, 1.0), 1.0)[:, None]
    p1, p2 = p + t1 * d, p + t2 * d

    def sector(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return 0.5 * radius * radius * np.arctan2(_cross(u, v), np.einsum("ij,ij->i", u, v))

    return sector(p, p1) + 0.5 * _cross(p1, p2) + sector(p2, q)


def _padded_ccw_rings(polygons: np.ndarray) -> np.ndarray:
    """Exterior rings of convex polygons as a (p, k, 2) array, counter-clockwise and closed.

    Shorter rings are padded by repeating their closing vertex: zero-length edges that change
    neither an area nor a clipping.
    """
    coords, idx = shapely.get_coordinates(shapely.get_exterior_ring(polygons), return_index=True)
    counts = np.bincount(idx, minlength=len(polygons))
    starts = np.cumsum(counts) - counts
    rings = np.repeat(coords[starts][:, None, :], counts.max(), axis=1)
    rings[idx, np.arange(len(coords)) - starts[idx]] = coords
    clockwise = np.sum(_cross(rings[:, :-1], rings[:, 1:]), axis=1) < 0.0
    rings[clockwise] = rings[clockwise, ::-1]
    return rings


def _half_planes(rings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges of counter-clockwise closed rings as half-planes ``normal . x <= offset``.

    Args:
        rings: (..., k, 2) rings, metres (see _padded_ccw_rings).

    Returns:
        Outward normals (..., k - 1, 2) and offsets (..., k - 1); a padding edge has a zero
        normal and offset and so constrains nothing.
    """
    e = rings[..., 1:, :] - rings[..., :-1, :]
    normal = np.stack((e[..., 1], -e[..., 0]), axis=-1)
    return normal, _dot(normal, rings[..., :-1, :])


def _clip_segments(
    p: np.ndarray, q: np.ndarray, normal: np.ndarray, offset: np.ndarray, keep_on_edge: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Clip segments to convex polygons given as half-planes (Cyrus-Beck), batched.

    Args:
        p: (m, 2) segment starts, metres.
        q: (m, 2) segment ends, metres.
        normal: (m, k, 2) or (1, k, 2) outward normals of each segment's polygon.
        offset: (m, k) or (1, k) offsets of each segment's polygon.
        keep_on_edge: whether a segment running along a polygon edge is kept. Exactly one of
            the two boundaries of an intersection may keep such a shared piece.

    Returns:
        Clipped starts and ends, (m, 2); segments entirely outside become zero-length.
    """
    seg = q - p
    a = offset - _dot(p[:, None, :], normal)  # >= 0 where p is on the inner side
    b = _dot(seg[:, None, :], normal)  # the constraint is t * b <= a
    with np.errstate(divide="ignore", invalid="ignore"):
        t = a / b
    t_lo = np.max(np.where(b < 0.0, t, 0.0), axis=-1, initial=0.0)
    t_hi = np.min(np.where(b > 0.0, t, 1.0), axis=-1, initial=1.0)
    real = (normal[..., 0] != 0.0) | (normal[..., 1] != 0.0)
    outside = (a < 0.0) if keep_on_edge else ((a <= 0.0) & real)
    parallel_out = np.any((b == 0.0) & outside, axis=-1)
    t_hi = np.where(parallel_out | (t_hi < t_lo), t_lo, t_hi)
    return p + t_lo[:, None] * seg, p + t_hi[:, None] * seg


def _cell_hull_boundary(
    rings: np.ndarray, hull_ring: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Directed boundary edges of each convex cell & the convex hull region H.

    The boundary is the cells' edges clipped to H plus H's edges clipped to each cell; an edge
    shared by both is kept once, from the cell. Only pieces that can matter are clipped: a
    cell edge with both ends inside H is inside H (convexity), and an H edge is only tried
    against the cells whose bounding box it meets.

    Args:
        rings: (c, k, 2) counter-clockwise closed cell rings, metres.
        hull_ring: (h, 2) counter-clockwise closed ring of H, metres.

    Returns:
        Starts (m, 2), ends (m, 2), metres, and the cell index of each edge (m,).
    """
    c, k = rings.shape[:2]
    hull_normal, hull_offset = _half_planes(hull_ring)
    inside = np.all(rings @ hull_normal.T <= hull_offset, axis=-1)  # (c, k) vertices in H
    p, q = rings[:, :-1].reshape(-1, 2), rings[:, 1:].reshape(-1, 2)
    owner = np.repeat(np.arange(c), k - 1)
    cut = ~(inside[:, :-1] & inside[:, 1:]).reshape(-1)
    p, q = p.copy(), q.copy()
    p[cut], q[cut] = _clip_segments(
        p[cut], q[cut], hull_normal[None], hull_offset[None], keep_on_edge=True
    )

    hp, hq = hull_ring[:-1], hull_ring[1:]
    lo, hi = rings.min(axis=1), rings.max(axis=1)  # (c, 2) cell bounding boxes
    e_lo, e_hi = np.minimum(hp, hq), np.maximum(hp, hq)
    meets = (
        (e_lo[None, :, 0] <= hi[:, None, 0])
        & (e_lo[None, :, 1] <= hi[:, None, 1])
        & (e_hi[None, :, 0] >= lo[:, None, 0])
        & (e_hi[None, :, 1] >= lo[:, None, 1])
    )
    cell, edge = np.nonzero(meets)
    cell_normal, cell_offset = _half_planes(rings)
    hp, hq = _clip_segments(
        hp[edge], hq[edge], cell_normal[cell], cell_offset[cell], keep_on_edge=False
    )
    return np.concatenate((p, hp)), np.concatenate((q, hq)), np.concatenate((owner, cell))


def _polygonal_covered_area(pts: np.ndarray, radius: float, free_region: BaseGeometry) -> float:
    """The slower way to :func:`_covered_area`: a GEOS union of polygonal discs that
    circumscribe the true ones (so a little more area), square metres."""
    grow = 1.0 / math.cos(math.pi / (4 * _DISC_QUAD_SEGS))
    discs = shapely.buffer(shapely.points(pts), radius * grow, quad_segs=_DISC_QUAD_SEGS)
    return float(shapely.intersection(shapely.union_all(discs), free_region).area)


def _covered_area(
    pts: np.ndarray,
    radius: float,
    hull_region: BaseGeometry,
    free_region: BaseGeometry,
    disc_free: np.ndarray,
) -> float:
    """Area of (union of discs of ``radius`` around ``pts``) & H & F, square metres.

    A GEOS union of many discs is slow (about 10 ms for 130 robots), and so are many small
    overlays. Instead the plane is split into the robots' Voronoi cells: with equal radii a point
    of cell i inside any disc is inside disc i, so the area sought is the sum over i of
    area(disc i & cell i & H & F). The boundary of cell i & H (both convex) is found by clipping
    each one's edges to the other in numpy, and the area of a true circle & a polygon has a
    closed form over its boundary edges. Only the few robots whose disc is not inside F need a
    GEOS overlay with F.

    Args:
        pts: (n, 2) robot positions, metres, n >= 1.
        radius: disc radius, metres.
        hull_region: H, the buffered convex hull (convex polygon).
        free_region: F & H.
        disc_free: (n,) whether each robot's disc lies inside F.
    """
    # Coincident (to a nanometre) robots would break the one-cell-per-robot diagram.
    snapped = np.round(pts, 9)
    _, first = np.unique(snapped[:, 0] + 1j * snapped[:, 1], return_index=True)
    uniq, disc_free = pts[first], disc_free[first]
    xmin, ymin, xmax, ymax = hull_region.bounds
    frame = shapely.box(xmin - radius, ymin - radius, xmax + radius, ymax + radius)
    if len(uniq) == 1:
        cells = np.array([frame])
    else:
        try:
            diagram = shapely.voronoi_polygons(
                shapely.multipoints(uniq), extend_to=frame, ordered=True
            )
            cells = shapely.get_parts(diagram)
        except shapely.errors.GEOSException:
            cells = np.empty(0, dtype=object)
        if len(cells) != len(uniq):
            # No diagram with one cell per robot.
            return _polygonal_covered_area(uniq, radius, free_region)

    # Cells inside F & H need no clipping; only those on its border need the clipping below.
    shapely.prepare(free_region)
    within = shapely.contains(free_region, cells)
    total = 0.0
    if np.any(within):
        rings = _padded_ccw_rings(cells[within])
        rel = rings - uniq[within][:, None, :]
        total += float(np.sum(_circle_edge_areas(rel[:, :-1], rel[:, 1:], radius)))
    fast = np.flatnonzero(~within & disc_free)
    if len(fast):
        hull_ring = _padded_ccw_rings(np.array([hull_region]))[0]
        p, q, owner = _cell_hull_boundary(_padded_ccw_rings(cells[fast]), hull_ring)
        centre = uniq[fast[owner]]
        total += float(np.sum(_circle_edge_areas(p - centre, q - centre, radius)))
    slow = np.flatnonzero(~within & ~disc_free)
    if len(slow):
        try:
            clipped = shapely.intersection(cells[slow], free_region)
        except shapely.errors.GEOSException:
            # Robots exactly on a lattice give cells with zero-length edges, which GEOS's
            # overlay may refuse ("non-noded intersection") where they meet the border.
            return _polygonal_covered_area(uniq, radius, free_region)
        pieces, owner = shapely.get_parts(clipped, return_index=True)
        if len(pieces):
            rings, part = shapely.get_rings(pieces, return_index=True)
            coords, ring = shapely.get_coordinates(rings, return_index=True)
            edge = ring[:-1] == ring[1:]
            centre = uniq[slow[owner[part[ring[:-1][edge]]]]]
            signed = _circle_edge_areas(
                coords[:-1][edge] - centre, coords[1:][edge] - centre, radius
            )
            per_ring = np.abs(np.bincount(ring[:-1][edge], weights=signed, minlength=len(rings)))
            exterior = np.ones(len(rings), dtype=bool)
            exterior[1:] = part[1:] != part[:-1]  # get_rings lists each exterior before holes
            total += float(np.sum(np.where(exterior, per_ring, -per_ring)))
    return total


def _coverage(
    pts: np.ndarray,
    d_u: float,
    data: _FreeSpace,
    hull_margin: float,
    inside_clearance: tuple[np.ndarray, np.ndarray] | None = None,
) -> float:
    if len(pts) == 0:
        return 0.0
    hull = shapely.convex_hull(shapely.multipoints(pts))
    hull_region = shapely.buffer(hull, hull_margin * d_u, quad_segs=_HULL_QUAD_SEGS)
    if shapely.contains(data.prepared, hull_region):
        free_region = hull_region
    else:
        free_region = shapely.intersection(data.prepared, hull_region)
    region_area = free_region.area
    if region_area <= 0.0:
        return 0.0
    radius = COVERAGE_DISC_RADIUS * d_u
    inside, clearance = inside_clearance or _inside_and_clearance(pts, data)
    disc_free = inside & (clearance >= radius)
    covered = _covered_area(pts, radius, hull_region, free_region, disc_free)
    return float(min(max(covered / region_area, 0.0), 1.0))


def coverage(
    xy: np.ndarray, d_u: float, free_space: Polygon, hull_margin: float = COVERAGE_HULL_MARGIN
) -> float:
    """Share of the free space near the swarm covered by the robots' lattice discs.

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        d_u: lattice side, metres.
        free_space: free space polygon (holes are obstacles), metres, world frame.
        hull_margin: buffer of the convex hull of the robots, units of d_u.

    Returns:
        area(F & H & U) / area(F & H) in [0, 1] (see the module docstring); 0.0 for no robots
        or when the buffered hull misses the free space.
    """
    return _coverage(_as_xy(xy), d_u, _free_space_data(free_space), hull_margin)


# ------------------------------------------------------------------------------------- summary


def _stat(values: np.ndarray) -> tuple[float | None, float | None]:
    if len(values) == 0:
        return None, None
    return float(values.mean()), float(values.std())


def compute_metrics(
    xy: np.ndarray,
    d_u: float,
    sensing_radius: float,
    free_space: Polygon,
    robot_radius: float = 0.0,
) -> dict[str, float | int | list | None]:
    """All metrics of one swarm configuration as a flat JSON-friendly dict.

    Args:
        xy: (n, 2) robot positions, metres, world frame.
        d_u: lattice side, metres.
        sensing_radius: link distance for the components, metres.
        free_space: free space polygon (holes are obstacles), metres, world frame.
        robot_radius: robot disc radius for outside_free_space, metres.

    Returns:
        Keys: robots, within5, within1, nn_mean, nn_std (nearest-neighbour distance / d_u, None
        for n < 2), coordination_mean (None for n = 0), coordination_histogram (9 counts, index =
        number of neighbours, the last one >= 8), holes, hole_radii (/ d_u, decreasing),
        components, min_distance (/ d_u, None for n < 2), outside_free_space, wall_row_count,
        wall_row_mean, wall_row_std (/ d_u, None without a wall row), wall_row_share_ok (None
        without a wall row), coverage. Only built-in Python types.
    """
    pts = _as_xy(xy)
    n = len(pts)
    data = _free_space_data(free_space)
    nearest2 = nearest_distances(pts, 2)
    nn = nearest2[:, 0] / d_u
    nn_mean, nn_std = _stat(nn) if n >= 2 else (None, None)

    coord = coordination(pts, d_u)
    histogram = np.bincount(
        np.minimum(coord, COORDINATION_HISTOGRAM_MAX), minlength=COORDINATION_HISTOGRAM_MAX + 1
    )
    holes = _holes(pts, d_u, data, HOLE_EMPTY_RADIUS, HOLE_REACH, HOLE_MAX_GAP_DEG)
    inside, clearance = _inside_and_clearance(pts, data)
    row = _wall_row_of(inside, clearance, d_u)

    return {
        "robots": n,
        "within5": _within_share_of(nearest2, d_u, WITHIN_TOLERANCES[0]),
        "within1": _within_share_of(nearest2, d_u, WITHIN_TOLERANCES[1]),
        "nn_mean": nn_mean,
        "nn_std": nn_std,
        "coordination_mean": float(coord.mean()) if n else None,
        "coordination_histogram": [int(v) for v in histogram],
        "holes": len(holes),
        "hole_radii": [h.radius / d_u for h in holes],
        "components": components(pts, sensing_radius),
        "min_distance": float(nn.min()) if n >= 2 else None,
        "outside_free_space": _outside_count(inside, clearance, robot_radius),
        "wall_row_count": row.count,
        "wall_row_mean": row.mean,
        "wall_row_std": row.std,
        "wall_row_share_ok": row.share_ok,
        "coverage": _coverage(pts, d_u, data, COVERAGE_HULL_MARGIN, (inside, clearance)),
    }
