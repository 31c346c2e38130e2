"""A unicycle go-to-target controller with speed limits and collision avoidance.

Input: a target in the body frame (x forward, y left, metres) and the estimated neighbours.
Output: (u, omega), forward speed in m/s and turn rate in rad/s, within the robot's limits.
The robot may drive backwards: a target behind it is reached by reversing rather than by a half
turn, which keeps the lattice's small corrections small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm_robot.core.planar import wrap


@dataclass(frozen=True)
class ControllerParams:
    """Settings of the controller.

    Attributes:
        max_speed: |u| limit, m/s.
        max_turn_rate: |omega| limit, rad/s.
        gain: u = gain * distance to target (1/s) before the limit.
        turn_gain: omega = turn_gain * heading error (1/s) before the limit.
        dead_band: targets closer than this (metres) are already reached: the robot stays
            still, which lets its neighbours' filters settle.
        safety_distance: metres; motion toward a neighbour closer than this is removed.
    """

    max_speed: float = 0.5
    max_turn_rate: float = 2.0
    gain: float = 1.0
    turn_gain: float = 3.0
    dead_band: float = 0.02
    safety_distance: float = 0.6

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_turn_rate", "gain", "turn_gain"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.dead_band < 0 or self.safety_distance < 0:
            raise ValueError("dead_band and safety_distance must be >= 0")


def avoid(motion: np.ndarray, neighbours: np.ndarray, safety_distance: float) -> np.ndarray:
    """The desired motion with every component toward a too-close neighbour removed.

    Args:
        motion: (2,) desired displacement, body frame, metres.
        neighbours: (m, 2) estimated neighbour positions, body frame, metres.
        safety_distance: metres.
    """
    motion = np.asarray(motion, dtype=float).copy()
    if neighbours.shape[0] == 0:
        return motion
    distances = np.hypot(neighbours[:, 0], neighbours[:, 1])
    if distances.min() >= safety_distance:  # the common case: nobody too close, nothing to do
        return motion
    for index in np.argsort(distances):
        distance = distances[index]
        if distance >= safety_distance:
            break
        direction = neighbours[index] / max(distance, 1e-9)
        toward = float(motion @ direction)
        if toward > 0.0:
            motion -= toward * direction
    return motion


def unicycle_command(target: np.ndarray, params: ControllerParams) -> tuple[float, float]:
    """(u m/s, omega rad/s) steering toward ``target`` (body frame, metres)."""
    distance = math.hypot(target[0], target[1])
    if distance <= params.dead_band:
        return 0.0, 0.0
    bearing = math.atan2(target[1], target[0])
    forward = abs(bearing) <= 0.5 * math.pi
    error = bearing if forward else float(wrap(bearing - math.pi))
    omega = max(-params.max_turn_rate, min(params.max_turn_rate, params.turn_gain * error))
    speed = min(params.max_speed, params.gain * distance) * math.cos(error)
    return (speed if forward else -speed), omega


def guard_speed(u: float, dt: float, neighbours: np.ndarray, safety_distance: float) -> float:
    """Scale u (m/s) down so that no neighbour within ``safety_distance`` gets closer.

    The unicycle moves along its own x axis, whatever the target: this checks that motion.
    """
    if u == 0.0 or neighbours.shape[0] == 0:
        return u
    distances = np.hypot(neighbours[:, 0], neighbours[:, 1])
    if distances.min() >= safety_distance:  # nobody within it (NaN falls through, as before)
        return u
    close = neighbours[distances < safety_distance]
    # Moving by s along x changes the squared distance to p by s^2 - 2 s p_x.
    step = u * dt
    for p in close:
        if step * p[0] > 0.0 and step * step < 2.0 * step * p[0]:
            return 0.0
    return u
