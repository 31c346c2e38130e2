"""What a command means: how a ``cmd_vel`` Twist moves a robot over one step.

Part of the contract: the world integrates commands with this, and a robot predicts its own
motion (for its filters) with the very same function. A command (u, omega) is held for the
whole step: forward speed u in m/s along the robot's x axis, turn rate omega in rad/s, and the
robot follows the exact arc of x' = u cos(theta), y' = u sin(theta), theta' = omega.
"""

from __future__ import annotations

import math

import numpy as np

_SMALL_TURN = 1e-9  # rad: below this, an arc is integrated as a straight segment


def arc_displacement(u: np.ndarray | float, omega: np.ndarray | float, dt: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Displacement over ``dt`` seconds of constant (u, omega), in the robot's starting frame.

    Returns:
        (dx, dy, dtheta): metres along the starting x and y axes, and radians turned.
    """
    u = np.asarray(u, dtype=float)
    omega = np.asarray(omega, dtype=float)
    dtheta = omega * dt
    straight = np.abs(dtheta) < _SMALL_TURN
    safe = np.where(straight, 1.0, omega)
    dx = np.where(straight, u * dt, u / safe * np.sin(dtheta))
    dy = np.where(straight, 0.5 * u * omega * dt * dt, u / safe * (1.0 - np.cos(dtheta)))
    return dx, dy, dtheta


# A command this much beyond a limit is a fault of the sender, not rounding (robots clamp to
# the limits themselves).
_LIMIT_SLACK = 1e-6


def limit_command(u: float, omega: float, max_speed: float, max_turn_rate: float
                  ) -> tuple[float, float, str]:
    """A received command made safe to follow, and what was wrong with it.

    NaN has no direction: a command holding one is treated as zero (stand still). An infinite
    or huge value is clamped to its limit, keeping its sign.

    Returns:
        (u m/s, omega rad/s, problem): problem is "" for a command within the limits, else a
        short description ("NaN", "infinite", "beyond the limits").
    """
    if math.isnan(u) or math.isnan(omega):
        return 0.0, 0.0, "NaN"
    problem = ""
    if math.isinf(u) or math.isinf(omega):
        problem = "infinite"
    elif (abs(u) > max_speed * (1.0 + _LIMIT_SLACK)
          or abs(omega) > max_turn_rate * (1.0 + _LIMIT_SLACK)):
        problem = "beyond the limits"
    return (min(max(u, -max_speed), max_speed), min(max(omega, -max_turn_rate), max_turn_rate),
            problem)
