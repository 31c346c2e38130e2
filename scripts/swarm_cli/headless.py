"""The world core and N robot cores in one process, without ROS: for tests, tuning and studies.

This runs exactly the code the nodes run (``World`` for sensing and kinematics, one
``RobotCore`` per robot) in lockstep, so what it shows is what the ROS swarm does for the same
seed, minus the transport, to the bit (``tests/integration/test_packed.py`` compares them): the
one thing a message changes, a border tangent's trip through a quaternion, is made here too.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from swarm_msgs_py.convert import transported_yaw
from swarm_robot.core.robot import RobotCore, RobotParams, StepResult
from swarm_world.core.scenario import Scenario
from swarm_world.core.world import World


def robot_params_for(scenario: Scenario, **overrides: object) -> RobotParams:
    """The robot parameters a scenario implies (what the orchestrator passes to robot nodes)."""
    values: dict[str, object] = dict(
        spacing=scenario.spacing, sensing_radius=scenario.sensing.radius,
        range_noise=max(scenario.sensing.range_noise, 0.01),
        bearing_noise=max(scenario.sensing.bearing_noise, 0.002),
        max_speed=scenario.body.max_speed, max_turn_rate=scenario.body.max_turn_rate)
    values.update(overrides)
    return RobotParams(**values)


def parse_setting(item: str) -> tuple[str, object]:
    """'lattice.move_gain=3' as ("lattice.move_gain", 3): true/false as bools, numbers as int
    or float, anything else as text."""
    key, equals, text = item.partition("=")
    if not equals or not key:
        raise ValueError(f"{item!r} is not PARAM=VALUE")
    if text in ("true", "false"):
        return key, text == "true"
    for kind in (int, float):
        try:
            return key, kind(text)
        except ValueError:
            pass
    return key, text


def nested_overrides(settings: Iterable[tuple[str, object]]) -> dict:
    """(parameter, value) pairs as ``robot_params_for`` overrides: "lattice.move_gain" sets the
    law's setting ({"lattice": {"move_gain": 3}}), a plain name a RobotParams field."""
    overrides: dict = {}
    for key, value in settings:
        law, dot, name = key.partition(".")
        if dot:
            overrides.setdefault(law, {})[name] = value
        else:
            overrides[key] = value
    return overrides


def robot_seed(scenario: Scenario, index: int) -> int:
    """The seed of robot ``index``'s own random choices (the orchestrator uses the same)."""
    return scenario.seed * 100_003 + index


@dataclass
class HeadlessRun:
    """A world and its robots' cores, advanced together."""

    world: World
    cores: dict[str, RobotCore]
    history: list[dict] = field(default_factory=list)
    last_results: list[StepResult] = field(default_factory=list)  # in ``world.names`` order

    @property
    def scenario(self) -> Scenario:
        return self.world.scenario

    @property
    def poses(self) -> np.ndarray:
        return self.world.poses()

    @property
    def step(self) -> int:
        return self.world.step

    @property
    def time(self) -> float:
        return self.world.time

    @property
    def contacts(self) -> int:
        return self.world.contacts

    @property
    def min_distance(self) -> float:
        """Smallest distance between two robots over the run so far, metres."""
        return self.world.min_distance

    def advance(self) -> None:
        stamp_ns = self.world.stamp_ns
        self.last_results = []
        for name, reading in self.world.sense().items():
            # The tangents as the border message delivers them (a quaternion each).
            result = self.cores[name].step(stamp_ns, reading.detections, reading.border_feet,
                                           transported_yaw(reading.border_tangents))
            self.last_results.append(result)
            self.world.set_command(name, result.u, result.omega)
        self.world.advance()

    def metrics(self) -> dict:
        values = self.world.metrics()
        values["min_distance_run"] = self.world.min_distance / self.scenario.spacing
        values["time"] = self.time
        return values


@dataclass(frozen=True)
class Following:
    """How far a headless run kept to a recorded one (:func:`follow`)."""

    steps: int  # steps compared and found equal
    difference: str | None  # what differed at the next step, None if nothing did


def follow(state: HeadlessRun, frames: Iterable) -> Following:
    """Advance ``state`` alongside a recorded lockstep run's ground truth, frame by frame.

    ``frames`` are the run's frames (``bagread.Frame``: stamp, names, xy in metres, yaw in
    radians, world frame) from its first, the start, on. Every frame must equal the headless
    pose to the bit, yaw as a receiver decodes it; the first that does not ends the comparison.
    """
    frames = iter(frames)
    start = next(frames, None)
    if start is None or not np.array_equal(start.xy, state.poses[:, :2]):
        return Following(0, "the start differs: another scenario, robot count or seed?")
    steps = 0
    for frame in frames:
        state.advance()
        if state.world.stamp_ns != frame.stamp_ns or state.world.names != frame.names:
            return Following(steps, f"step {steps + 1}: the recorded frame has another stamp "
                                    f"or roster")
        off = np.abs(state.poses[:, :2] - frame.xy).max(axis=1)
        turned = np.abs(transported_yaw(state.poses[:, 2]) - frame.yaw)
        if off.any() or turned.any():
            moved = int(((off > 0) | (turned > 0)).sum())
            return Following(steps, f"step {steps + 1}: {moved} of {off.size} robots off, by "
                                    f"up to {off.max():.3g} m and {turned.max():.3g} rad")
        steps += 1
    return Following(steps, None)


def start(scenario: Scenario, robot_overrides: dict | None = None,
          poses: np.ndarray | None = None) -> HeadlessRun:
    """A run at step 0: robots spread by the scenario's placement (or at ``poses``)."""
    world = World(scenario, poses)
    params = robot_params_for(scenario, **(robot_overrides or {}))
    cores = {name: RobotCore(dataclasses.replace(params, seed=robot_seed(scenario, index)))
             for index, name in enumerate(world.names)}
    return HeadlessRun(world, cores)


def run(scenario: Scenario, steps: int, robot_overrides: dict | None = None,
        report_every: int = 0, poses: np.ndarray | None = None) -> HeadlessRun:
    """Run ``steps`` steps; print metrics every ``report_every`` steps if > 0."""
    state = start(scenario, robot_overrides, poses)
    began = time.perf_counter()
    for _ in range(steps):
        state.advance()
        if report_every and state.step % report_every == 0:
            m = state.metrics()
            state.history.append(m)
            rate = state.step / (time.perf_counter() - began)
            print(f"step {state.step:5d} t={state.time:6.1f}s within5={m['within5']:.2f} "
                  f"within1={m['within1']:.2f} nn={m['nn_mean']:.3f}±{m['nn_std']:.3f} "
                  f"coord={m['coordination_mean']:.2f} holes={m['holes']} "
                  f"comp={m['components']} wall={m['wall_row_mean']} "
                  f"mind={m['min_distance']:.2f} contacts={state.contacts} ({rate:.0f} st/s)",
                  flush=True)
    return state
