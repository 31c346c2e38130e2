"""The default law: the paper's triangles, made to reach a uniform lattice (``--law lattice``).

Each rule is named and argued in ``docs/algorithm_default_law.md``. In short, each step the
robot, alone, in its own body frame (x forward, y left, metres, robot at the origin):

0. **Grows the lattice from the border** (``growth``): it follows the rules below only once it
   is anchored (a border in its first-row range, or two neighbours its filters see standing
   still that form a triangle with it); until then it is fluid, and heads for the best free
   apex of two still robots in view, or keeps with its neighbours, drifting, so that nobody
   takes it for still. One crystal grows from the wall instead of a grain from every patch.
1. **Fits the local lattice** to what it sees (:func:`fit_lattice`): the orientation from the
   6-fold average of the directions of all bonds (pairs about d_u apart) among the robots within
   SB, pulled toward the direction of every border in view; the offset from the circular mean of
   the neighbours' positions modulo the lattice. A border the robot stands in the first row of
   fixes both: the rows run along it and the line of the border is a row.
2. **Maps the sites around it** (:func:`survey`): which are occupied, which belong to a border,
   how many occupied-or-border neighbours each has (its *score*: the number of equilateral
   triangles a robot there could be part of, the paper's max sum E_i).
3. **Chooses a site** (:meth:`LatticeLaw._choose`): its own, unless it is taken by a nearer
   robot (then the best free one in view), or a site in reach scores at least ``move_gain``
   more (surface tension: arms fold in, notches fill), or an enclosed vacancy next to it lies on
   the border side of it (vacancy migration: vacancies travel away from the border, to the free
   surface, where the surface-tension rule fills them), or, for a robot on an arm or a ledge
   with nothing better in reach, an adjacent site as good as its own on the side where more
   robots are (surface drift: it brings into view a notch whose ring it could not see). Moves
   are randomised and committed, so robots around a vacancy do not all rush in at once and
   then back off.
4. **Forms the paper's triangles around that site** (:func:`triangle_target`): for every two
   lattice-adjacent neighbours of the site, the point at d_u from both on the site's side; where
   a neighbouring site is the border's, the paper's virtual point p_v on the border takes its
   place. The target is the mean of those apexes: averaging over every triangle removes the
   short bias of choosing one pair by noisy nearest distance.
5. **Settles** (:meth:`LatticeLaw._settle`): it stays still until the target is further than a
   threshold tied to the filter's current uncertainty, then moves until it is well within it.
   As the neighbours' estimates sharpen the thresholds shrink, so small strains keep relaxing
   while noise alone does not make the robot twitch.

Collision avoidance is the controller's (:mod:`swarm_robot.core.controller`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from swarm_robot.core.law import Decision, Perception, inward_normal
from swarm_robot.core.planar import apex_xy, apexes, rotation

# Lattice-index offsets of the six neighbours of a site, counter-clockwise from a1.
NEIGHBOUR_OFFSETS = ((1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1))


def _grid(radius: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index offsets of the sites within ``radius`` lattice spacings, nearest first.

    Returns (K, 2) offsets, (K,) their distances in spacings, and (K, 6) the row of each one's
    six neighbours (-1 where a neighbour lies outside the grid).
    """
    span = range(-radius - 1, radius + 2)
    offsets = sorted(((i, j) for i in span for j in span if i * i + j * j + i * j <= radius ** 2),
                     key=lambda ij: (ij[0] ** 2 + ij[1] ** 2 + ij[0] * ij[1], ij))
    where = {ij: k for k, ij in enumerate(offsets)}
    neighbours = np.array([[where.get((i + di, j + dj), -1) for di, dj in NEIGHBOUR_OFFSETS]
                           for i, j in offsets], dtype=int)
    array = np.array(offsets, dtype=int)
    distances = np.sqrt(array[:, 0] ** 2 + array[:, 1] ** 2 + array[:, 0] * array[:, 1])
    return array, distances, neighbours


# The sites a robot can judge: everything within 3 spacings of its own site covers its SB.
GRID_OFFSETS, GRID_DISTANCES, GRID_NEIGHBOURS = _grid(3)
_GRID_RADIUS = 3
_GRID_LOOKUP = np.full((2 * _GRID_RADIUS + 3, 2 * _GRID_RADIUS + 3), -1, dtype=int)
_GRID_LOOKUP[GRID_OFFSETS[:, 0] + _GRID_RADIUS + 1, GRID_OFFSETS[:, 1] + _GRID_RADIUS + 1] = \
    np.arange(len(GRID_OFFSETS))
# The four corners of a lattice rhombus, as index offsets from its first.
_RHOMBUS = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])[None]
_ROTATE_60 = rotation(math.pi / 3.0)
_PAIRS: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # np.triu_indices(m, 1), by m
# Surface drift (LatticeParams.surface_drift) is for robots in at most this many triangles: the
# ends of arms and ledges; a robot on a straight free edge of the lattice is in four.
_DRIFT_SCORE = 2
# With LatticeParams.unseen_unknown, a hole whose far rim is out of view is enclosed when the
# held sites round it leave no wider gap than this, radians. The metric's holes
# (swarm_world.core.metrics) allow 100 degrees; a robot on the rim of a hole 2-3 d_u across
# sees all but about a quarter of it, while a notch of the free surface leaves half a turn open.
_ENCLOSING_GAP = math.radians(150.0)
# ... and only for a robot whose own site is held all round but for the hole's site it would
# step into: on the growing front, or on a ragged free edge, a robot's far view is mostly
# unfilled space, and an inferred hole there is the swarm's outside.
_INFERRED_RIM_SCORE = 5


def _upper_pairs(count: int) -> tuple[np.ndarray, np.ndarray]:
    """Every pair i < j of ``count`` items, row by row (np.nonzero's order on an upper
    triangle); cached, as a robot sees the same few counts over and over."""
    pairs = _PAIRS.get(count)
    if pairs is None:
        pairs = _PAIRS[count] = np.triu_indices(count, 1)
    return pairs


@dataclass(frozen=True)
class LatticeParams:
    """Settings of the default law; lengths in units of d_u unless they say metres.

    Attributes:
        spacing: d_u, metres.
        sensing_radius: SB: beyond it a site's emptiness cannot be judged.
        bond_tolerance: two robots within d_u (1 +- this) are a bond of the lattice fit.
        fit_scale: Gaussian length of the fit's weights: nearer robots count more.
        border_weight: weight of a border in the orientation fit, relative to all bonds seen.
        border_align: a border within this angle (radians) of a lattice direction sets the rows.
        front_snap: a robot in the first row of a border nearer than this takes the border's
            direction exactly and the border line as a row.
        site_clearance: a site nearer than this to a border is no site (it is the border's).
        occupied_radius: a robot within this of a site occupies it.
        move_gain: a robot moves to another site when that one has this many more neighbours.
        reach: sites within this distance of the robot are candidates for a voluntary move.
        claim_probability: chance per step to start a surface-tension move, once worth it.
        migrate_probability: chance per step to step into an enclosed vacancy on the border side.
        migrate_cluster: largest enclosed hole, in sites, whose sites are stepped into.
        unseen_unknown: in vacancy migration's test of whether a hole is enclosed, a site out
            of view next to one of the hole's far sites counts as neither held nor open, and
            the hole must instead be closed round by the held sites seen (no gap over
            ``_ENCLOSING_GAP``), and only a robot whose own site is held all round but for
            the hole's site next to it infers such a hole. The far rim of a hole of two to
            four sites lies beyond what a robot can judge, and counting it open made such a
            hole deep inside look like a notch of the free surface, for good
            (``docs/algorithm_default_law.md``, "Holes whose far rim is out of view"; on by
            default since 2026-12-22: "Inferred holes for robots held all round").
        surface_drift: a robot in at most two triangles (score <= 2) with nothing better in
            reach slides to an adjacent site of no lower score on the side where more robots
            are seen, with ``claim_probability`` per step; never back onto the site it last
            drifted away from.
        claim_steps: a committed move not completed in this many steps is given up.
        reached: a committed site nearer than this is reached.
        rest_sigmas: a resting robot starts moving when its target is further than this many
            sigmas of the target's uncertainty (or ``rest_floor``, the larger).
        rest_floor: smallest start threshold.
        rest_cap: largest start threshold.
        stop_sigmas: a moving robot stops when its target is nearer than this many sigmas (or
            ``stop_floor``, the larger).
        stop_floor: smallest stop threshold.
        stop_cap: largest stop threshold.
        growth: grow one crystal from the borders (rule 0 of ``docs/algorithm.md``): a robot
            follows the lattice rules only once anchored (a border in its first-row range, or
            two still neighbours forming a triangle with it); until then it is fluid: it keeps
            together with its neighbours, drifts so that it is never taken for still, and
            heads for the best free triangle of still robots in view.
        still_motion: a neighbour whose filter puts its own motion below this (d_u per step)
            counts as still.
        fluid_jitter: length of a fluid robot's random drift target, d_u.
        nucleation_steps: a fluid robot that has seen neither a border nor two still robots
            for this many steps anchors where it is (a swarm with no border in sight must start
            somewhere).
        wall_points: a border site next to the robot's site gives the paper's virtual point
            p_v, one corner of a triangle round it; False: a border only bounds the sites, and
            every triangle is of robots alone (``docs/algorithm_default_law.md``, "A grain
            that holds its direction").
        bend_turn: a border whose direction the robot has seen turn faster than this, in
            radians per d_u of its own motion along it, is a bend: it bounds the sites but
            does not steer the rows (no snap, no alignment, no virtual points, its weight in
            the fit times ``bend_weight``). 0: no border is a bend.
        bend_weight: a bend's weight in the orientation fit, relative to a straight border's.
        border_springs: an anchored robot (any robot, with ``growth`` off) nearer than this to a
            border takes no lattice site: it goes to the local minimum of
            :func:`spring_target` (bonds to its neighbours and the wall row's spring), so that
            the wall row may leave the grain's sites where a border curves
            (``docs/algorithm_default_law.md``, "Springs by the border"). 0: off.
        bond_routes: a robot on a committed move (a site it moves to, or pressed out of the
            crowd) whose straight way passes within ``route_clearance`` of a neighbour heads
            for the middle of a bond instead (:func:`bond_waypoint`): the way through a full
            lattice that keeps clear of the controller's safety distance.
        route_clearance: how far a way keeps from the neighbours, d_u; above the robot's
            ``safety_distance`` (0.4 d_u), within which the controller blocks motion.
        crowd_distance: an anchored robot (any robot, with ``growth`` off) with a neighbour
            nearer than this (d_u) leaves its site with ``migrate_probability`` per step, for
            the best free site in view (or pressed out of the crowd if there is none): two
            robots that each fit the lattice round themselves may both find their own site
            theirs, and neither rule sees the squeeze (``docs/algorithm_default_law.md``,
            "Bond routes and crowded sites"). 0: off.
    """

    spacing: float = 1.0
    sensing_radius: float = 2.5
    bond_tolerance: float = 0.25
    fit_scale: float = 2.5
    border_weight: float = 1.0
    border_align: float = math.radians(15.0)
    front_snap: float = 1.3
    site_clearance: float = 0.5
    occupied_radius: float = 0.45
    move_gain: int = 2
    reach: float = 2.1
    claim_probability: float = 0.25
    migrate_probability: float = 0.05
    migrate_cluster: int = 4
    unseen_unknown: bool = True
    surface_drift: bool = True
    claim_steps: int = 200
    reached: float = 0.15
    rest_sigmas: float = 4.0
    rest_floor: float = 0.004
    rest_cap: float = 0.025
    stop_sigmas: float = 1.0
    stop_floor: float = 0.002
    stop_cap: float = 0.008
    growth: bool = True
    still_motion: float = 0.005
    fluid_jitter: float = 0.2
    nucleation_steps: int = 300
    wall_points: bool = True
    bend_turn: float = 0.0
    bend_weight: float = 0.1
    border_springs: float = 0.0
    bond_routes: bool = False
    route_clearance: float = 0.45
    crowd_distance: float = 0.0

    def __post_init__(self) -> None:
        if self.spacing <= 0:
            raise ValueError(f"spacing must be > 0, got {self.spacing}")
        if self.sensing_radius <= 1.0:
            raise ValueError(f"sensing_radius must exceed 1 d_u, got {self.sensing_radius}")
        if not 0 < self.bond_tolerance < 0.5:
            raise ValueError(f"bond_tolerance must be in (0, 0.5), got {self.bond_tolerance}")
        if self.migrate_cluster < 1:
            raise ValueError(f"migrate_cluster must be >= 1, got {self.migrate_cluster}")
        if self.move_gain < 1:
            raise ValueError(f"move_gain must be >= 1, got {self.move_gain}")
        for name in ("claim_probability", "migrate_probability"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not 0 < self.stop_floor <= self.rest_floor:
            raise ValueError("need 0 < stop_floor <= rest_floor")
        if not 0 < self.stop_sigmas <= self.rest_sigmas:
            raise ValueError("need 0 < stop_sigmas <= rest_sigmas")
        for name in ("bend_turn", "bend_weight", "border_springs", "crowd_distance"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 0 < self.route_clearance < 0.5:
            # A bond of d_u is crossed half a spacing from both ends: no more clearance exists.
            raise ValueError(f"route_clearance must be in (0, 0.5), got {self.route_clearance}")


@dataclass(frozen=True)
class BorderLine:
    """A border in view as a line, body frame.

    Attributes:
        foot: nearest border point, metres.
        tangent: border direction there, radians (free space on its left).
        distance: robot to foot, metres.
        front: True when no neighbour stands nearer to the foot than the robot: the robot is
            in the first row along this border.
        bend: True when the robot has seen this border turn (``LatticeParams.bend_turn``).
    """

    foot: np.ndarray
    tangent: float
    distance: float
    front: bool
    bend: bool = False

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (metres) of points (m, 2) from the border line, + in free space."""
        return (np.asarray(points).reshape(-1, 2) - self.foot) @ inward_normal(self.tangent)

    def project(self, points: np.ndarray) -> np.ndarray:
        """Points (m, 2) projected on the border line: the paper's virtual points p_v."""
        points = np.asarray(points).reshape(-1, 2)
        return points - np.outer(self.height(points), inward_normal(self.tangent))


def border_lines(perception: Perception, params: LatticeParams) -> list[BorderLine]:
    """Every border in view, each marked whether the robot is in its first row."""
    points = perception.neighbours.positions
    border = perception.border
    lines = []
    # abs(NaN) > x is False: a border not yet seen to turn is taken as straight. With bends
    # off (the default) nothing is computed: no border is one.
    bends = ((np.abs(border.turn_rates()) * params.spacing > params.bend_turn).tolist()
             if params.bend_turn > 0 else [False] * len(border))
    for foot, tangent, distance, bend in zip(border.feet, border.tangents, border.distances,
                                             bends):
        front = True
        if points.shape[0]:
            to_foot = np.hypot(points[:, 0] - foot[0], points[:, 1] - foot[1])
            front = not np.any(to_foot < distance - 0.1 * params.spacing)
        lines.append(BorderLine(np.asarray(foot, dtype=float), float(tangent), float(distance),
                                front, bend))
    return lines


@dataclass(frozen=True)
class LatticeFit:
    """A triangular lattice in the body frame: site n (integer pair) is at basis @ (n + offset).

    Attributes:
        basis: (2, 2) columns a1, a2, metres.
        inverse: inverse of ``basis``.
        offset: fractional offset of the sites, each in [-0.5, 0.5).
        order: 6-fold bond order in [0, 1]: 1 when every bond seen lies along the lattice.
        aligned: the border whose direction the rows follow, if any.
    """

    basis: np.ndarray
    inverse: np.ndarray
    offset: np.ndarray
    order: float
    aligned: BorderLine | None

    def sites(self, indices: np.ndarray) -> np.ndarray:
        """(m, 2) positions, metres, of the sites with integer indices (m, 2)."""
        return (np.asarray(indices, dtype=float).reshape(-1, 2) + self.offset) @ self.basis.T

    def nearest_index(self, points: np.ndarray) -> np.ndarray:
        """(m, 2) integer index of the site nearest to each point (m, 2), metres."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        base = np.floor(points @ self.inverse.T - self.offset).astype(int)
        # The nearest site is a corner of the lattice rhombus the point falls in.
        corners = base[:, None, :] + _RHOMBUS
        positions = (corners + self.offset) @ self.basis.T
        gaps = positions - points[:, None, :]
        best = np.argmin(gaps[..., 0] ** 2 + gaps[..., 1] ** 2, axis=1)
        return corners[np.arange(points.shape[0]), best]


def _circular_mean(values: np.ndarray, weights: np.ndarray, extra: complex = 0.0) -> float:
    """Weighted mean of fractional values on the unit circle, in [-0.5, 0.5).

    ``extra`` is a further phasor (weight times exp(2 pi i value)) to include.
    """
    total = np.sum(weights * np.exp(2j * np.pi * values)) + extra
    return float(np.angle(total) / (2.0 * np.pi)) if abs(total) > 1e-12 else 0.0


def _circular_means(values: np.ndarray, weights: np.ndarray) -> list[float]:
    """:func:`_circular_mean` of each column of ``values`` (m, 2), in one numpy pass.

    Each column becomes a contiguous row, so the sum over it is the same pairwise sum, in the
    same order, as the 1-D sum of one column alone: bit for bit the two separate means.
    """
    totals = np.add.reduce(weights * np.exp(2j * np.pi * np.ascontiguousarray(values.T)), axis=1)
    return [float(np.arctan2(total.imag, total.real) / (2.0 * np.pi)) if abs(total) > 1e-12
            else 0.0 for total in totals.tolist()]


def _inverse_2x2(matrix: np.ndarray) -> np.ndarray:
    """np.linalg.inv of a (2, 2) matrix, in the operations LAPACK's dgesv does for it.

    LU with partial pivoting (rows swapped when the second pivot candidate is strictly
    larger), the pivots applied as reciprocals, then forward and back substitution on the
    identity's columns: bit for bit what numpy's inv returns here (``tests/test_hot_paths``
    checks it on lattice bases and on random matrices), at a tenth of the cost of its
    Python wrapper. The matrix must not be singular (a lattice basis never is).
    """
    a, b, c, d = matrix.ravel().tolist()
    swapped = abs(c) > abs(a)
    if swapped:
        a, b, c, d = c, d, a, b
    pivot = 1.0 / a
    lower = c * pivot
    last = 1.0 / (d - lower * b)
    columns = []
    for e0, e1 in ((0.0, 1.0), (1.0, 0.0)) if swapped else ((1.0, 0.0), (0.0, 1.0)):
        x1 = (e1 - lower * e0) * last
        columns.append(((e0 - b * x1) * pivot, x1))
    return np.array([[columns[0][0], columns[1][0]], [columns[0][1], columns[1][1]]])


def _wrap_sixth(angle: float) -> float:
    """Angle (radians) wrapped to [-pi/6, pi/6): equal modulo the lattice's 60 degrees."""
    return (angle + math.pi / 6.0) % (math.pi / 3.0) - math.pi / 6.0


def fit_lattice(points: np.ndarray, borders: list[BorderLine], params: LatticeParams
                ) -> LatticeFit | None:
    """Fit a lattice of spacing d_u to the robot (origin), its neighbours and its borders.

    Args:
        points: (m, 2) neighbour positions, body frame, metres.
        borders: the borders in view.
        params: the law's settings.

    Returns:
        The fit, or None when there is nothing to fit: no bond and no border.
    """
    du = params.spacing
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    count = points.shape[0] + 1
    everyone = np.zeros((count, 2))
    everyone[1:] = points
    # np.add.reduce is what np.sum calls, without its Python wrapper.
    weights = np.exp(-np.add.reduce(everyone ** 2, axis=1) / (2.0 * (params.fit_scale * du) ** 2))
    # Only the pairs i < j, in np.nonzero's order of the upper triangle (the sums below add
    # in this order), rather than every pair of the square and np.triu.
    first, second = _upper_pairs(count)
    gaps = everyone[second] - everyone[first]
    lengths = np.hypot(gaps[:, 0], gaps[:, 1])
    bonded = np.abs(lengths - du) < params.bond_tolerance * du
    # The robot's own bonds only when its neighbours have none among themselves: a robot off
    # its site would otherwise tilt the lattice it is trying to join. The robot's own pairs
    # are the first count - 1.
    if bonded[count - 1:].any():
        bonded[:count - 1] = False
    first, second = first[bonded], second[bonded]
    if first.size == 0 and not borders:
        return None
    angles = np.arctan2(gaps[bonded, 1], gaps[bonded, 0])
    pair_weights = weights[first] * weights[second]
    bond_total = float(pair_weights.sum())
    z = complex(np.add.reduce(pair_weights * np.exp(6j * angles)))
    # Every border in view pulls the lattice's directions toward its own, the nearer the more:
    # that is what aligns the rows above the first with the wall. Its weight is relative to
    # all the bonds seen, so that it dominates near the border.
    total = bond_total
    for border in borders:
        weight = params.border_weight * math.exp(-(border.distance / (2.0 * du)) ** 2)
        if border.bend:
            weight *= params.bend_weight
        z += weight * max(1.0, bond_total) * np.exp(6j * border.tangent)
        total += weight * max(1.0, bond_total)
    theta = float(np.arctan2(z.imag, z.real) / 6.0)  # np.angle(z), without its wrapper
    order = abs(z) / total if total > 0 else 0.0
    # Rows along the nearest border when it is (nearly) a lattice direction; exactly along it
    # for a robot of its first row, which the border alone places.
    aligned = None
    border = min(borders, key=lambda b: b.distance) if borders else None
    if border is not None and not border.bend:
        miss = _wrap_sixth(border.tangent - theta)
        if border.front and border.distance < params.front_snap * du:
            theta, aligned = border.tangent, border
        elif abs(miss) < params.border_align:
            # The same lattice (directions repeat every 60 degrees), a1 relabelled along it.
            theta, aligned = border.tangent - miss, border
    a1 = du * np.array([math.cos(theta), math.sin(theta)])
    basis = np.empty((2, 2))
    basis[:, 0] = a1
    basis[:, 1] = _ROTATE_60 @ a1
    inverse = _inverse_2x2(basis)
    # The offset comes from the neighbours only: were the robot to count itself (with the
    # largest weight), it would always find itself on a site, and two robots crowding one
    # site would each believe the site theirs.
    fractional = everyone[1:] @ inverse.T
    others = weights[1:]
    offset = np.array(_circular_means(fractional, others)) if others.size else np.zeros(2)
    if aligned is not None:
        # The border line is a row: its points share the second fractional coordinate. For a
        # robot of the first row the border alone sets it (its neighbours may be a whole row
        # off the wall); further up it is one vote among the neighbours'.
        wall = float((aligned.foot @ inverse.T)[1])
        if aligned.front and aligned.distance < params.front_snap * du:
            offset[1] = wall - math.floor(wall + 0.5)
        else:
            weight = params.border_weight * math.exp(-(aligned.distance / (2.0 * du)) ** 2)
            offset[1] = _circular_mean(fractional[:, 1], others, weight * max(1.0, others.sum())
                                       * np.exp(2j * np.pi * wall))
    return LatticeFit(basis, inverse, offset, float(order), aligned)


@dataclass(frozen=True)
class Survey:
    """The sites around the robot's own, in :data:`GRID_OFFSETS` order (row 0: its own site).

    Attributes:
        own: integer index of the robot's own (nearest) site.
        positions: (K, 2) site positions, body frame, metres.
        occupant: (K,) row in the neighbour array of the robot on each site, -1 if none.
        slack: (K,) that robot's distance to the site, metres (inf if none).
        border: (K,) index of the border a site belongs to (nearer than the clearance), -1 if
            none.
        distances: (K,) robot to each site, metres.
        visible: (K,) sites near enough for their emptiness to be judged.
        score: (K,) occupied or border neighbours of each site (the robot itself not counted).
    """

    own: np.ndarray
    positions: np.ndarray
    occupant: np.ndarray
    slack: np.ndarray
    border: np.ndarray
    distances: np.ndarray
    visible: np.ndarray
    score: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return self.border < 0

    @property
    def occupied(self) -> np.ndarray:
        return self.occupant >= 0

    def available(self) -> np.ndarray:
        """(K,) sites the robot may take: valid and empty, or held by a robot further than it."""
        return self.valid & (self.slack > self.distances)


def survey(fit: LatticeFit, points: np.ndarray, borders: list[BorderLine],
           params: LatticeParams) -> Survey:
    """Map the sites around the robot: occupants, borders, visibility and scores."""
    du = params.spacing
    # The own site (the robot is the origin) and the neighbours' in one call: the index of each
    # point's site is its own, whatever else is in the call.
    indices = fit.nearest_index(np.vstack((np.zeros((1, 2)), points)))
    own = indices[0]
    positions = fit.sites(own + GRID_OFFSETS)
    count = len(GRID_OFFSETS)
    # Built as lists (the loop below writes them element by element), then made arrays.
    occupants, slacks = [-1] * count, [math.inf] * count
    if points.shape[0]:
        relative = indices[1:] - own + _GRID_RADIUS + 1
        inside = ((relative >= 0) & (relative < _GRID_LOOKUP.shape[0])).all(axis=1)
        rows = np.full(points.shape[0], -1, dtype=int)
        rows[inside] = _GRID_LOOKUP[relative[inside, 0], relative[inside, 1]]
        gaps = np.full(points.shape[0], np.inf)
        known = rows >= 0
        gaps[known] = np.hypot(*(points[known] - positions[rows[known]]).T)
        # Nearest first, so that the last write on a site is its nearest robot. On lists:
        # numpy's per-element indexing was most of this loop's time.
        limit = params.occupied_radius * du
        gap_list, row_list = gaps.tolist(), rows.tolist()
        for j in np.argsort(-gaps).tolist():
            if gap_list[j] < limit:
                occupants[row_list[j]], slacks[row_list[j]] = j, gap_list[j]
    occupant, slack = np.array(occupants), np.array(slacks)
    border = np.full(count, -1, dtype=int)
    for b, line in enumerate(borders):
        border[(border < 0) & (line.height(positions) < params.site_clearance * du)] = b
    distances = np.hypot(positions[:, 0], positions[:, 1])
    visible = distances < (params.sensing_radius - params.occupied_radius) * du
    held = np.zeros(count + 1, dtype=bool)  # index -1 (the last): outside the grid
    np.logical_or(occupant >= 0, border >= 0, out=held[:-1])
    score = held[GRID_NEIGHBOURS].sum(axis=1)
    return Survey(own, positions, occupant, slack, border, distances, visible, score)


@dataclass(frozen=True)
class Triangles:
    """The paper's triangles around one site.

    Attributes:
        target: mean apex, body frame, metres (the site itself when there is no triangle).
        pairs: the (s1, s2) pair of each triangle, body frame, metres.
        members: rows in the neighbour array of the robots in any triangle.
    """

    target: np.ndarray
    pairs: list[tuple[np.ndarray, np.ndarray]]
    members: list[int]

    @property
    def first_pair(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The (s1, s2) the robot reports: its first triangle's pair, (None, None) if none."""
        return self.pairs[0] if self.pairs else (None, None)


def triangle_target(site: int, sites: Survey, points: np.ndarray, borders: list[BorderLine],
                    params: LatticeParams) -> Triangles:
    """Mean apex of the paper's triangles around grid row ``site``.

    The ring is the site's six lattice neighbours: an occupied one contributes its robot, a
    border one the paper's virtual point p_v (the site projected on the border; for a wall row
    robot that is the midpoint of it and its row neighbour, projected on the border, as in the
    paper). Every two consecutive ring members give the point at d_u from both on the site's
    side (phi_interaction), and the target is their mean.
    """
    centre = sites.positions[site]
    centre_x, centre_y = centre.tolist()
    ring: list[np.ndarray | None] = []
    ring_xy: list[tuple[float, float]] = []  # the same points as floats, for apex_xy
    robots: list[int] = []
    occupant, border = sites.occupant, sites.border
    for k in GRID_NEIGHBOURS[site].tolist():
        member, robot = None, -1
        if k >= 0:
            robot = int(occupant[k])
            if robot >= 0:
                member = points[robot]
            elif border[k] >= 0 and params.wall_points and not borders[border[k]].bend:
                member = borders[border[k]].project(sites.positions[k])[0]
        ring.append(member)
        ring_xy.append(None if member is None else tuple(member.tolist()))
        robots.append(robot)
    apexes, pairs, members = [], [], set()
    for k in range(6):
        a, b = ring[k], ring[(k + 1) % 6]
        if a is None or b is None:
            continue
        point = apex_xy(*ring_xy[k], *ring_xy[(k + 1) % 6], centre_x, centre_y,
                        params.spacing)
        if point is not None:
            apexes.append(point)
            pairs.append((a, b))
            members.update(r for r in (robots[k], robots[(k + 1) % 6]) if r >= 0)
    if not apexes:
        return Triangles(centre, pairs, sorted(members))
    # np.mean(apexes, axis=0) as floats: the same sum, first to last, over the same count.
    sum_x, sum_y = apexes[0]
    for x, y in apexes[1:]:
        sum_x += x
        sum_y += y
    return Triangles(np.array([sum_x / len(apexes), sum_y / len(apexes)]), pairs,
                     sorted(members))


# Springs by the border (LatticeParams.border_springs): the energy of
# scripts/study/curved_relax.py, whose minima meet the curved targets, with its push from the
# wall twice as stiff. Morse bonds of this
# stiffness (1/d_u) to every neighbour within the reach (d_u); the wall row's spring to
# sqrt(3)/2 d_u for a robot within WALL_ROW of a border (curvature 2 / d_u^2, a bond's 18: the
# bonds decide, the wall only holds the row off it); and a stiff push from within PUSH of it.
_SPRING_STIFFNESS = 3.0
_SPRING_REACH = 1.6
_SPRING_WALL_ROW = 1.3
_SPRING_PUSH = 0.5


def spring_target(points: np.ndarray, borders: list[BorderLine], spacing: float,
                  iterations: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Where the robot's springs are at rest, body frame, metres, and which neighbours bond.

    The energy of a robot at p (neighbours and borders held where they are): the Morse bond
    (1 - exp(-a (|p - q| / d_u - 1)))^2 to every neighbour q within ``_SPRING_REACH`` d_u,
    (h - sqrt(3)/2 d_u)^2 / d_u^2 for every border line in view that p stands less than
    ``_SPRING_WALL_ROW`` d_u above (h its height over the line), and 10 (h - 0.5 d_u)^2 / d_u^2
    below ``_SPRING_PUSH``. Minimised from the robot's own position by damped Newton steps
    (the bonds' curvature clipped at 0, steps at most 0.2 d_u).

    Args:
        points: (m, 2) neighbour positions, body frame, metres.
        borders: the borders in view.
        spacing: d_u, metres.

    Returns:
        The minimum (2,), metres, and the rows of ``points`` within the bonds' reach, nearest
        first.
    """
    du = spacing
    a = _SPRING_STIFFNESS
    row = 0.5 * math.sqrt(3.0) * du
    reach = _SPRING_REACH * du
    distances = np.hypot(points[:, 0], points[:, 1])
    bonded = np.flatnonzero(distances < reach)
    others = points[bonded].tolist()
    walls = [(*inward_normal(line.tangent).tolist(), line.distance) for line in borders]
    x = y = 0.0
    for _ in range(iterations):
        gx = gy = hxx = hxy = hyy = 0.0
        for qx, qy in others:
            rx, ry = x - qx, y - qy
            length = math.hypot(rx, ry)
            if length < 1e-9 or length > reach:
                continue
            ux, uy = rx / length, ry / length
            e = math.exp(-a * (length / du - 1.0))
            slope = 2.0 * a * e * (1.0 - e) / du
            curvature = max(2.0 * a * a * e * (2.0 * e - 1.0) / du ** 2, 0.0)
            gx += slope * ux
            gy += slope * uy
            bend = slope / length
            hxx += curvature * ux * ux + bend * (1.0 - ux * ux)
            hyy += curvature * uy * uy + bend * (1.0 - uy * uy)
            hxy += (curvature - bend) * ux * uy
        for nx, ny, distance in walls:
            height = distance + x * nx + y * ny
            for below, rest, stiffness in ((_SPRING_WALL_ROW * du, row, 2.0),
                                           (_SPRING_PUSH * du, _SPRING_PUSH * du, 20.0)):
                if height < below:
                    k = stiffness / du ** 2
                    gx += k * (height - rest) * nx
                    gy += k * (height - rest) * ny
                    hxx += k * nx * nx
                    hyy += k * ny * ny
                    hxy += k * nx * ny
        damp = 2.0 / du ** 2
        hxx += damp
        hyy += damp
        det = hxx * hyy - hxy * hxy
        sx = -(hyy * gx - hxy * gy) / det
        sy = -(hxx * gy - hxy * gx) / det
        step = math.hypot(sx, sy)
        if step > 0.2 * du:
            sx, sy = sx * 0.2 * du / step, sy * 0.2 * du / step
        x += sx
        y += sy
        if step < 1e-4 * du:
            break
    return np.array([x, y]), bonded[np.argsort(distances[bonded], kind="stable")]


def bond_waypoint(target: np.ndarray, points: np.ndarray, spacing: float,
                  clearance: float) -> np.ndarray:
    """Where to head for ``target`` through the neighbours ``points`` (body frame, metres).

    The target itself when no neighbour lies within ``clearance`` (metres) of the straight
    way to it (neighbours within half a spacing of the target are where the robot is going,
    not in its way). Else the middle of a bond ahead (two neighbours more than twice
    ``clearance`` and less than 1.4 spacings apart) whose own way keeps ``clearance`` from
    every other neighbour and, but for a small margin, from the bond's two ends, choosing the
    shortest way to the target: a full triangular lattice is crossed through the middle of its
    bonds, half a spacing from both ends. No way toward a neighbour already within
    ``clearance`` of the robot is taken; the target again if no bond offers a way.
    """
    length = math.hypot(target[0], target[1])
    if points.shape[0] < 2 or length < 1e-9:
        return target
    near = points[np.hypot(points[:, 0], points[:, 1]) < length + spacing]
    if not _blocked(target, near, clearance, spacing) or near.shape[0] < 2:
        return target
    first, second = _upper_pairs(near.shape[0])
    bond = np.hypot(*(near[second] - near[first]).T)
    middles = 0.5 * (near[first] + near[second])
    usable = ((bond > 2.0 * clearance) & (bond < 1.4 * spacing)
              & (middles @ target > 0.1 * spacing * length))
    best, best_length = target, math.inf
    for k in np.flatnonzero(usable).tolist():
        # Everyone keeps the clearance but the bond's two ends, which keep half the bond at
        # its middle: a small margin under that.
        keep = np.full(near.shape[0], clearance)
        keep[[first[k], second[k]]] = min(clearance, 0.5 * bond[k]) - 0.02 * spacing
        if _blocked(middles[k], near, keep):
            continue
        way = math.hypot(middles[k, 0], middles[k, 1]) + math.hypot(*(target - middles[k]))
        if way < best_length:
            best, best_length = middles[k], way
    return best


def _blocked(goal: np.ndarray, points: np.ndarray, clearance: float | np.ndarray,
             spacing: float | None = None) -> bool:
    """Whether a point of ``points`` ahead lies within ``clearance`` (metres, one for all or
    one per point) of the segment from the robot (the origin) to ``goal``; with ``spacing``,
    points within half a spacing of the goal do not count (they are the goal's neighbours)."""
    if points.shape[0] == 0:
        return False
    length = math.hypot(goal[0], goal[1])
    along = points @ goal / length
    foot = np.outer(np.clip(along, 0.0, length) / length, goal)
    blocking = (np.hypot(*(points - foot).T) < clearance) & (along > 0.0)
    if spacing is not None:
        blocking &= np.hypot(*(points - goal).T) > 0.5 * spacing
    return bool(blocking.any())


class LatticeLaw:
    """The default law.

    Memory: the site it has committed to move to (body frame, carried through its own motion)
    and for how long, the site it last drifted away from (carried too), whether it is resting
    (the hysteresis of :meth:`_settle`), and whether it is anchored (rule 0).

    Attributes:
        anchored_by: which of rule 0's anchors anchored the robot, for good: "border",
            "triangle" (two still neighbours) or "nucleation" (``nucleation_steps`` alone);
            None while fluid (``scripts/study/anchoring.py`` counts them).
    """

    name = "lattice"

    def __init__(self, params: LatticeParams, rng: np.random.Generator | None = None) -> None:
        self.params = params
        self.rng = rng if rng is not None else np.random.default_rng()
        self._claim: np.ndarray | None = None  # body-frame position of a committed site
        self._claim_age = 0
        # Body-frame position of the site the robot last drifted away from (surface drift):
        # it does not drift back there, or a robot atop a mound would swing from one side of
        # it to the other, each side seeing more robots beyond the other.
        self._drifted_from: np.ndarray | None = None
        self._resting = False
        self.anchored_by: str | None = None
        self._lonely = 0  # steps fluid with neither a border nor two still robots in view
        # Direction of a fluid robot's drift, radians, body frame (turned with the robot, so
        # that it stays one direction in the world).
        self._drift = 0.0

    def carry(self, transform: tuple[np.ndarray, np.ndarray]) -> None:
        """Move the committed site and the site last drifted from into the new body frame
        (F @ p + offset), and turn a fluid robot's drift direction with the robot."""
        F, offset = transform
        if self._claim is not None:
            self._claim = F @ self._claim + offset
        if self._drifted_from is not None:
            self._drifted_from = F @ self._drifted_from + offset
        if self.params.growth and not self.anchored:  # fluid: keep the drift's direction
            self._drift += math.atan2(F[1, 0], F[0, 0])

    def decide(self, perception: Perception) -> Decision:
        params = self.params
        points = perception.neighbours.positions
        borders = border_lines(perception, params)
        motion = perception.neighbours.motion
        # Without an estimate of the neighbours' motion (raw readings) nobody can be seen to
        # be still, and a robot would stay fluid for ever: the law is then the plain one.
        if params.growth and not self.anchored and motion is not None:
            still = motion < params.still_motion * params.spacing
            self.anchored_by = self._anchor(points, still, borders)
            if not self.anchored:
                return self._flow(points, still, borders)
        if params.border_springs > 0 and borders:
            nearest = min(borders, key=lambda b: b.distance)
            if nearest.distance < params.border_springs * params.spacing:
                return self._spring(points, borders, perception.neighbours.sigmas)
        fit = fit_lattice(points, borders, params)
        if fit is None:
            self._resting = False
            return self._approach(points, borders)
        sites = survey(fit, points, borders, params)
        crowded = params.crowd_distance > 0 and points.shape[0] > 0 and bool(
            np.min(np.hypot(points[:, 0], points[:, 1])) < params.crowd_distance * params.spacing)
        site, mode = self._choose(sites, borders, crowded)
        if mode == "squeezed":
            return self._squeeze(points, borders)
        triangles = triangle_target(site, sites, points, borders, params)
        s1, s2 = triangles.first_pair
        if mode != "triangles":
            self._resting = False
            return Decision(self._route(triangles.target, points), s1, s2, mode, hold=True)
        return self._settle(triangles.target, s1, s2, triangles.members, len(triangles.pairs),
                            perception.neighbours.sigmas)

    @property
    def anchored(self) -> bool:
        """Whether rule 0 has anchored the robot (then for good)."""
        return self.anchored_by is not None

    def _anchor(self, points: np.ndarray, still_mask: np.ndarray,
                borders: list[BorderLine]) -> str | None:
        """The anchor this step offers, if any: "border" (one in first-row range),
        "nucleation" (``nucleation_steps`` with neither a border nor two still robots in view)
        or "triangle" (two still neighbours within 1.2 d_u of the robot and of each other: a
        triangle of the lattice already grown)."""
        du = self.params.spacing
        if any(line.distance < self.params.front_snap * du for line in borders):
            return "border"
        # One still robot is no lattice to join yet (a nucleus of one cannot be grown on).
        self._lonely = 0 if borders or np.count_nonzero(still_mask) >= 2 else self._lonely + 1
        if self._lonely >= self.params.nucleation_steps:
            return "nucleation"
        still = points[still_mask & (np.hypot(points[:, 0], points[:, 1]) < 1.2 * du)]
        if still.shape[0] >= 2 and np.any(np.triu(cdist(still, still) < 1.2 * du, 1)):
            return "triangle"
        return None

    def _flow(self, points: np.ndarray, still_mask: np.ndarray,
              borders: list[BorderLine]) -> Decision:
        """A fluid robot: to the best free apex of two still robots in view if there is one,
        else with its neighbours (the mean of the points at d_u from each within 1.3 d_u),
        plus a slowly turning random drift."""
        params = self.params
        du = params.spacing
        join = self._join(points, still_mask, borders)
        if join is not None:
            apex, s1, s2 = join
            return Decision(apex, s1, s2, "join", hold=True)
        if self.rng.random() < 0.1:
            self._drift = float(self.rng.uniform(-math.pi, math.pi))
        drift = params.fluid_jitter * du * np.array([math.cos(self._drift),
                                                      math.sin(self._drift)])
        if points.shape[0] == 0:
            return Decision(drift, None, None, "fluid")
        distances = np.hypot(points[:, 0], points[:, 1])
        near = distances < 1.3 * du
        if not near.any():
            # The same point as _approach's, in other arithmetic: the results of
            # docs/results.md were run with this one, and at 100 robots a change of 1e-13 in
            # a target sends a run elsewhere (0.87, 0.96, 0.92 within 5% on flat seeds 1-3).
            nearest = int(np.argmin(distances))
            toward = points[nearest] * (1.0 - du / distances[nearest])
            return Decision(toward + drift, points[nearest], None, "fluid")
        rest = points[near] * (1.0 - du / np.maximum(distances[near], 1e-6))[:, None]
        return Decision(rest.mean(axis=0) + drift, None, None, "fluid")

    def _join(self, points: np.ndarray, still_mask: np.ndarray, borders: list[BorderLine]
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The free apex (at d_u from two still robots 0.8-1.2 d_u apart) with the most still
        robots round it, the nearest among equals, and the two robots whose triangle it
        completes (the robot's s1 and s2); None if there is none in view."""
        params = self.params
        du = params.spacing
        still = points[still_mask]
        if still.shape[0] < 2:
            return None
        i, j = np.triu_indices(still.shape[0], 1)
        length = np.hypot(*(still[j] - still[i]).T)
        pair = (length > 0.8 * du) & (length < 1.2 * du)
        if not pair.any():
            return None
        i, j = i[pair], j[pair]
        candidates = apexes(still[i], still[j], du)
        firsts, seconds = np.concatenate((i, i)), np.concatenate((j, j))
        # Free (no robot, still or not, within 0.5 d_u; every still robot is one of points),
        # clear of the border, and well inside SB.
        clear = cdist(candidates, points).min(axis=1) > 0.5 * du
        for line in borders:
            clear &= line.height(candidates) > params.site_clearance * du
        reach = np.hypot(candidates[:, 0], candidates[:, 1])
        clear &= reach < (params.sensing_radius - 0.5) * du
        if not clear.any():
            return None
        candidates, reach = candidates[clear], reach[clear]
        firsts, seconds = firsts[clear], seconds[clear]
        score = np.sum(cdist(candidates, still) < 1.15 * du, axis=1)
        best = np.lexsort((reach, -score))[0]
        return candidates[best], still[firsts[best]], still[seconds[best]]

    def _spring(self, points: np.ndarray, borders: list[BorderLine],
                sigmas: np.ndarray) -> Decision:
        """By a border (``border_springs``): the local minimum of :func:`spring_target`,
        with :meth:`_settle`'s hysteresis; s1 and s2 are the two nearest bonded neighbours."""
        target, bonded = spring_target(points, borders, self.params.spacing)
        s1, s2 = (points[bonded[0]], points[bonded[1]]) if bonded.size >= 2 else (None, None)
        # Each bond pins the minimum along one direction only: it is about as well known as a
        # mean apex of half as many triangles as bonds.
        return self._settle(target, s1, s2, sorted(bonded.tolist()), bonded.size // 2, sigmas,
                            mode="spring")

    def _settle(self, target: np.ndarray, s1: np.ndarray | None, s2: np.ndarray | None,
                members: list[int], triangles: int, sigmas: np.ndarray,
                mode: str = "triangles") -> Decision:
        """Hysteresis around ``target`` (body frame, metres), with thresholds tied to the
        estimate's uncertainty; ``mode`` names the rule while the robot moves.

        The uncertainty of the mean apex is about that of one of its robots (``members``, rows
        of ``sigmas``) divided by the square root of half the number of ``triangles`` (each
        robot is in two); border points count as no better known than the robots. The
        thresholds are capped so that noise never excuses a misplacement the lattice would show.
        """
        params = self.params
        du = params.spacing
        used = sigmas[members] if members else sigmas
        sigma = float(np.sqrt(np.mean(used ** 2))) if used.size else 0.0
        sigma /= math.sqrt(max(1.0, 0.5 * triangles))
        start = min(max(params.rest_floor * du, params.rest_sigmas * sigma), params.rest_cap * du)
        stop = min(max(params.stop_floor * du, params.stop_sigmas * sigma), params.stop_cap * du)
        distance = math.hypot(*target)
        if self._resting and distance > start:
            self._resting = False
        elif not self._resting and distance < stop:
            self._resting = True
        details = {"sigma": sigma, "start": start}
        if self._resting:
            return Decision(None, s1, s2, "rest", details=details)
        return Decision(target, s1, s2, mode, details=details)

    def _route(self, target: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The way to a committed move's target: through a bond's middle with
        ``bond_routes`` (:func:`bond_waypoint`), else straight."""
        params = self.params
        if not params.bond_routes:
            return target
        return bond_waypoint(target, points, params.spacing,
                             params.route_clearance * params.spacing)

    def _choose(self, sites: Survey, borders: list[BorderLine], crowded: bool
                ) -> tuple[int, str]:
        """The grid row of the site to go to, and the rule that chose it; ``crowded``: a
        neighbour is nearer than ``crowd_distance``."""
        params = self.params
        du = params.spacing
        free = sites.available()
        available = free & sites.visible
        distances = sites.distances
        if self._claim is not None:
            self._claim_age += 1
            row = int(np.argmin(np.hypot(*(sites.positions - self._claim).T)))
            if (row == 0 or not available[row] or distances[row] < params.reached * du
                    or self._claim_age > params.claim_steps):
                self._claim = None
            else:
                self._claim = sites.positions[row].copy()
                return row, "move"
        score = sites.score
        # Crowded (crowd_distance): two robots on one site may each find it theirs; leaving
        # at a migration's rate, one usually goes before the other starts to.
        leave = crowded and self.rng.random() < params.migrate_probability
        if not free[0] or leave:
            # Forced: the own site is a nearer robot's (or the border's), or crowded. The best
            # free site in view but the own, the nearest among equals; for an interstitial
            # deep in the lattice that may be one at the edge of view, not yet known to be
            # empty.
            candidates = np.flatnonzero(free & (distances < (params.sensing_radius - 0.1) * du))
            candidates = candidates[candidates != 0]
            if candidates.size:
                best = candidates[np.lexsort((distances[candidates], -score[candidates]))[0]]
                return self._commit(sites, best, "forced")
            return 0, "squeezed"
        # Surface tension: a site in reach with more triangles.
        reach = available & (distances <= params.reach * du)
        reach[0] = False
        gain = np.where(reach, score - score[0], -99)
        best = int(np.argmax(gain - 1e-3 * distances))
        # A robot in no triangle (fewer than two held neighbours, e.g. the end of a chain or
        # of a V) takes any site that gives it one: the lattice alone would call a V of three
        # robots, two sites apart at its ends, finished.
        needed = 1 if score[0] < 2 else params.move_gain
        if gain[best] >= needed and self.rng.random() < params.claim_probability:
            return self._commit(sites, best, "move")
        # Vacancy migration: step into an enclosed vacancy next to the own site when that moves
        # the vacancy away from the border (toward the free surface).
        migrate = self._migration(sites, available, borders)
        if migrate >= 0 and self.rng.random() < params.migrate_probability:
            return self._commit(sites, migrate, "migrate")
        # Surface drift: a robot on an arm or a ledge of the swarm sees only part of the ring of
        # a notch two sites away, so surface tension cannot tell it is worth the move; sliding
        # toward where more robots are brings the notch's whole ring into view.
        if params.surface_drift and score[0] <= _DRIFT_SCORE:
            drift = self._drift_site(sites, available)
            if drift >= 0 and self.rng.random() < params.claim_probability:
                return self._commit(sites, drift, "drift")
        return 0, "triangles"

    def _drift_site(self, sites: Survey, available: np.ndarray) -> int:
        """Grid row of the adjacent free site, scoring no less than the own one, with the
        most robots in view on its side beyond those on the other side (at least one more);
        robots within a quarter spacing of the line between the two sides count for neither;
        never the site it last drifted away from. -1 if there is none."""
        own = sites.positions[0]
        params = self.params
        occupied = sites.positions[sites.occupied] - own
        margin = 0.25 * params.spacing ** 2  # the direction below is d_u long
        best, best_rank = -1, 0
        for row in GRID_NEIGHBOURS[0]:
            if not available[row] or sites.occupied[row] or sites.score[row] < sites.score[0]:
                continue
            if (self._drifted_from is not None and math.hypot(*(
                    sites.positions[row] - self._drifted_from)) < params.occupied_radius
                    * params.spacing):
                continue
            side = occupied @ (sites.positions[row] - own)
            rank = int(np.sum(side > margin) - np.sum(side < -margin))
            if rank > best_rank:
                best, best_rank = int(row), rank
        return best

    def _migration(self, sites: Survey, available: np.ndarray,
                   borders: list[BorderLine]) -> int:
        """Grid row of an adjacent vacancy worth stepping into, or -1.

        An adjacent empty site whose other neighbours are all held but for at most
        ``migrate_cluster - 1`` empty ones (a vacancy, or one of a hole of two or three sites),
        and which, its hole filled, would score no less than the own site; and
        it must lie nearer the nearest border than the own site, or, with no border in view,
        not on the side where more empty sites are seen (the hole's own sites not counted).
        Deep inside, where neither a border nor the free surface is in view, that leaves the
        hole a random walk, which brings it within sight of one or the other.
        """
        empty = sites.valid & ~sites.occupied & sites.visible
        held = np.append(sites.occupied | ~sites.valid, False)
        best, best_rank = -1, -math.inf
        for row in GRID_NEIGHBOURS[0]:
            if row < 0 or not available[row] or sites.occupied[row]:
                continue
            ring = GRID_NEIGHBOURS[row]
            hole = [int(k) for k in ring if k != 0 and not held[k]]
            # The hole's other sites count as to be filled: a robot on the rim of a hole of
            # two or three sites steps in too, though it gives up a triangle for a while, so
            # the whole hole travels, not single vacancies only.
            if (len(hole) > self.params.migrate_cluster - 1
                    or sites.score[row] + len(hole) < sites.score[0]
                    or not self._enclosed(sites, held, [row, *hole])):
                continue
            if borders:
                line = min(borders, key=lambda b: b.distance)
                drop = float(line.height(sites.positions[0])[0]
                             - line.height(sites.positions[row])[0])
                rank = drop / self.params.spacing - 0.25
                if rank <= 0.0:
                    continue
            else:
                others = empty.copy()
                others[[row, *hole]] = False  # every site of an enclosed hole is on the grid
                direction = sites.positions[row] - sites.positions[0]
                side = (sites.positions - sites.positions[0]) @ direction
                rank = float(np.sum(others & (side < 0)) - np.sum(others & (side > 0)))
                if rank < 0.0:
                    continue
            if rank > best_rank:
                best, best_rank = int(row), rank
        return best

    def _enclosed(self, sites: Survey, held: np.ndarray, hole: list[int]) -> bool:
        """Whether the empty grid rows ``hole`` are all in view and held all round (by robots
        or the border): an enclosed hole, not a notch of the free surface. One open site round
        each is forgiven: in a strained patch a robot's fit can put a held site a little off
        its robot.

        With ``unseen_unknown``, a site out of view round a hole site that is not next to the
        own site does not count as open (nobody can see whether it is held; the ring of a site
        next to the own one is always in view, within 2 d_u). A hole with such a site must
        then be closed round by what is seen: the held sites within 2 d_u of its centre, the
        own site among them, leave no gap wider than ``_ENCLOSING_GAP``; and the robot's own
        site must be held all round but for the one hole site it would step into
        (``_INFERRED_RIM_SCORE``). Any other robot leaves such a hole alone, even one that the
        plain test, counting the unseen sites as open, would forgive: judging those by the
        plain test instead was measured and not kept (docs/algorithm_default_law.md, "The
        rim gate's depth")."""
        unseen_unknown = self.params.unseen_unknown
        may_infer = sites.score[0] >= _INFERRED_RIM_SCORE
        inside = set(hole) | {0}
        adjacent = GRID_NEIGHBOURS[0]
        unknown = False
        for k in hole:
            if k < 0 or not sites.visible[k]:
                return False
            skip_unseen = unseen_unknown and k not in adjacent
            opened = 0
            for m in GRID_NEIGHBOURS[k]:
                if m in inside or held[m]:
                    continue
                if skip_unseen and (m < 0 or not sites.visible[m]):
                    if not may_infer:
                        return False
                    unknown = True
                else:
                    opened += 1
            if opened > 1:
                return False
        if not unknown:
            return True
        rim_held = held[:-1].copy()
        rim_held[0] = True  # the robot's own site
        rim = sites.positions[rim_held] - sites.positions[hole].mean(axis=0)
        rim = rim[np.hypot(rim[:, 0], rim[:, 1]) < 2.0 * self.params.spacing]
        if rim.shape[0] < 3:
            return False
        angles = np.sort(np.arctan2(rim[:, 1], rim[:, 0]))
        gaps = np.diff(np.append(angles, angles[0] + 2.0 * math.pi))
        return float(gaps.max()) < _ENCLOSING_GAP

    def _commit(self, sites: Survey, row: int, mode: str) -> tuple[int, str]:
        self._claim = sites.positions[row].copy()
        self._claim_age = 0
        # A drift remembers the site it leaves; a move of any other rule forgets it.
        self._drifted_from = sites.positions[0].copy() if mode == "drift" else None
        return row, mode

    def _squeeze(self, points: np.ndarray, borders: list[BorderLine]) -> Decision:
        """No free site anywhere in view: an extra robot, pressed out of the crowd.

        Pressed against a border, it leaves through the rows straight away from it (toward the
        free surface); elsewhere, away from the mean direction of its neighbours; through a
        bond's middle where a neighbour is in the way, with ``bond_routes``.
        """
        du = self.params.spacing
        near = [line for line in borders if line.distance < 1.5 * du]
        if near:
            away = inward_normal(min(near, key=lambda b: b.distance).tangent)
        else:
            distances = np.maximum(np.hypot(points[:, 0], points[:, 1]), 1e-6)
            away = -np.sum(points / distances[:, None], axis=0)
        length = math.hypot(*away)
        target = du * away / length if length > 1e-6 else np.array([du, 0.0])
        return Decision(self._route(target, points), None, None, "squeezed", hold=True)

    def _approach(self, points: np.ndarray, borders: list[BorderLine]) -> Decision:
        """Nobody at bond distance and no border in view: close in on the nearest robot."""
        du = self.params.spacing
        if points.shape[0] == 0:
            return Decision(None, mode="alone")
        nearest = points[int(np.argmin(np.hypot(points[:, 0], points[:, 1])))]
        distance = math.hypot(*nearest)
        return Decision(nearest - du * nearest / distance, nearest, None, "approach")

