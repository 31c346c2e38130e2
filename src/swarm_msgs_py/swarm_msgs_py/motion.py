"""What a command means: how a ``cmd_vel`` Twist moves a robot over one step.

Part of the contract: the world integrates commands with this, and a robot predicts its own
motion (for its filters) with the very same function. A command (u, omega) is held for the
whole step: forward speed u in m/s along the robot's x axis, turn rate omega in rad/s, and the
robot follows the exact arc of x' = u cos(theta), y' = u sin(theta), theta' = omega.
"""

from __future__ import annotations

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
