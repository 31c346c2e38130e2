"""The world core and N robot cores in one process, without ROS: for tests, tuning and studies.

This runs exactly the code the nodes run (sensing, kinematics, each robot's ``RobotCore``) in
lockstep, so what it shows is what the ROS swarm does for the same seed, minus the transport.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from swarm_robot.core.robot import RobotCore, RobotParams
from swarm_world.core import metrics
from swarm_world.core.geometry import FreeSpace
from swarm_world.core.kinematics import clamp_commands, step_bodies
from swarm_world.core.placement import spread
from swarm_world.core.scenario import Scenario
from swarm_world.core.sensing import NoiseModel, sense_border, sense_robots


def robot_params_for(scenario: Scenario, **overrides: object) -> RobotParams:
    """The robot parameters a scenario implies (what the orchestrator passes to robot nodes)."""
    values: dict[str, object] = dict(
        spacing=scenario.spacing, sensing_radius=scenario.sensing.radius,
        range_noise=max(scenario.sensing.range_noise, 1e-3),
        bearing_noise=max(scenario.sensing.bearing_noise, 1e-3),
        max_speed=scenario.body.max_speed, max_turn_rate=scenario.body.max_turn_rate)
    values.update(overrides)
    return RobotParams(**values)


@dataclass
class HeadlessRun:
    """State and history of a headless run."""

    scenario: Scenario
    poses: np.ndarray
    cores: list[RobotCore]
    rng: np.random.Generator
    free_space: FreeSpace
    step: int = 0
    contacts: int = 0
    min_distance: float = float("inf")
    history: list[dict] = field(default_factory=list)
    last_results: list = field(default_factory=list)

    @property
    def time(self) -> float:
        return self.step * self.scenario.dt

    def advance(self) -> None:
        scenario = self.scenario
        noise = NoiseModel(scenario.sensing.range_noise, scenario.sensing.bearing_noise)
        stamp_ns = int(round(self.step * scenario.dt * 1e9))
        detections = sense_robots(self.poses, scenario.sensing.radius, noise, self.rng)
        borders = sense_border(self.poses, self.free_space, scenario.sensing.radius, noise,
                               self.rng)
        results = [core.step(stamp_ns, detections[i], *borders[i])
                   for i, core in enumerate(self.cores)]
        self.last_results = results
        commands = clamp_commands(np.array([[r.u, r.omega] for r in results]),
                                  scenario.body.max_speed, scenario.body.max_turn_rate)
        outcome = step_bodies(self.poses, commands, scenario.dt, self.free_space,
                              scenario.body.radius)
        self.contacts += len(outcome.contact_pairs)
        self.poses = outcome.poses
        self.min_distance = min(self.min_distance,
                                metrics.min_pairwise_distance(self.poses[:, :2]))
        self.step += 1

    def metrics(self) -> dict:
        scenario = self.scenario
        values = metrics.compute_metrics(self.poses[:, :2], scenario.spacing,
                                         scenario.sensing.radius, scenario.free_space,
                                         scenario.body.radius)
        values["contacts"] = self.contacts
        values["min_distance_run"] = self.min_distance / scenario.spacing
        values["time"] = self.time
        return values


def start(scenario: Scenario, robot_overrides: dict | None = None,
          poses: np.ndarray | None = None) -> HeadlessRun:
    """A run at step 0: robots spread by the scenario's placement (or at ``poses``)."""
    rng = np.random.default_rng(scenario.seed)
    free_space = FreeSpace(scenario.free_space)
    if poses is None:
        poses = spread(scenario.robots, scenario.initial_region(), free_space,
                       scenario.min_separation, scenario.body.radius, rng)
    params = robot_params_for(scenario, **(robot_overrides or {}))
    cores = [RobotCore(dataclasses.replace(params, seed=scenario.seed * 100_003 + index))
             for index in range(poses.shape[0])]
    return HeadlessRun(scenario, np.asarray(poses, dtype=float), cores, rng, free_space)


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
