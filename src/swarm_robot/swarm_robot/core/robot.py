"""One robot's whole step, ROS-free: readings in, command out.

``RobotCore.step`` takes what the world sends a robot each step (anonymous noisy detections of
neighbours and border readings, body frame) and returns the command to publish and the two
neighbours the decision rests on. The robot's only memory is its filters, its last command (for
ego-motion) and whatever state its law keeps.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import numpy as np

from swarm_msgs_py.motion import arc_displacement
from swarm_robot.core.controller import ControllerParams, avoid, guard_speed, unicycle_command
from swarm_robot.core.estimator import (
    BorderTracker,
    EgoMotion,
    EstimatorParams,
    NeighbourTracker,
)
from swarm_robot.core.lattice_law import LatticeLaw, LatticeParams
from swarm_robot.core.law import Decision, Perception
from swarm_robot.core.paper_law import PaperLaw, PaperParams

LAWS = ("lattice", "paper")
# Each law's own settings: ROS parameters ``<law>.<setting>`` (ros2_ws/params/robot.yaml).
LAW_SETTINGS = {"lattice": LatticeParams, "paper": PaperParams}
# Parameters of the robot node that are the node's own, not the core's (robot_node.py).
NODE_ONLY_PARAMETERS = ("watchdog_timeout",)
# Settings a law takes from the robot's own parameters rather than its own block.
_FROM_ROBOT = ("spacing", "sensing_radius")


def law_settings(law: str) -> dict[str, object]:
    """The defaults of the tunable settings of ``law`` (``LAW_SETTINGS``), by name."""
    return {f.name: f.default for f in fields(LAW_SETTINGS[law]) if f.name not in _FROM_ROBOT}


@dataclass(frozen=True)
class RobotParams:
    """Everything a robot is configured with; the ROS parameters of the robot node map 1:1.

    Lengths are metres, angles radians, speeds m/s and rad/s. ``spacing`` is d_u. ``lattice``
    and ``paper`` override settings of the two laws (the fields of :class:`LatticeParams` and
    :class:`PaperParams` but their spacing and sensing radius, which come from here): the ROS
    parameters ``lattice.<setting>`` and ``paper.<setting>``.
    """

    spacing: float = 1.0
    sensing_radius: float = 2.5
    range_noise: float = 0.10
    bearing_noise: float = 0.02
    max_speed: float = 0.5
    max_turn_rate: float = 2.0
    law: str = "lattice"
    filtered: bool = True
    adaptive_filter: bool = True
    gain: float = 1.0
    turn_gain: float = 3.0
    dead_band: float = 0.002
    safety_distance: float = 0.4
    seed: int = 0
    lattice: Mapping[str, object] = field(default_factory=dict)
    paper: Mapping[str, object] = field(default_factory=dict)
    controller: ControllerParams = field(init=False, repr=False)
    estimator: EstimatorParams = field(init=False, repr=False)
    lattice_settings: LatticeParams = field(init=False, repr=False)
    paper_settings: PaperParams = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ValueError(f"law must be one of {LAWS}, got {self.law!r}")
        if self.spacing <= 0:
            raise ValueError(f"spacing must be > 0 m, got {self.spacing}")
        if self.sensing_radius <= self.spacing:
            raise ValueError(f"sensing_radius ({self.sensing_radius} m) must exceed spacing "
                             f"({self.spacing} m)")
        for law in LAW_SETTINGS:
            object.__setattr__(self, f"{law}_settings", self._law_settings(law))
        object.__setattr__(self, "controller", ControllerParams(
            max_speed=self.max_speed, max_turn_rate=self.max_turn_rate, gain=self.gain,
            turn_gain=self.turn_gain, dead_band=self.dead_band * self.spacing,
            safety_distance=self.safety_distance * self.spacing))
        step_reach = self.max_speed * 0.1  # a neighbour's largest move in a 0.1 s step
        object.__setattr__(self, "estimator", EstimatorParams(
            range_noise=self.range_noise, bearing_noise=self.bearing_noise,
            sensing_radius=self.sensing_radius, process_noise_max=step_reach,
            process_noise_min=min(0.0005 * self.spacing, step_reach),
            adaptive=self.adaptive_filter, filtered=self.filtered,
            # Only the default law's bends read them.
            turn_rates=self.law == "lattice" and self.lattice_settings.bend_turn > 0))

    def _law_settings(self, law: str) -> object:
        """The settings of ``law`` from its block of overrides (lengths in d_u where the law's
        docstring says so), its spacing and sensing radius from the robot's own."""
        settings = LAW_SETTINGS[law]
        overrides = dict(getattr(self, law))
        known = law_settings(law)
        unknown = sorted(set(overrides) - set(known))
        if unknown:
            raise ValueError(f"{law}: unknown setting(s) {', '.join(unknown)} "
                             f"(known: {', '.join(known)})")
        derived: dict[str, float] = {"spacing": self.spacing}
        if "sensing_radius" in settings.__dataclass_fields__:
            derived["sensing_radius"] = self.sensing_radius / self.spacing  # in d_u
        try:
            return settings(**derived, **overrides)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{law}: {error}") from None


@dataclass(frozen=True)
class StepResult:
    """A robot's answer to one step.

    Attributes:
        u: forward speed, m/s.
        omega: turn rate, rad/s.
        s1, s2: the neighbours chosen, body frame, metres (None if fewer than two).
        target: the law's target, body frame, metres (None: stay).
        mode: which rule decided.
    """

    u: float
    omega: float
    s1: np.ndarray | None
    s2: np.ndarray | None
    target: np.ndarray | None
    mode: str


class RobotCore:
    """The filters, the law and the controller of one robot."""

    def __init__(self, params: RobotParams) -> None:
        self.params = params
        self.neighbours = NeighbourTracker(params.estimator)
        self.border = BorderTracker(params.estimator)
        if params.law == "paper":
            self.law = PaperLaw(params.paper_settings)
        else:
            self.law = LatticeLaw(params.lattice_settings, np.random.default_rng(params.seed))
        self._last_stamp_ns: int | None = None
        self._last_command = (0.0, 0.0)

    def step(self, stamp_ns: int, detections: np.ndarray, border_feet: np.ndarray,
             border_tangents: np.ndarray) -> StepResult:
        """One step.

        Args:
            stamp_ns: sim time of the readings, nanoseconds.
            detections: (k, 2) neighbour readings, body frame, metres.
            border_feet: (m, 2) nearest border points, body frame, metres.
            border_tangents: (m,) border directions there, radians (free space on the left).
        """
        dt = 0.0 if self._last_stamp_ns is None else (stamp_ns - self._last_stamp_ns) * 1e-9
        if dt < 0.0:
            raise ValueError(f"time went backwards: {stamp_ns} ns after {self._last_stamp_ns} ns")
        self._last_stamp_ns = stamp_ns
        dx, dy, dtheta = arc_displacement(*self._last_command, dt)
        ego = EgoMotion(float(dx), float(dy), float(dtheta))
        if isinstance(self.law, LatticeLaw):
            self.law.carry(ego.transform())
        perception = Perception(self.neighbours.step(detections, ego),
                                self.border.step(border_feet, border_tangents, ego))
        decision = self.law.decide(perception)
        u, omega = self._command(decision, perception, dt)
        self._last_command = (u, omega)
        return StepResult(u, omega, decision.s1, decision.s2, decision.target, decision.mode)

    def _command(self, decision: Decision, perception: Perception, dt: float
                 ) -> tuple[float, float]:
        if decision.target is None:
            return 0.0, 0.0
        controller = self.params.controller
        neighbours = perception.neighbours.positions
        motion = avoid(decision.target, neighbours, controller.safety_distance)
        u, omega = unicycle_command(motion, controller)
        u = guard_speed(u, dt if dt > 0 else 0.1, neighbours, controller.safety_distance)
        if not (math.isfinite(u) and math.isfinite(omega)):
            return 0.0, 0.0
        return u, omega
