"""The default law: the paper's triangles, made to reach a uniform lattice (``--law lattice``).

Each rule is named and argued in ``docs/algorithm.md`` ("The default law"). In short, each step
the robot, alone, in its own body frame (x forward, y left, metres, robot at the origin):

1. **Fits the local lattice** to what it sees: the orientation from the 6-fold average of the
   directions of all bonds (pairs about d_u apart) among the robots within SB, and the offset
   from the circular mean of everyone's position modulo the lattice. A border it stands in front
   of joins the fit: its direction is a lattice direction and it is a row of the lattice.
2. **Chooses a site** of that lattice: normally the nearest one. It moves to another empty site
   within reach only when the new one has at least two more occupied neighbours (surface
   tension: arms fold in, notches fill, holes close from the rim), or when its site is taken by
   a robot nearer to it. Claims are randomised and committed, so robots around a vacancy do not
   all rush in at once and then back off.
3. **Forms the paper's triangles around that site**: for every two lattice-adjacent neighbours
   of the site, the point at d_u from both on the site's side; near a border, with the paper's
   virtual point p_v. The target is the mean of those apexes. Averaging over every triangle
   removes the short bias of choosing one pair by noisy nearest distance.

Collision avoidance is the controller's (:mod:`swarm_robot.core.controller`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm_robot.core.law import Decision, Perception, inward_normal
from swarm_robot.core.planar import SQRT3, apex, project_on_line, rotation

# Lattice-index offsets of the six neighbours of a site, counter-clockwise.
NEIGHBOUR_OFFSETS = ((1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1))


@dataclass(frozen=True)
class LatticeParams:
    """Settings of the default law; lengths in units of d_u unless they say metres.

    Attributes:
        spacing: d_u, metres.
        bond_tolerance: two robots within d_u (1 +- this) are a bond of the lattice fit.
        fit_scale: Gaussian length of the fit's weights: nearer robots count more.
        border_weight: weight of a border in the orientation fit, relative to all bonds seen.
        border_align: a border within this angle (radians) of a lattice direction sets the rows.
        site_clearance: a site nearer than this to a border is no site (it is the border's).
        occupied_radius: a robot within this of a site occupies it.
        move_gain: a robot moves to another site when that one has this many more neighbours.
        reach: sites within this distance of the robot are candidates.
        claim_probability: chance per step to start a move, once worth it.
    """

    spacing: float = 1.0
    bond_tolerance: float = 0.25
    fit_scale: float = 2.5
    border_weight: float = 1.0
    border_align: float = math.radians(15.0)
    site_clearance: float = 0.5
    occupied_radius: float = 0.45
    move_gain: int = 2
    reach: float = 2.1
    claim_probability: float = 0.25

    def __post_init__(self) -> None:
        if self.spacing <= 0:
            raise ValueError(f"spacing must be > 0, got {self.spacing}")
        if not 0 < self.bond_tolerance < 0.5:
            raise ValueError(f"bond_tolerance must be in (0, 0.5), got {self.bond_tolerance}")
        if self.move_gain < 1:
            raise ValueError(f"move_gain must be >= 1, got {self.move_gain}")
        if not 0 <= self.claim_probability <= 1:
            raise ValueError("claim_probability must be in [0, 1]")


@dataclass(frozen=True)
class BorderRow:
    """A border the robot is in the first row of, body frame (foot point, direction, distance)."""

    foot: np.ndarray
    tangent: float
    distance: float

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (metres) of points from the border line, positive in free space."""
        return (np.asarray(points).reshape(-1, 2) - self.foot) @ inward_normal(self.tangent)


def front_rows(perception: Perception, params: LatticeParams) -> list[BorderRow]:
    """Borders the robot is in the first row of: nobody stands nearer to its foot point."""
    points = perception.neighbours.positions
    border = perception.border
    rows = []
    for foot, tangent, distance in zip(border.feet, border.tangents, border.distances):
        if points.shape[0]:
            to_foot = np.hypot(points[:, 0] - foot[0], points[:, 1] - foot[1])
            if np.any(to_foot < distance - 0.1 * params.spacing):
                continue
        rows.append(BorderRow(np.asarray(foot, dtype=float), float(tangent), float(distance)))
    return rows


@dataclass(frozen=True)
class LatticeFit:
    """A triangular lattice in the body frame: site n (integer pair) is at basis @ (n + offset)."""

    basis: np.ndarray  # columns a1, a2, metres
    inverse: np.ndarray
    offset: np.ndarray  # fractional, in [-0.5, 0.5)
    bonds: int

    def site(self, index: tuple[int, int] | np.ndarray) -> np.ndarray:
        return self.basis @ (np.asarray(index, dtype=float) + self.offset)

    def nearest_index(self, points: np.ndarray) -> np.ndarray:
        """(m, 2) integer index of the site nearest to each point (m, 2)."""
        fractional = np.asarray(points).reshape(-1, 2) @ self.inverse.T - self.offset
        # Rounding in the skew basis can miss the nearest site by one; check the neighbours.
        base = np.floor(fractional).astype(int)
        best = base.copy()
        best_distance = np.full(base.shape[0], np.inf)
        for di in (0, 1):
            for dj in (0, 1):
                index = base + (di, dj)
                positions = (index + self.offset) @ self.basis.T
                distance = np.hypot(*(positions - np.asarray(points).reshape(-1, 2)).T)
                better = distance < best_distance
                best[better], best_distance[better] = index[better], distance[better]
        return best


def _circular_mean(values: np.ndarray, weights: np.ndarray) -> float:
    """Weighted mean of fractional values on the unit circle, in [-0.5, 0.5)."""
    total = np.sum(weights * np.exp(2j * np.pi * values))
    return float(np.angle(total) / (2.0 * np.pi)) if abs(total) > 1e-12 else 0.0


def fit_lattice(points: np.ndarray, rows: list[BorderRow], borders: list[BorderRow],
                params: LatticeParams) -> LatticeFit | None:
    """Fit a lattice of spacing d_u to the robot (origin), its neighbours and its borders.

    ``rows`` are the borders the robot is in the first row of, ``borders`` all it sees.

    Returns None when there is nothing to fit: no bond and no border.
    """
    du = params.spacing
    everyone = np.vstack((np.zeros((1, 2)), np.asarray(points).reshape(-1, 2)))
    weights = np.exp(-np.sum(everyone ** 2, axis=1) / (2.0 * (params.fit_scale * du) ** 2))
    gaps = everyone[None, :, :] - everyone[:, None, :]
    lengths = np.hypot(gaps[..., 0], gaps[..., 1])
    first, second = np.nonzero(np.triu(np.abs(lengths - du) < params.bond_tolerance * du, 1))
    angles = np.arctan2(gaps[first, second, 1], gaps[first, second, 0])
    pair_weights = weights[first] * weights[second]
    z = np.sum(pair_weights * np.exp(6j * angles))
    # Every border in view pulls the lattice's directions toward its own, the nearer the more:
    # that is what aligns the rows above the first with the wall.
    # Its weight is relative to all the bonds seen, so that it dominates near the border.
    for border in borders:
        weight = params.border_weight * math.exp(-(border.distance / (2.0 * du)) ** 2)
        z += weight * max(1.0, float(pair_weights.sum())) * np.exp(6j * border.tangent)
    if first.size == 0 and not borders:
        return None
    theta = float(np.angle(z) / 6.0)
    # Rows along the nearest border when it is (nearly) a lattice direction.
    aligned = None
    near_rows = [row for row in rows if row.distance < 1.5 * du]
    if near_rows:
        row = min(near_rows, key=lambda r: r.distance)
        turn = round((row.tangent - theta) / (math.pi / 3.0))
        if abs(row.tangent - theta - turn * math.pi / 3.0) < params.border_align:
            theta += turn * math.pi / 3.0
            aligned = row
    a1 = du * np.array([math.cos(theta), math.sin(theta)])
    a2 = rotation(math.pi / 3.0) @ a1
    basis = np.column_stack((a1, a2))
    inverse = np.linalg.inv(basis)
    # The offset comes from the neighbours only: were the robot to count itself (with the
    # largest weight), it would always find itself on a site, and two robots crowding one
    # site would each believe the site theirs.
    fractional = everyone[1:] @ inverse.T
    others = weights[1:]
    if not others.size:
        fractional, others = np.zeros((1, 2)), np.ones(1)
    offset = np.array([_circular_mean(fractional[:, 0], others),
                       _circular_mean(fractional[:, 1], others)])
    if aligned is not None:
        # The border line is a row: its points share the second fractional coordinate.
        wall = float((aligned.foot @ inverse.T)[1])
        total = (np.sum(others * np.exp(2j * np.pi * fractional[:, 1]))
                 + params.border_weight * np.exp(2j * np.pi * wall))
        offset[1] = float(np.angle(total) / (2.0 * np.pi))
    return LatticeFit(basis, inverse, offset, int(first.size))


class LatticeLaw:
    """The default law; keeps one piece of memory: the site it has committed to move to."""

    name = "lattice"

    def __init__(self, params: LatticeParams, rng: np.random.Generator | None = None) -> None:
        self.params = params
        self.rng = rng if rng is not None else np.random.default_rng()
        self._claim: np.ndarray | None = None  # body-frame position of a committed site

    def carry(self, transform: tuple[np.ndarray, np.ndarray]) -> None:
        """Move the committed site into the new body frame (F @ p + offset)."""
        if self._claim is not None:
            F, offset = transform
            self._claim = F @ self._claim + offset

    def decide(self, perception: Perception) -> Decision:
        params = self.params
        du = params.spacing
        points = perception.neighbours.positions
        rows = front_rows(perception, params)
        borders = [BorderRow(np.asarray(f, dtype=float), float(t), float(d)) for f, t, d in
                   zip(perception.border.feet, perception.border.tangents,
                       perception.border.distances)]
        fit = fit_lattice(points, rows, borders, params)
        if fit is None:
            return self._approach(points, rows)

        indices = fit.nearest_index(points)
        sites = (indices + fit.offset) @ fit.basis.T
        slack = np.hypot(*(points - sites).T) if points.shape[0] else np.zeros(0)
        occupant: dict[tuple[int, int], int] = {}
        for j, (index, gap) in enumerate(zip(map(tuple, indices), slack)):
            if gap < params.occupied_radius * du and (
                    index not in occupant or gap < slack[occupant[index]]):
                occupant[index] = j
        own = tuple(fit.nearest_index(np.zeros((1, 2)))[0])

        normals = [inward_normal(t) for t in perception.border.tangents]

        def valid(index: tuple[int, int]) -> bool:
            position = fit.site(index)
            return all(float(np.dot(position - foot, normal)) >= params.site_clearance * du
                       for foot, normal in zip(perception.border.feet, normals))

        def available(index: tuple[int, int]) -> bool:
            if not valid(index):
                return False
            j = occupant.get(index)
            return j is None or slack[j] > math.hypot(*fit.site(index))

        def score(index: tuple[int, int]) -> int:
            total = 0
            for di, dj in NEIGHBOUR_OFFSETS:
                neighbour = (index[0] + di, index[1] + dj)
                if neighbour in occupant or not valid(neighbour):
                    total += 1  # a robot there, or the border: either holds the site
            return total

        site = self._choose(fit, own, available, score)
        target, s1, s2 = self._triangles(fit, site, occupant, points, rows)
        mode = "move" if site != own else "triangles"
        return Decision(target, s1, s2, mode, hold=site != own)

    def _choose(self, fit: LatticeFit, own: tuple[int, int], available, score
                ) -> tuple[int, int]:
        """The site to go to: the own one, a committed one, or a better empty one nearby."""
        params = self.params
        du = params.spacing
        if self._claim is not None:
            index = tuple(fit.nearest_index(self._claim.reshape(1, 2))[0])
            reached = math.hypot(*fit.site(index)) < 0.15 * du
            if reached or not available(index) or index == own:
                self._claim = None
            else:
                self._claim = fit.site(index)
                return index
        own_ok = available(own)
        own_score = score(own) if own_ok else -1
        best, best_score = own, own_score
        span = int(math.ceil(params.reach)) + 1
        for di in range(-span, span + 1):
            for dj in range(-span, span + 1):
                index = (own[0] + di, own[1] + dj)
                if index == own or math.hypot(*fit.site(index)) > params.reach * du:
                    continue
                if not available(index):
                    continue
                value = score(index)
                if value > best_score or (value == best_score and best != own and
                                          math.hypot(*fit.site(index)) <
                                          math.hypot(*fit.site(best))):
                    best, best_score = index, value
        if best == own:
            return own
        # Forced when the own site is taken by a nearer robot; voluntary moves are randomised.
        forced = not own_ok
        gain = best_score >= own_score + params.move_gain
        if forced or (gain and self.rng.random() < params.claim_probability):
            self._claim = fit.site(best)
            return best
        return own

    def _triangles(self, fit: LatticeFit, site: tuple[int, int],
                   occupant: dict[tuple[int, int], int], points: np.ndarray,
                   rows: list[BorderRow]):
        """Mean apex of the triangles of lattice-adjacent neighbours around ``site``."""
        du = self.params.spacing
        centre = fit.site(site)
        ring: list[np.ndarray | None] = []
        for di, dj in NEIGHBOUR_OFFSETS:
            j = occupant.get((site[0] + di, site[1] + dj))
            ring.append(points[j] if j is not None else None)
        # In a border row the sites below are on the border: the paper's virtual point p_v (the
        # midpoint of the robot and its row neighbour, projected on the border) is that site.
        for row in rows:
            for k, (di, dj) in enumerate(NEIGHBOUR_OFFSETS):
                below = fit.site((site[0] + di, site[1] + dj))
                if ring[k] is None and row.height(below)[0] < 0.25 * du:
                    ring[k] = project_on_line(below, row.foot, row.tangent)
        apexes, pairs = [], []
        for k in range(6):
            a, b = ring[k], ring[(k + 1) % 6]
            if a is None or b is None:
                continue
            point = apex(a, b, centre, du)
            if point is not None:
                apexes.append(point)
                pairs.append((a, b))
        if not apexes:
            present = [p for p in ring if p is not None]
            return centre, (present[0] if present else None), None
        target = np.mean(apexes, axis=0)
        s1, s2 = min(pairs, key=lambda ab: float(np.hypot(*(apex(*ab, centre, du) - target))))
        return target, s1, s2

    def _approach(self, points: np.ndarray, rows: list[BorderRow]) -> Decision:
        """Nobody at bond distance and no border near: close in on the nearest robot."""
        du = self.params.spacing
        if points.shape[0] == 0:
            if rows:
                row = min(rows, key=lambda r: r.distance)
                return Decision(row.foot + SQRT3 / 2.0 * du * inward_normal(row.tangent),
                                mode="border-alone")
            return Decision(None, mode="alone")
        nearest = points[int(np.argmin(np.hypot(points[:, 0], points[:, 1])))]
        distance = math.hypot(*nearest)
        return Decision(nearest - du * nearest / distance, nearest, None, "approach")
