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
        return shapely.contains_xy(band, xy[:, 0], xy[:, 1])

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
        fit = (np.zeros(xy.shape[0], dtype=bool) if clear is None
               else shapely.contains_xy(clear, xy[:, 0], xy[:, 1]))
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
