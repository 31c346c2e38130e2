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


def project_on_line(point: np.ndarray, origin: np.ndarray, direction: float) -> np.ndarray:
    """Orthogonal projection of ``point`` on the line through ``origin`` at angle ``direction``."""
    unit = np.array([math.cos(direction), math.sin(direction)])
    return origin + float(np.dot(point - origin, unit)) * unit


def side_of(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Positive if ``point`` is left of the directed line a->b, negative if right."""
    return float((b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]))
