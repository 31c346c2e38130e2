"""The default law: the paper's triangles, made to reach a uniform lattice (``--law lattice``).

Each rule is named and argued in ``docs/algorithm.md`` ("The default law"). In short:

1. **Every adjacent triangle, averaged.** The robot takes its first shell (the Gabriel
   neighbours among its filtered estimates), walks around it in angle, and for every
   consecutive pair that is itself a bond forms the paper's triangle: the point at d_u from both,
   on the robot's side. The target is the mean of those apexes. Picking one pair by noisy
   nearest distance biases short and switches pairs; the mean over all triangles does neither.
2. **Virtual points on the border.** A robot that nobody stands in front of (no neighbour closer
   than itself to its own foot point on the border) adds, for each shell neighbour in the same
   row, the paper's p_v: the midpoint of the two projected on the border. Alone at the border it
   keeps sqrt(3)/2 d_u from it. This works for walls and obstacles, curved or not.
3. **Hops into vacancies** ("surface tension", Sec. V's intent): see :mod:`swarm_robot.core.hops`.
4. **Collision avoidance** is the controller's (:mod:`swarm_robot.core.controller`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm_robot.core.law import Decision, Perception, inward_normal
from swarm_robot.core.planar import SQRT3, apex, project_on_line


@dataclass(frozen=True)
class LatticeParams:
    """Settings of the default law.

    Attributes:
        spacing: d_u, metres.
        bond_length: two neighbours closer than this (in d_u) are a bond and form a triangle.
        same_row: two robots are in the same border row when their distances to the border
            differ by less than this (in d_u).
        front_margin: a neighbour closer than (own distance - this, in d_u) to the robot's foot
            point stands in front of it.
    """

    spacing: float = 1.0
    bond_length: float = 1.4
    same_row: float = 0.35
    front_margin: float = 0.1

    def __post_init__(self) -> None:
        if self.spacing <= 0:
            raise ValueError(f"spacing must be > 0, got {self.spacing}")
        if not 1.0 < self.bond_length < 2.0:
            raise ValueError(f"bond_length must be in (1, 2) d_u, got {self.bond_length}")


def gabriel_shell(points: np.ndarray) -> np.ndarray:
    """Indices of the Gabriel neighbours of the origin among ``points`` (m, 2).

    j is one when no other point lies inside the circle whose diameter is origin-p_j: in a
    lattice these are exactly the six nearest, in a disordered swarm the ones "in view".
    """
    if points.shape[0] == 0:
        return np.zeros(0, dtype=int)
    middles = 0.5 * points
    radii = 0.5 * np.hypot(points[:, 0], points[:, 1])
    gaps = np.hypot(points[None, :, 0] - middles[:, None, 0], points[None, :, 1] - middles[:, None, 1])
    np.fill_diagonal(gaps, np.inf)
    return np.flatnonzero(np.all(gaps >= radii[:, None] - 1e-12, axis=1))


@dataclass(frozen=True)
class BorderRow:
    """The robot's relation to one border it stands in the first row of (body frame)."""

    foot: np.ndarray
    tangent: float
    distance: float


def front_rows(perception: Perception, params: LatticeParams) -> list[BorderRow]:
    """The borders the robot is in the first row of: nobody is nearer its foot point there."""
    border = perception.border
    points = perception.neighbours.positions
    rows = []
    for foot, tangent, distance in zip(border.feet, border.tangents, border.distances):
        margin = params.front_margin * params.spacing
        if points.shape[0]:
            to_foot = np.hypot(points[:, 0] - foot[0], points[:, 1] - foot[1])
            if np.any(to_foot < distance - margin):
                continue
        rows.append(BorderRow(foot, float(tangent), float(distance)))
    return rows


def virtual_points(row: BorderRow, shell: np.ndarray, params: LatticeParams) -> list[np.ndarray]:
    """The paper's p_v for each shell neighbour in the same border row as the robot."""
    inward = inward_normal(row.tangent)
    virtual = []
    for p in shell:
        height = float(np.dot(p - row.foot, inward))  # the neighbour's distance to the border
        if abs(height - row.distance) < params.same_row * params.spacing:
            virtual.append(project_on_line(0.5 * p, row.foot, row.tangent))
    return virtual


class LatticeLaw:
    """The default law."""

    name = "lattice"

    def __init__(self, params: LatticeParams) -> None:
        self.params = params

    def decide(self, perception: Perception) -> Decision:
        params = self.params
        du = params.spacing
        points = perception.neighbours.positions
        rows = front_rows(perception, params)
        if points.shape[0] == 0:
            if rows:
                nearest = min(rows, key=lambda r: r.distance)
                target = nearest.foot + SQRT3 / 2.0 * du * inward_normal(nearest.tangent)
                return Decision(target, mode="border-alone")
            return Decision(None, mode="alone")

        shell = points[gabriel_shell(points)]
        anchors = [*shell]
        for row in rows:
            anchors += virtual_points(row, shell, params)
        triangles = self._triangles(np.array(anchors))
        targets = [t for t, _, _ in triangles]
        # Alone in front of a border (no same-row neighbour), keep sqrt(3)/2 d_u from it.
        for row in rows:
            if not virtual_points(row, shell, params):
                targets.append(row.foot + SQRT3 / 2.0 * du * inward_normal(row.tangent))
        if not targets:
            # No triangle yet: keep d_u from the nearest neighbour.
            nearest = points[int(np.argmin(np.hypot(points[:, 0], points[:, 1])))]
            distance = math.hypot(*nearest)
            return Decision(nearest - du * nearest / distance, nearest, None, "pair")
        target = np.mean(targets, axis=0)
        if triangles:
            # Report the triangle the robot sits in: the one whose apex is nearest to it.
            _, s1, s2 = min(triangles, key=lambda t: float(np.hypot(*t[0])))
        else:
            s1, s2 = shell[0] if len(shell) else None, None
        return Decision(target, s1, s2, "triangles")

    def _triangles(self, anchors: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(apex, a, b) for every angularly consecutive pair of anchors that forms a bond."""
        count = anchors.shape[0]
        if count < 2:
            return []
        du = self.params.spacing
        order = np.argsort(np.arctan2(anchors[:, 1], anchors[:, 0]))
        ring = anchors[order]
        bearings = np.arctan2(ring[:, 1], ring[:, 0])
        triangles = []
        for index in range(count):
            a, b = ring[index], ring[(index + 1) % count]
            gap = (bearings[(index + 1) % count] - bearings[index]) % (2.0 * math.pi)
            if gap >= math.pi or gap <= 1e-9:
                continue  # an open side of the robot, not a triangle around it
            if math.hypot(*(b - a)) > self.params.bond_length * du:
                continue
            point = apex(a, b, np.zeros(2), du)
            if point is not None:
                triangles.append((point, a, b))
        return triangles
