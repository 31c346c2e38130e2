"""What every interaction law sees and decides: shared types and shared constructions.

Everything is in the robot's body frame (x forward, y left, metres); the robot is at the origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swarm_robot.core.estimator import BorderEstimate, NeighbourEstimate
from swarm_robot.core.planar import SQRT3


@dataclass(frozen=True)
class Perception:
    """The robot's filtered view of the world this step."""

    neighbours: NeighbourEstimate
    border: BorderEstimate


@dataclass(frozen=True)
class Decision:
    """A law's output for one step.

    Attributes:
        target: where to go, body frame, metres; None to stay put.
        s1, s2: the two neighbours the decision rests on (body frame, metres), the second
            possibly a virtual point on the border; None when there were not two.
        mode: which rule produced it (for logs, tests and analysis).
        hold: True when the target must be reached exactly, even inside the dead band
            (a committed move, e.g. a hop into a vacancy).
    """

    target: np.ndarray | None
    s1: np.ndarray | None = None
    s2: np.ndarray | None = None
    mode: str = "idle"
    hold: bool = False
    details: dict[str, float] = field(default_factory=dict)


def interaction_target(s1: np.ndarray, s2: np.ndarray, spacing: float) -> np.ndarray:
    """The paper's phi_interaction (Sec. III) for the robot at the origin.

    The centroid p_ct of the triangle (p_i, p_s1, p_s2) plus d_u / sqrt(3) along the normal of
    the s1-s2 line, taken on the robot's own side of that line. (The paper prints p_ct,x in both
    coordinates; the second is p_ct,y.)
    """
    centroid = (s1 + s2) / 3.0  # p_i is the origin
    base = s2 - s1
    phi = math.atan2(base[1], base[0])
    normal = np.array([math.cos(phi + 0.5 * math.pi), math.sin(phi + 0.5 * math.pi)])
    # The robot's side of the line through s1 and s2.
    if float(np.dot(-s1, normal)) < 0.0:
        normal = -normal
    return centroid + spacing / SQRT3 * normal


def triangle_energy(s1: np.ndarray, s2: np.ndarray, spacing: float) -> float:
    """f_l,i of eq. (13): 1/2 (d_i - d_r)^2 + 1/2 (60 deg - alpha_i)^2, alpha in radians.

    d_i is the robot's distance to the centroid of (p_i, p_s1, p_s2), d_r = d_u / sqrt(3), and
    alpha_i the robot's internal angle. Zero exactly for an equilateral triangle of side d_u.
    """
    centroid = (s1 + s2) / 3.0
    d_i = math.hypot(centroid[0], centroid[1])
    alpha = angle_between(s1, s2)
    return 0.5 * (d_i - spacing / SQRT3) ** 2 + 0.5 * (math.pi / 3.0 - alpha) ** 2


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Unsigned angle between two vectors, radians in [0, pi]."""
    na, nb = math.hypot(a[0], a[1]), math.hypot(b[0], b[1])
    if na < 1e-12 or nb < 1e-12:
        return 0.0
    return math.acos(max(-1.0, min(1.0, float(np.dot(a, b)) / (na * nb))))


def is_equilateral(s1: np.ndarray, s2: np.ndarray, spacing: float, tolerance: float) -> bool:
    """Whether (origin, s1, s2) is E_i: all three sides within spacing (1 +- tolerance)."""
    sides = (math.hypot(*s1), math.hypot(*s2), math.hypot(*(s2 - s1)))
    return all(abs(side - spacing) <= tolerance * spacing for side in sides)


def inward_normal(tangent: float) -> np.ndarray:
    """Unit normal pointing from the border into free space (free space is left of the tangent)."""
    return np.array([-math.sin(tangent), math.cos(tangent)])
