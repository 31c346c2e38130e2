"""A robot process that accounts for its own CPU: where a robot's step goes under ROS.

``scripts/swarm run --robot-kind timed`` (hidden, for benchmarks) starts the ordinary robot
node (``swarm_robot.robot_node``) with timers wrapped round its parts (``timed-echo``: the echo
robot of the transport floor, ``swarm_robot.echo_node``), and at the end each prints one line
to its log (``logs/robot_<i>.log``)::

    cpu split: {"steps": 180, "process_ms": 2.52, "main_ms": 2.36, ...}

All figures are CPU milliseconds per step, over the steps after the first ``_SKIP`` (the
start-up ones), up to the last step the robot computed (not its shutdown):

* ``process_ms``: the whole process (every thread: rclpy's, Fast DDS's), from ``os.times``;
* ``main_ms``: the main thread, the one that runs the executor and the callbacks;
* ``callbacks_ms``: inside the two subscription callbacks, of which ``core_ms`` is
  ``RobotCore.step``, ``read_ms`` decoding and checking the two readings, ``publish_ms`` the two
  ``Publisher.publish`` calls, ``watchdog_ms`` re-arming the watchdog, ``encode_ms`` encoding
  the answer;
* ``main_ms - callbacks_ms`` is then rclpy's executor (waiting sets, taking messages) and
  ``process_ms - main_ms`` the middleware's threads.

``summarize(run_dir)`` averages the lines of a run's logs. The timers cost about a
microsecond each, a few per step. The robot's arithmetic is untouched: a timed run computes
exactly what an untimed one does.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

_SKIP = 20  # steps before the accounting starts
_PREFIX = "cpu split: "
# The parts inside the two callbacks (the module docstring says what each holds), and every
# timed part: the callbacks as a whole, then those.
CALLBACK_PARTS = ("core", "read", "publish", "watchdog", "encode")
PARTS = ("callbacks", *CALLBACK_PARTS)


class _Account:
    """CPU seconds by part, and the clocks at the first counted and the last step."""

    def __init__(self) -> None:
        self.steps = 0
        self.parts = dict.fromkeys(PARTS, 0.0)
        self.start: tuple[os.times_result, float] | None = None
        self.last: tuple[os.times_result, float, int] | None = None

    def stepped(self) -> None:
        self.steps += 1
        now = (os.times(), time.thread_time())
        if self.steps == _SKIP:
            self.start = now
            self.parts = dict.fromkeys(PARTS, 0.0)
        self.last = (*now, self.steps)

    def summary(self) -> dict[str, float] | None:
        if self.start is None or self.last is None or self.last[2] <= _SKIP:
            return None
        (times0, main0), (times1, main1, last) = self.start, self.last
        steps = last - _SKIP
        per_step = 1e3 / steps
        process = (times1.user + times1.system) - (times0.user + times0.system)
        split = {"steps": steps, "process_ms": process * per_step,
                 "main_ms": (main1 - main0) * per_step}
        split.update({f"{part}_ms": seconds * per_step for part, seconds in self.parts.items()})
        return {key: round(value, 4) for key, value in split.items()}


def _timed(function, account: _Account, part: str, after=None):
    def wrapper(*args, **kwargs):
        start = time.thread_time()
        try:
            return function(*args, **kwargs)
        finally:
            account.parts[part] += time.thread_time() - start
            if after is not None:
                after()
    return wrapper


def _time_transport(account: _Account) -> None:
    """Timers on what a robot and an echo robot both do: publish and encode the answer."""
    import rclpy.publisher

    from swarm_msgs_py import convert

    rclpy.publisher.Publisher.publish = _timed(rclpy.publisher.Publisher.publish, account,
                                               "publish")
    for name in ("encode_twist", "encode_pose_array"):
        setattr(convert, name, _timed(getattr(convert, name), account, "encode"))


def _run(node_main, account: _Account, argv: list[str] | None) -> int:
    try:
        return node_main(argv)
    finally:
        split = account.summary()
        if split is not None:
            print(_PREFIX + json.dumps(split), flush=True)


def main(argv: list[str] | None = None) -> int:
    """Run one robot node with its parts timed; print the split when it ends."""
    from swarm_robot import robot_node
    from swarm_robot.core.robot import RobotCore

    account = _Account()
    RobotCore.step = _timed(RobotCore.step, account, "core", after=account.stepped)
    for name in ("on_border", "on_detections"):
        setattr(robot_node.RobotNode, name,
                _timed(getattr(robot_node.RobotNode, name), account, "callbacks"))
    robot_node.RobotNode._read = _timed(robot_node.RobotNode._read, account, "read")
    robot_node.RobotNode._heard_world = _timed(robot_node.RobotNode._heard_world, account,
                                               "watchdog")
    _time_transport(account)
    return _run(robot_node.main, account, argv)


def main_echo(argv: list[str] | None = None) -> int:
    """Run one echo robot (the transport floor's) with the same accounting: a step is one
    answered ``detections`` message; it has no core, readings or watchdog."""
    from swarm_robot import echo_node

    account = _Account()
    echo_node.EchoNode.on_detections = _timed(echo_node.EchoNode.on_detections, account,
                                              "callbacks", after=account.stepped)
    _time_transport(account)
    return _run(echo_node.main, account, argv)


def summarize(run_dir: Path) -> dict[str, float]:
    """Mean of every robot's split in ``run_dir/logs`` (and how many robots gave one)."""
    splits = []
    for log in sorted((Path(run_dir) / "logs").glob("robot*.log")):
        for line in log.read_text(errors="replace").splitlines():
            if line.startswith(_PREFIX):
                splits.append(json.loads(line[len(_PREFIX):]))
    if not splits:
        raise ValueError(f"{run_dir}: no robot log holds a '{_PREFIX.strip()}' line "
                         f"(was it run with --robot-kind timed?)")
    keys = splits[0].keys()
    mean = {key: sum(split[key] for split in splits) / len(splits) for key in keys}
    mean["robots"] = len(splits)
    return mean
