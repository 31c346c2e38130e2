"""The paper's law, as written (``--law paper``): kept faithful, for comparison.

Sec. IV: a robot near the border (the border seen, and no neighbour in A(l_e), or
d_e <= sqrt(3)/2 d_u) conforms to it through the virtual point p_v; otherwise it configures
with s1 (nearest) and s2 (minimising |p_s1 p_s2| + |p_s2 p_i|). Sec. V: a robot whose triangle
is already equilateral looks for a hole by 60-degree sweeps from the reference neighbour nearest
its heading, and forms a triangle across it; the internal energy q_i (eqs. 22-24) decides how
long it keeps at it. Every choice the paper leaves open is listed in ``docs/algorithm.md`` under
"The paper's law, as read", with the equation it concerns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm_robot.core.law import (
    Decision,
    Perception,
    angle_between,
    interaction_target,
    inward_normal,
    is_equilateral,
    triangle_energy,
)
from swarm_robot.core.planar import SQRT3, project_on_line, wrap

SECTOR = math.pi / 3.0


@dataclass(frozen=True)
class PaperParams:
    """Settings of the paper's law.

    Attributes:
        spacing: d_u, metres.
        equilateral_tolerance: T_i counts as E_i when its three sides are within d_u (1 +- this);
            0.01 is the paper's termination criterion "d_u +- 1%".
        unit_range_tolerance: P_u holds the robots within d_u (1 + this).
        sweep_width: half-width of the 60-degree sweep test, radians: a neighbour "exists in the
            area rotated 60 degrees" when it lies within this angle of that direction.
        energy_slack: repair is abandoned when q_i rises this much above its value at the start
            of the repair (the new triangle is not getting closer to E_i).
    """

    spacing: float = 1.0
    equilateral_tolerance: float = 0.01
    unit_range_tolerance: float = 0.05
    sweep_width: float = math.radians(30.0)
    energy_slack: float = 0.05

    def __post_init__(self) -> None:
        if self.spacing <= 0:
            raise ValueError(f"spacing must be > 0, got {self.spacing}")
        if not 0 < self.sweep_width <= SECTOR:
            raise ValueError("sweep_width must be in (0, 60 deg]")


def sweep(unit_neighbours: np.ndarray, start: int, clockwise: bool, width: float) -> int | None:
    """Sec. V sweep: from ``start``, step 60 degrees at a time while a neighbour is there.

    Args:
        unit_neighbours: (m, 2) the robots of P_u, body frame.
        start: index of p_ref in ``unit_neighbours``.
        clockwise: sweep direction.
        width: tolerance of "there", radians.

    Returns:
        The index of the last neighbour before the first empty 60-degree step (p_ln when
        sweeping clockwise, p_rn counter-clockwise), or None when the sweep closes the full
        circle (six neighbours: a hexagon, no hole).
    """
    angles = np.arctan2(unit_neighbours[:, 1], unit_neighbours[:, 0])
    step = -SECTOR if clockwise else SECTOR
    current, visited = start, {start}
    for _ in range(6):
        expected = angles[current] + step
        gaps = np.abs(wrap(angles - expected))
        candidates = [i for i in np.argsort(gaps) if gaps[i] <= width]
        if not candidates:
            return current
        nxt = int(candidates[0])
        if nxt in visited:
            return None
        visited.add(nxt)
        current = nxt
    return None


def reparation_area_contains(angle: float, last: float, first: float) -> bool:
    """Whether ``angle`` lies in A(r): clockwise from p_ln's bearing ``last`` to p_rn's."""
    span = (last - first) % (2.0 * math.pi)
    offset = (last - angle) % (2.0 * math.pi)
    return 0.0 < offset < span


class PaperLaw:
    """The paper's law with its one piece of memory, the internal energy q_i (eqs. 22-24)."""

    name = "paper"

    def __init__(self, params: PaperParams) -> None:
        self.params = params
        self.q0 = 0.0
        self.q = self.q0
        self._repairing = False
        self._repair_start_q = 0.0
        self._last_energy = 0.0

    def decide(self, perception: Perception) -> Decision:
        params = self.params
        du = params.spacing
        points = perception.neighbours.positions
        if points.shape[0] == 0:
            return Decision(None, mode="alone")
        distances = np.hypot(points[:, 0], points[:, 1])
        s1_index = int(np.argmin(distances))
        s1 = points[s1_index]

        border = perception.border
        nearest_border = border.nearest()
        if nearest_border is not None:
            foot = border.feet[nearest_border]
            tangent = float(border.tangents[nearest_border])
            d_e = float(border.distances[nearest_border])
            inward = inward_normal(tangent)
            # A(l_e): between the border and the line through p_i parallel to l_e.
            in_area = bool(np.any(points @ inward < 0.0))
            if not in_area or d_e <= SQRT3 * du / 2.0:
                p_v = project_on_line(0.5 * s1, foot, tangent)
                self._end_repair()
                return Decision(interaction_target(s1, p_v, du), s1, p_v, "conformation")

        if points.shape[0] < 2:
            # One neighbour: no triangle; keep d_u from it (the paper needs two).
            self._end_repair()
            return Decision(s1 - du * s1 / distances[s1_index], s1, None, "pair")
        others = np.delete(np.arange(points.shape[0]), s1_index)
        paths = np.hypot(*(points[others] - s1).T) + distances[others]
        s2 = points[others[int(np.argmin(paths))]]

        if self._repairing or is_equilateral(s1, s2, du, params.equilateral_tolerance):
            repair = self._reparation(points, distances)
            if repair is not None:
                return repair
        return Decision(interaction_target(s1, s2, du), s1, s2, "configuration")

    def _reparation(self, points: np.ndarray, distances: np.ndarray) -> Decision | None:
        """Sec. V, with the q_i gate; None when there is no hole to repair."""
        params = self.params
        du = params.spacing
        unit = np.flatnonzero(distances <= du * (1.0 + params.unit_range_tolerance))
        if unit.size == 0:
            self._end_repair()
            return None
        heading = np.array([1.0, 0.0])
        reference = int(np.argmin([angle_between(heading, points[i]) for i in unit]))
        unit_points = points[unit]
        last = sweep(unit_points, reference, clockwise=True, width=params.sweep_width)
        first = sweep(unit_points, reference, clockwise=False, width=params.sweep_width)
        if last is None or first is None:
            self._end_repair()  # a hexagon: nothing to repair (eq. 19 reached s = 6)
            return None
        p_ln, p_rn = unit_points[last], unit_points[first]
        bearing = np.arctan2(points[:, 1], points[:, 0])
        in_area = [i for i in range(points.shape[0]) if i not in set(unit.tolist())
                   and reparation_area_contains(bearing[i], math.atan2(p_ln[1], p_ln[0]),
                                                math.atan2(p_rn[1], p_rn[0]))]
        if not in_area:
            self._end_repair()  # the hole is open to the outside: nobody across it
            return None
        s1 = points[min(in_area, key=lambda i: distances[i])]
        s2 = min((p_rn, p_ln), key=lambda p: float(np.hypot(*(s1 - p)) + np.hypot(*p)))
        energy = triangle_energy(s1, s2, du)
        if not self._repairing:
            self._repairing = True
            self.q = self.q0 + energy
            self._repair_start_q = self.q
        else:
            self.q += energy - self._last_energy  # eq. (23): q follows the change of f_l
        self._last_energy = energy
        if is_equilateral(s1, s2, du, params.equilateral_tolerance):
            self._end_repair()  # another E_i formed: q back to q_i(0), eq. (24)
        elif self.q > self._repair_start_q + params.energy_slack:
            self._end_repair()  # the repair is not converging
            return None
        return Decision(interaction_target(s1, s2, du), s1, s2, "reparation",
                        details={"q": self.q})

    def _end_repair(self) -> None:
        self._repairing = False
        self.q = self.q0
