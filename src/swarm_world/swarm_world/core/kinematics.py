"""Unicycle kinematics with walls and contacts, vectorised over all robots.

A pose is (x, y, theta) in the ``world`` frame: metres, metres, radians. A command is (u, omega):
forward speed in m/s along the robot's x axis, turn rate in rad/s. Over one step the command is
held constant and the pose follows the exact arc of :func:`swarm_msgs_py.motion.arc_displacement`
(part of the contract), so a robot's dead reckoning of its own command matches what the world
does whenever nothing blocks it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from swarm_msgs_py.motion import arc_displacement
from swarm_world.core.geometry import FreeSpace

# Given bodies (m, 2) and a distance, metres: unordered pairs of rows (first, second) among
# which is every pair at most that distance apart, or None when that is not known.
Candidates = Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray] | None]


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def clamp_commands(commands: np.ndarray, max_speed: float, max_turn_rate: float) -> np.ndarray:
    """(n, 2) commands with |u| <= max_speed (m/s) and |omega| <= max_turn_rate (rad/s).

    A row holding a NaN has no direction and becomes (0, 0), as ``motion.limit_command`` does
    for one command: so no pose can ever become NaN, whatever was set.
    """
    commands = np.asarray(commands, dtype=float).reshape(-1, 2)
    clamped = np.column_stack((np.clip(commands[:, 0], -max_speed, max_speed),
                               np.clip(commands[:, 1], -max_turn_rate, max_turn_rate)))
    clamped[np.isnan(clamped).any(axis=1)] = 0.0
    return clamped


def integrate(poses: np.ndarray, commands: np.ndarray, dt: float) -> np.ndarray:
    """(n, 3) poses after ``dt`` seconds of (n, 2) commands, ignoring walls and other robots."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    dx, dy, dtheta = arc_displacement(commands[:, 0], commands[:, 1], dt)
    cos, sin = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    return np.column_stack((poses[:, 0] + cos * dx - sin * dy,
                            poses[:, 1] + sin * dx + cos * dy,
                            wrap_angle(poses[:, 2] + dtheta)))


@dataclass(frozen=True)
class StepOutcome:
    """What happened to the bodies in one step.

    Attributes:
        poses: (n, 3) poses after the step.
        wall_blocked: (n,) robots whose move would have left free space; they only turned.
        contact_pairs: (k, 2) index pairs whose discs would have touched; both only turned.
        tree: a k-d tree over the final positions followed by the static discs, for whoever
            needs more neighbour queries of the same step; ``None`` without robots, or when
            the candidate pairs settled that no discs touch (no tree was built).
    """

    poses: np.ndarray
    wall_blocked: np.ndarray
    contact_pairs: np.ndarray
    tree: cKDTree | None = field(default=None, repr=False, compare=False)


def step_bodies(poses: np.ndarray, commands: np.ndarray, dt: float, free_space: FreeSpace,
                radius: float, static_xy: np.ndarray | None = None,
                candidates: Candidates | None = None) -> StepOutcome:
    """Move discs of ``radius`` metres, never across a wall and never into one another.

    A robot whose new disc would leave free space, or touch another disc (moving or static),
    keeps its position and only turns. Such a refusal is counted: a contact pair is a collision
    that the robots' law failed to avoid. Repeats until no disc overlaps, which terminates
    because the starting positions do not overlap.

    Args:
        poses: (n, 3) current poses.
        commands: (n, 2) clamped commands.
        dt: step, seconds.
        free_space: walls and obstacles.
        radius: disc radius, metres.
        static_xy: (m, 2) positions of static discs (dead robots kept as obstacles), metres.
        candidates: pairs known to hold every close pair (the world's sensing pair list): a
            pass in which none of them comes near touching needs no k-d tree. The outcome is
            the same either way.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    proposed = integrate(poses, commands, dt)
    moved = np.any(np.abs(proposed[:, :2] - poses[:, :2]) > 0.0, axis=1)
    wall_blocked = moved.copy()
    wall_blocked[moved] = ~free_space.discs_fit(proposed[moved, :2], radius)
    proposed[wall_blocked, :2] = poses[wall_blocked, :2]
    contacts: set[tuple[int, int]] = set()
    static_xy = np.zeros((0, 2)) if static_xy is None else np.asarray(static_xy).reshape(-1, 2)
    count = poses.shape[0]
    tree = None
    while count:
        everything = np.vstack((proposed[:, :2], static_xy))
        # Discs almost never touch (the law keeps robots 0.4 d_u apart): when none of the
        # candidates is near touching, no tree is needed to know it (~6 ms at 10 000 robots).
        near = None if candidates is None else candidates(everything, 2.0 * radius)
        if near is not None and near[0].size == 0:
            tree = None  # a tree of an earlier pass is of other positions
            break
        # Unbalanced: half the build time, the same pairs (their order does not matter here).
        tree = cKDTree(everything, balanced_tree=False, compact_nodes=False)
        pairs = tree.query_pairs(2.0 * radius, output_type="ndarray")
        pairs = pairs[pairs[:, 0] < count] if pairs.size else pairs
        if pairs.size == 0:
            break
        offenders = np.unique(pairs[pairs < count])
        reverting = offenders[np.any(proposed[offenders, :2] != poses[offenders, :2], axis=1)]
        for a, b in pairs:
            contacts.add((int(a), int(b)))
        if reverting.size == 0:
            break  # only bodies that did not move overlap: nothing a revert can fix
        proposed[reverting, :2] = poses[reverting, :2]
    pair_array = np.array(sorted(contacts), dtype=int).reshape(-1, 2)
    return StepOutcome(proposed, wall_blocked, pair_array, tree)
