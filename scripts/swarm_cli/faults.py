"""Failures and replacements: which robots to kill, and when the swarm counts as repaired.

Pure functions over ground truth (world frame, metres); the orchestrator applies them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, cKDTree
from shapely.geometry import Point, Polygon

from swarm_world.core import metrics


def interior_robots(xy: np.ndarray, names: list[str], count: int, spacing: float,
                    free_space: Polygon, rng: np.random.Generator) -> list[str]:
    """``count`` robots deep inside the swarm and apart from each other.

    Their removal opens ``count`` separate holes (as in the paper's Fig. 10): candidates have a
    full ring of six neighbours, are at least two rows from the swarm's hull and from the
    border, and are more than two d_u from one another. Among equally deep ones the choice is
    random (seeded). When too few are that far apart (a small swarm), the deepest of the rest
    make up the count, so that ``--fail N`` kills N; fewer than ``count`` come back only when
    the swarm has too few robots.
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if count <= 0 or xy.shape[0] == 0:
        return []
    coordination = metrics.coordination(xy, spacing)
    depth = _depth(xy, free_space)
    full_ring = (coordination >= 6).astype(int)
    order = np.lexsort((rng.random(xy.shape[0]), -np.minimum(depth, 4.0 * spacing), -full_ring))
    chosen: list[int] = []
    for index in order:
        if len(chosen) == count:
            break
        if chosen and np.min(np.hypot(*(xy[chosen] - xy[index]).T)) <= 2.0 * spacing:
            continue
        chosen.append(int(index))
    for index in order:
        if len(chosen) == count:
            break
        if int(index) not in chosen:
            chosen.append(int(index))
    return [names[i] for i in chosen]


def _depth(xy: np.ndarray, free_space: Polygon) -> np.ndarray:
    """Distance of each robot to the swarm's hull or to the border, whichever is nearer."""
    border = np.array([free_space.boundary.distance(Point(p)) for p in xy])
    if xy.shape[0] < 3:
        return border
    hull = Polygon(xy[ConvexHull(xy).vertices])
    inside = np.array([hull.exterior.distance(Point(p)) for p in xy])
    return np.minimum(border, inside)


@dataclass(frozen=True)
class Snapshot:
    """The figures compared before a failure, just after it, and after repair."""

    time: float
    robots: int
    holes: int
    coverage: float
    within5: float
    components: int

    @staticmethod
    def of(time: float, xy: np.ndarray, spacing: float, sensing_radius: float,
           free_space: Polygon) -> Snapshot:
        return Snapshot(time, int(xy.shape[0]), len(metrics.find_holes(xy, spacing, free_space)),
                        metrics.coverage(xy, spacing, free_space),
                        metrics.within_share(xy, spacing, 0.05),
                        metrics.components(xy, sensing_radius))


def robots_near_neighbours(xy: np.ndarray, names: list[str], which: list[str], spacing: float,
                           tolerance: float = 0.05) -> float:
    """Share of the robots ``which`` whose two nearest neighbours are within d_u (1 +- tol)."""
    if not which:
        return 0.0
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    distances, _ = cKDTree(xy).query(xy, k=3)
    ok = np.all(np.abs(distances[:, 1:3] - spacing) <= tolerance * spacing, axis=1)
    index = {name: i for i, name in enumerate(names)}
    present = [index[n] for n in which if n in index]
    return float(np.mean(ok[present])) if present else 0.0
