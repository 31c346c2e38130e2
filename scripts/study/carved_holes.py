"""Holes by the metric next to a disc cut out of a perfect lattice, whatever its placement.

    .venv/bin/python scripts/study/carved_holes.py --placements 100

No law and no relaxation: a rigid triangular lattice of d_u = 1 m at a random orientation and
offset, with every site nearer than a clearance to a disc of radius 1 m removed (the law's
``site_clearance`` does this to a border), and ``metrics.find_holes`` of ``docs/results.md``
counted within 1.5 d_u of the disc. Prints, for each clearance, the share of placements with at
least one such hole and the mean count.
"""

from __future__ import annotations

import argparse

import numpy as np
from shapely.geometry import Point, box

from swarm_world.core.metrics import find_holes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--placements", type=int, default=100)
    parser.add_argument("--clearances", type=float, nargs="+",
                        default=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    free_space = box(-9.0, -9.0, 9.0, 9.0).difference(Point(0.0, 0.0).buffer(1.0, 256))
    i, j = np.meshgrid(np.arange(-14, 15), np.arange(-14, 15))
    lattice = np.stack([i + 0.5 * j, j * np.sqrt(3.0) / 2.0], -1).reshape(-1, 2)
    for clearance in args.clearances:
        counts = []
        for _ in range(args.placements):
            angle = rng.uniform(0.0, np.pi / 3.0)
            turn = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
            sites = (lattice + rng.uniform(-0.5, 0.5, 2)) @ turn.T
            radius = np.hypot(*sites.T)
            sites = sites[(radius - 1.0 >= clearance) & (radius < 6.0)]
            holes = find_holes(sites, 1.0, free_space)
            counts.append(sum(1 for hole in holes if np.hypot(*hole.centre) < 2.5))
        counts = np.array(counts)
        print(f"clearance {clearance:.2f} d_u: a hole by the disc in {np.mean(counts > 0):.2f} "
              f"of {args.placements} placements, {counts.mean():.2f} holes on average")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
