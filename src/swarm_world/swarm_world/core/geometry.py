"""Free-space geometry over shapely, vectorised over all robots.

All inputs and outputs are in the ``world`` frame, metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LinearRing, Polygon


@dataclass(frozen=True)
class BorderPoints:
    """The nearest point of each border ring, per robot, world frame.

    Attributes:
        robot: (m,) index of the robot each row belongs to.
        ring: (m,) index of the ring (0 = exterior wall, 1.. = obstacles).
        points: (m, 2) nearest border points, metres.
        tangents: (m,) direction of the border at that point, radians, oriented so that free
            space is on its left.
        distances: (m,) robot-to-point distances, metres.
    """

    robot: np.ndarray
    ring: np.ndarray
    points: np.ndarray
    tangents: np.ndarray
    distances: np.ndarray


# Points per call from which the cells pay for themselves (building them costs 20-50 ms once
# per distance; testing 10 000 points on them saves ~1.4 ms a call).
_GRID_FROM = 2000


class _InsideCells:
    """A grid over a region whose cells lie properly inside it: a point in such a cell is
    inside the region without a point-in-polygon test (a few numpy operations instead).

    Each cell is tested grown by a margin far above the rounding of a point's cell index, so
    a point put in a neighbouring cell by rounding is still inside.
    """

    def __init__(self, region: shapely.Geometry, per_side: int = 128) -> None:
        min_x, min_y, max_x, max_y = region.bounds
        extent = max(max_x - min_x, max_y - min_y)
        self.cell = extent / per_side
        self.origin = (min_x, min_y)
        self.columns = max(int(np.ceil((max_x - min_x) / self.cell)), 1)
        rows = max(int(np.ceil((max_y - min_y) / self.cell)), 1)
        margin = 1e-9 * (extent + max(abs(min_x), abs(min_y), abs(max_x), abs(max_y)))
        left = min_x + np.arange(self.columns) * self.cell
        bottom = min_y + np.arange(rows) * self.cell
        left, bottom = np.meshgrid(left, bottom)
        boxes = shapely.box(left - margin, bottom - margin, left + self.cell + margin,
                            bottom + self.cell + margin)
        self.inside = shapely.contains_properly(region, boxes).ravel()
        self.rows = rows

    def settled(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(n,) whether each point (metres) lies in a cell inside the region."""
        column = np.floor((x - self.origin[0]) / self.cell)
        row = np.floor((y - self.origin[1]) / self.cell)
        # Written so that NaN is outside.
        on_grid = (column >= 0) & (column < self.columns) & (row >= 0) & (row < self.rows)
        settled = np.zeros(x.shape[0], dtype=bool)
        index = (row[on_grid] * self.columns + column[on_grid]).astype(np.intp)
        settled[on_grid] = self.inside.take(index)
        return settled


class FreeSpace:
    """A polygon with holes: walls (its exterior) and obstacles (its holes).

    The polygon must be oriented (exterior counter-clockwise, holes clockwise), as
    :func:`swarm_world.core.scenario.load_scenario` returns it, so that walking along any ring
    keeps free space on the left.
    """

    def __init__(self, polygon: Polygon) -> None:
        self.polygon = polygon
        self.rings: list[LinearRing] = [polygon.exterior, *polygon.interiors]
        self.boundary = polygon.boundary
        self._lengths = np.array([ring.length for ring in self.rings])
        shapely.prepare(self.polygon)
        shapely.prepare(self.boundary)
        self._bands: dict[float, shapely.Geometry | None] = {}
        self._clear: dict[float, shapely.Geometry | None] = {}
        self._cells: dict[float, _InsideCells | None] = {}

    def near_border(self, xy: np.ndarray, within: float) -> np.ndarray:
        """(n,) a cheap superset of the points closer than ``within`` metres to the border.

        Every point closer is in it; a few a little farther may be too (they need the exact
        distance, as do the ones in it). Cheaper than the exact distance because it builds no
        shapely point: one point-in-polygon test on the coordinates, against the border
        grown by a margin (a band, kept per distance).
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        band = self._band(within)
        if band is None:
            return np.ones(xy.shape[0], dtype=bool)
        # The same booleans as the test on every point: the points in cells inside the clear
        # part (free space outside the band) are not in the band; only the others are tested.
        x, y = xy[:, 0], xy[:, 1]
        near = ~self._settled_in_clear(x, y, within)
        rest = np.flatnonzero(near)
        near[rest] = shapely.contains_xy(band, x[rest], y[rest])
        return near

    def _band(self, within: float) -> shapely.Geometry | None:
        """The border grown by a little more than ``within`` (None: everything is near)."""
        within = float(within)
        if within in self._bands:
            return self._bands[within]
        if not np.isfinite(within):
            band = None
        else:
            # GEOS approximates the round parts of a buffer by chords (with vertices on the
            # arc, so inside it by up to 1 - cos(pi / 4 quad_segs) = 0.5% of the distance at
            # 8) and simplifies the input by up to 1% of it: a 5% margin keeps the band a
            # superset of the points within the distance.
            band = self.boundary.buffer(1.05 * max(within, 0.0) + 1e-9, quad_segs=8)
            shapely.prepare(band)
        if len(self._bands) > 8:
            self._bands.clear()
            self._clear.clear()
            self._cells.clear()
        self._bands[within] = band
        return band

    def _clear_of(self, radius: float) -> shapely.Geometry | None:
        """Free space outside the band of ``radius``: where every disc of ``radius`` fits."""
        radius = float(radius)
        if radius not in self._clear:
            band = self._band(radius)
            clear = None if band is None else self.polygon.difference(band)
            if clear is not None:
                shapely.prepare(clear)
            self._clear[radius] = clear
        return self._clear[radius]

    def _settled_in_clear(self, x: np.ndarray, y: np.ndarray, radius: float) -> np.ndarray:
        """(n,) points that are surely in :meth:`_clear_of` ``radius`` (a cheap subset of them:
        those in grid cells properly inside it)."""
        radius = float(radius)
        clear = self._clear_of(radius)
        if x.shape[0] < _GRID_FROM:
            return np.zeros(x.shape[0], dtype=bool)
        if radius not in self._cells:
            self._cells[radius] = (None if clear is None or clear.is_empty
                                   else _InsideCells(clear))
        cells = self._cells[radius]
        return np.zeros(x.shape[0], dtype=bool) if cells is None else cells.settled(x, y)

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """(n,) whether each point is in free space (not on or beyond the border)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return shapely.contains_xy(self.polygon, xy[:, 0], xy[:, 1])

    def distance_to_border(self, xy: np.ndarray) -> np.ndarray:
        """(n,) distance from each point to the nearest border (wall or obstacle), metres."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return shapely.distance(self.boundary, shapely.points(xy))

    def discs_fit(self, xy: np.ndarray, radius: float) -> np.ndarray:
        """(n,) whether a disc of ``radius`` metres at each point lies inside free space."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        # Most points are clear of the border: one point-in-polygon test settles them; the
        # others get the exact test.
        clear = self._clear_of(radius)
        fit = self._settled_in_clear(xy[:, 0], xy[:, 1], radius)
        if clear is not None:  # the same booleans as the test on every point
            unsure = np.flatnonzero(~fit)
            fit[unsure] = shapely.contains_xy(clear, xy[unsure, 0], xy[unsure, 1])
        rest = np.flatnonzero(~fit)
        fit[rest] = self.contains(xy[rest]) & (self.distance_to_border(xy[rest]) >= radius)
        return fit

    def nearest_border(self, xy: np.ndarray, within: float) -> BorderPoints:
        """The nearest point of every ring closer than ``within`` metres to each point."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        # Exact distances only for the points near the border (at 10 000 robots on a lattice,
        # a few hundred): making a shapely point for every robot cost more than all the rest.
        candidates = np.flatnonzero(self.near_border(xy, within))
        points = shapely.points(xy[candidates])
        rows: list[tuple[np.ndarray, ...]] = []
        for ring_index, (ring, length) in enumerate(zip(self.rings, self._lengths)):
            close = np.flatnonzero(shapely.distance(ring, points) < within)
            if close.size == 0:
                continue
            near = candidates[close]
            along = shapely.line_locate_point(ring, points[close])
            foot = shapely.get_coordinates(shapely.line_interpolate_point(ring, along))
            # The tangent from two points just around the foot; rings are closed, so wrap.
            step = min(1e-3, 0.25 * length)
            ahead = shapely.get_coordinates(
                shapely.line_interpolate_point(ring, np.mod(along + step, length)))
            behind = shapely.get_coordinates(
                shapely.line_interpolate_point(ring, np.mod(along - step, length)))
            direction = ahead - behind
            tangents = np.arctan2(direction[:, 1], direction[:, 0])
            distances = np.hypot(*(foot - xy[near]).T)
            rows.append((near, np.full(near.size, ring_index), foot, tangents, distances))
        if not rows:
            empty = np.zeros(0)
            return BorderPoints(empty.astype(int), empty.astype(int), np.zeros((0, 2)), empty,
                                empty)
        robot, ring, foot, tangents, distances = (np.concatenate(parts) for parts in zip(*rows))
        order = np.lexsort((ring, robot))
        return BorderPoints(robot[order], ring[order], foot[order], tangents[order],
                            distances[order])
