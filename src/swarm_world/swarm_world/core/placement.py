"""Initial and replacement positions: an arbitrary, distinct, seeded spread."""

from __future__ import annotations

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from swarm_world.core.geometry import FreeSpace

_TRIES_PER_ROBOT = 2000


def spread(count: int, region: Polygon, free_space: FreeSpace, min_separation: float,
           body_radius: float, rng: np.random.Generator,
           existing_xy: np.ndarray | None = None) -> np.ndarray:
    """``count`` poses (x, y, theta) drawn uniformly in ``region`` ∩ free space.

    Each position keeps ``min_separation`` metres from every other (new or ``existing_xy``) and
    its whole disc inside free space; headings are uniform. Raises ``ValueError`` when the
    region is too small for that many robots.
    """
    usable = region.intersection(free_space.polygon)
    if usable.is_empty:
        raise ValueError("the placement region does not overlap the free space")
    xmin, ymin, xmax, ymax = usable.bounds
    shapely.prepare(usable)
    placed = [] if existing_xy is None else [tuple(p) for p in np.asarray(existing_xy)[:, :2]]
    fixed = len(placed)
    tries = 0
    while len(placed) - fixed < count:
        tries += 1
        if tries > _TRIES_PER_ROBOT * max(count, 1):
            raise ValueError(f"could not place {count} robots {min_separation:g} m apart in a "
                             f"region of {usable.area:.1f} m^2; enlarge the region")
        candidate = (rng.uniform(xmin, xmax), rng.uniform(ymin, ymax))
        if not shapely.contains_xy(usable, *candidate):
            continue
        if not free_space.discs_fit(np.array([candidate]), body_radius)[0]:
            continue
        if placed and cKDTree(placed).query(candidate)[0] < min_separation:
            continue
        placed.append(candidate)
    xy = np.array(placed[fixed:], dtype=float).reshape(-1, 2)
    headings = rng.uniform(-np.pi, np.pi, size=xy.shape[0])
    return np.column_stack((xy, headings))
