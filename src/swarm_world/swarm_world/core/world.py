"""The simulated world, ROS-free: bodies, commands, sensing, stepping, failures and spawns.

The world node is a thin adapter around :class:`World`; the headless runner drives the same
class. Everything is in the ``world`` frame (metres, radians); time is integer nanoseconds of
sim time, ``step * dt``.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager
from functools import partial
from typing import NamedTuple

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from swarm_msgs_py.convert import seconds_to_ns
from swarm_msgs_py.motion import limit_command
from swarm_msgs_py.names import robot_name
from swarm_world.core import metrics
from swarm_world.core.geometry import FreeSpace
from swarm_world.core.kinematics import clamp_commands, step_bodies
from swarm_world.core.placement import spread
from swarm_world.core.scenario import Scenario
from swarm_world.core.sensing import NoiseModel, PairList, border_readings, sense_robots


class Reading(NamedTuple):
    """What one robot senses in one step, in its body frame (metres, radians).

    A named tuple, not a frozen dataclass: the world makes one per robot per step.
    """

    detections: np.ndarray  # (k, 2) other robots, shuffled
    border_feet: np.ndarray  # (m, 2) nearest point of each ring within SB
    border_tangents: np.ndarray  # (m,) border direction there, free space on the left


# Reading from a (detections, feet, tangents) tuple, called from C: a third of the cost of
# Reading(*fields) when 10 000 are made a step.
_reading = partial(tuple.__new__, Reading)


@contextmanager
def _collector_paused() -> Iterator[None]:
    """The cyclic garbage collector off for the block (as it was after it)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


class World:
    """Bodies of the live robots (and, optionally, of dead ones kept as obstacles)."""

    def __init__(self, scenario: Scenario, poses: np.ndarray | None = None) -> None:
        self.scenario = scenario
        self.rng = np.random.default_rng(scenario.seed)
        self.free_space = FreeSpace(scenario.free_space)
        self.noise = NoiseModel(scenario.sensing.range_noise, scenario.sensing.bearing_noise)
        if poses is None:
            poses = spread(scenario.robots, scenario.initial_region(), self.free_space,
                           scenario.min_separation, scenario.body.radius, self.rng)
        # Live robots as rows of arrays, in index order (the ground-truth order); names are
        # handed out in increasing index, so appending keeps the order. Rows, not a dict of
        # small arrays: at 10 000 robots the per-name dicts cost more than the physics.
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        self._names: list[str] = [robot_name(i) for i in range(poses.shape[0])]
        self._rows: dict[str, int] = {name: i for i, name in enumerate(self._names)}
        self._poses = poses.copy()
        self._commands = np.zeros((poses.shape[0], 2))
        self._static: dict[str, np.ndarray] = {}
        # The last contact check's k-d tree, over the poses and static bodies sense will see.
        self._tree: cKDTree | None = None
        # Sensing's candidate pairs, kept across steps while the bodies move little.
        self._pairs = PairList()
        self._next_index = len(self._names)
        self.step = 0
        self.contacts = 0
        self.wall_blocks = 0
        self.min_distance = float("inf")
        self.bad_commands: dict[str, int] = {}  # robot -> commands that were NaN, inf or huge

    @property
    def stamp_ns(self) -> int:
        """Sim time of the current step, nanoseconds."""
        return self.step * seconds_to_ns(self.scenario.dt)

    @property
    def time(self) -> float:
        """Sim time of the current step, seconds."""
        return self.step * self.scenario.dt

    @property
    def names(self) -> list[str]:
        """Live robots, by index: the order of the ground truth."""
        return list(self._names)

    def poses(self) -> np.ndarray:
        """(n, 3) poses of the live robots, in :attr:`names` order."""
        return self._poses.copy()

    def pose(self, name: str) -> np.ndarray:
        return self._poses[self._rows[name]].copy()

    def static_xy(self) -> np.ndarray:
        """(m, 2) bodies of failed robots kept as obstacles."""
        return np.array(list(self._static.values())).reshape(-1, 2)

    def screen_command(self, name: str, u: float, omega: float) -> tuple[float, float, str]:
        """A received command made safe (``motion.limit_command``: NaN -> zero, infinite or
        huge -> the limits), counted in :attr:`bad_commands` when it was not. Returns
        (u m/s, omega rad/s, what was wrong or "")."""
        body = self.scenario.body
        u, omega, problem = limit_command(float(u), float(omega), body.max_speed,
                                          body.max_turn_rate)
        if problem and name in self._rows:
            self.bad_commands[name] = self.bad_commands.get(name, 0) + 1
        return u, omega, problem

    def set_command(self, name: str, u: float, omega: float) -> None:
        """The command (m/s, rad/s) a robot follows from now on; unknown names are ignored.

        Whatever it is, what is followed is within the limits and never NaN: :meth:`advance`
        clamps every command at once (``kinematics.clamp_commands``, NaN -> zero).
        """
        row = self._rows.get(name)
        if row is not None:
            self._commands[row] = (u, omega)

    def stop(self, name: str) -> None:
        self.set_command(name, 0.0, 0.0)

    def sense(self) -> dict[str, Reading]:
        """Every live robot's readings for the current step (draws from the world's generator)."""
        poses = self._poses
        radius = self.scenario.sensing.radius
        detections = sense_robots(poses, radius, self.noise, self.rng, self.static_xy(),
                                  self._tree, self._pairs)
        feet, tangents = border_readings(poses, self.free_space, radius, self.noise, self.rng)
        # 10 000 Readings are 10 000 objects the cyclic collector tracks (a tuple subclass
        # stays tracked), and none can be in a cycle: with the collector running, building
        # them triggered ~14 young collections and one of the middle generation each step,
        # and promoted every step's Readings towards the oldest generation (a full collection
        # of the whole process every ~7 steps, ~50 ms at 10 000 robots). Paused, the next
        # young collection sees them once.
        with _collector_paused():
            return dict(zip(self._names, map(_reading, zip(detections, feet, tangents))))

    def advance(self) -> None:
        """Integrate one step of the current commands; walls and contacts refuse moves."""
        body = self.scenario.body
        commands = clamp_commands(self._commands, body.max_speed, body.max_turn_rate)
        count = self._poses.shape[0]
        held = partial(self._pairs.near, count)  # sensing's candidates, where they still hold
        outcome = step_bodies(self._poses, commands, self.scenario.dt, self.free_space,
                              body.radius, self.static_xy(), held)
        self._poses = outcome.poses
        self._tree = outcome.tree
        self.contacts += len(outcome.contact_pairs)
        self.wall_blocks += int(outcome.wall_blocked.sum())
        everyone = np.vstack((outcome.poses[:, :2], self.static_xy()))
        # Sensing's candidates never pair two static bodies, which the smallest distance
        # counts too: only without static bodies can they stand in for a tree.
        close = held(everyone, self.min_distance) if not self._static else None
        # The tree of the contact check, if it built one, is over exactly these points.
        self.min_distance = metrics.min_pairwise_distance_below(everyone, self.min_distance,
                                                                outcome.tree, close)
        self.step += 1

    def remove(self, name: str, keep_body: bool = False) -> np.ndarray:
        """Take a robot out (it failed); optionally leave its body as a static obstacle."""
        row = self._rows.pop(name)
        pose = self._poses[row].copy()
        self._poses = np.delete(self._poses, row, axis=0)
        self._commands = np.delete(self._commands, row, axis=0)
        del self._names[row]
        self._rows = {n: i for i, n in enumerate(self._names)}
        if keep_body:
            self._static[name] = pose[:2].copy()
        return pose

    def entry_region(self) -> Polygon:
        """Where new robots appear: the scenario's entry region, where it is 1.2 to 2 d_u from
        the nearest robot: near enough to see the swarm at once, not on top of it."""
        du = self.scenario.spacing
        existing = np.vstack((self.poses()[:, :2], self.static_xy()))
        if existing.shape[0] == 0:
            return self.scenario.entry
        points = shapely.multipoints(existing)
        band = points.buffer(2.0 * du).difference(points.buffer(1.2 * du))
        region = self.scenario.entry.intersection(band)
        return region if region.area > 0.0 else self.scenario.entry

    def spawn(self, count: int) -> list[str]:
        """Add ``count`` robots in :meth:`entry_region`, with new names."""
        existing = np.vstack((self.poses()[:, :2], self.static_xy()))
        poses = spread(count, self.entry_region(), self.free_space,
                       self.scenario.min_separation, self.scenario.body.radius, self.rng,
                       existing_xy=existing)
        names = []
        for pose in poses:
            name = robot_name(self._next_index)
            self._next_index += 1
            self._rows[name] = len(self._names)
            self._names.append(name)
            self._poses = np.vstack((self._poses, np.asarray(pose, dtype=float)[None, :3]))
            self._commands = np.vstack((self._commands, np.zeros((1, 2))))
            names.append(name)
        return names

    def metrics(self) -> dict:
        """The ground-truth metrics of the current configuration (see ``core.metrics``)."""
        scenario = self.scenario
        values = metrics.compute_metrics(self.poses()[:, :2], scenario.spacing,
                                         scenario.sensing.radius, scenario.free_space,
                                         scenario.body.radius)
        values["contacts"] = self.contacts
        return values
