"""Small planar-geometry helpers in the robot's body frame (x forward, y left, metres)."""

from __future__ import annotations

import math

import numpy as np

SQRT3 = math.sqrt(3.0)


def rotation(angle: float) -> np.ndarray:
    """2x2 matrix rotating vectors by ``angle`` radians counter-clockwise."""
    cos, sin = math.cos(angle), math.sin(angle)
    return np.array([[cos, -sin], [sin, cos]])


def wrap(angle: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to [-pi, pi)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def norm(v: np.ndarray) -> float:
    return math.hypot(float(v[0]), float(v[1]))


def apex(a: np.ndarray, b: np.ndarray, side: np.ndarray, spacing: float) -> np.ndarray | None:
    """The point at ``spacing`` from both ``a`` and ``b``, on the same side of line ab as ``side``.

    Returns None when ``a`` and ``b`` are too far apart (>= 2 spacing) for such a point to exist.
    """
    base = b - a
    length = norm(base)
    if length < 1e-9 or length >= 2.0 * spacing:
        return None
    middle = 0.5 * (a + b)
    normal = np.array([-base[1], base[0]]) / length
    if float(np.dot(side - middle, normal)) < 0.0:
        normal = -normal
    height = math.sqrt(spacing * spacing - 0.25 * length * length)
    return middle + height * normal


def apexes(a: np.ndarray, b: np.ndarray, spacing: float) -> np.ndarray:
    """:func:`apex` for many pairs at once, on both sides of each.

    Args:
        a, b: (k, 2) the pairs' two ends, metres; every pair less than 2 spacing apart and not
            coincident (the caller's filter).
        spacing: metres.

    Returns:
        (2k, 2): the apex of each pair on the left of a->b (rows 0..k-1), then on the right.
    """
    base = b - a
    length = np.hypot(base[:, 0], base[:, 1])
    middle = 0.5 * (a + b)
    normal = np.column_stack((-base[:, 1], base[:, 0])) / length[:, None]
    height = np.sqrt(spacing * spacing - 0.25 * length * length)[:, None]
    return np.vstack((middle + height * normal, middle - height * normal))


def apex_xy(ax: float, ay: float, bx: float, by: float, sx: float, sy: float,
            spacing: float) -> tuple[float, float] | None:
    """:func:`apex` on plain floats (metres), the same operations in the same order.

    The law calls it a few times per step on 2-vectors, where numpy's per-call cost was most
    of the time; every operation is a float add, multiply, divide or square root either way,
    so the result is bit for bit :func:`apex`'s.
    """
    base_x, base_y = bx - ax, by - ay
    length = math.hypot(base_x, base_y)
    if length < 1e-9 or length >= 2.0 * spacing:
        return None
    middle_x, middle_y = 0.5 * (ax + bx), 0.5 * (ay + by)
    normal_x, normal_y = -base_y / length, base_x / length
    if (sx - middle_x) * normal_x + (sy - middle_y) * normal_y < 0.0:
        normal_x, normal_y = -normal_x, -normal_y
    height = math.sqrt(spacing * spacing - 0.25 * length * length)
    return middle_x + height * normal_x, middle_y + height * normal_y


def project_on_line(point: np.ndarray, origin: np.ndarray, direction: float) -> np.ndarray:
    """Orthogonal projection of ``point`` on the line through ``origin`` at angle ``direction``."""
    unit = np.array([math.cos(direction), math.sin(direction)])
    return origin + float(np.dot(point - origin, unit)) * unit


def side_of(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Positive if ``point`` is left of the directed line a->b, negative if right."""
    return float((b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]))
