"""One robot: a thin ROS adapter around :class:`swarm_robot.core.robot.RobotCore`.

It subscribes to nothing but its own ``detections`` and ``border``, runs the core when both
readings of a step are in, and publishes
``cmd_vel`` (geometry_msgs/Twist) then ``neighbours`` (the two neighbours it chose, body frame,
stamped with the step: the world's lockstep waits for it).

Run as ``python -m swarm_robot.robot_node --ros-args -r __ns:=/robot_3 --params-file ...``
(what ``scripts/swarm run`` does, from a fork server) or ``ros2 run swarm_robot robot``.
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np
from geometry_msgs.msg import PoseArray, Twist
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

from swarm_msgs_py import convert, names, qos, spin, validate
from swarm_msgs_py.errors import MessageError
from swarm_msgs_py.ratelimit import RateLimit
from swarm_robot.core.robot import LAW_SETTINGS, LAWS, RobotCore, RobotParams, law_settings
from swarm_robot.core.watchdog import SilenceDeadline

_DESCRIPTIONS = {
    "spacing": "desired lattice spacing d_u, m",
    "sensing_radius": "sensing boundary SB, m",
    "range_noise": "range sigma of the sensor, fraction of the range",
    "bearing_noise": "bearing sigma of the sensor, rad",
    "max_speed": "|u| limit, m/s",
    "max_turn_rate": "|omega| limit, rad/s",
    "law": f"interaction law: one of {', '.join(LAWS)}",
    "filtered": "Kalman-filter the detections (false: use each step's raw readings)",
    "adaptive_filter": "adapt the filter's process noise to the innovations",
    "gain": "speed gain toward the target, 1/s",
    "turn_gain": "turn-rate gain on the heading error, 1/s",
    "dead_band": "targets nearer than this (in d_u) count as reached",
    "safety_distance": "never move toward a neighbour nearer than this (in d_u)",
    "seed": "seed of the robot's own random choices",
}

# Readings of this many steps may wait for their partner before they are dropped.
_PENDING_STEPS = 8
# The most poses a reading may hold. A disc of radius SB = 2.5 d_u holds ~25 robots at d_u and
# one border pose per ring in range; a reading with far more is a bug or a rogue publisher, and
# the law's cost grows with its size.
_MOST_POSES = {names.DETECTIONS: 2000, names.BORDER: 256}
_WATCHDOG_DESCRIPTION = ("stop (publish a zero Twist) after this long without readings from the "
                         "world, wall s, or 3 times the longest recent gap between readings if "
                         "longer (a slow world is not a dead one); 0 disables")


def declare_robot_parameters(node: Node) -> RobotParams:
    """Declare every RobotParams field as a ROS parameter and read them back, validated.

    Each law's settings are parameters ``<law>.<setting>`` (``lattice.move_gain``), with the
    law's defaults; see the law's settings class for what each means.
    """
    values: dict[str, object] = {}
    for field in dataclasses.fields(RobotParams):
        if not field.init:
            continue
        if field.name in LAW_SETTINGS:
            block = {}
            for name, default in law_settings(field.name).items():
                descriptor = ParameterDescriptor(
                    description=f"{field.name} law setting (core/{field.name}_law.py: "
                                f"{LAW_SETTINGS[field.name].__name__}.{name})")
                node.declare_parameter(f"{field.name}.{name}", default, descriptor)
                block[name] = node.get_parameter(f"{field.name}.{name}").value
            values[field.name] = block
            continue
        descriptor = ParameterDescriptor(description=_DESCRIPTIONS.get(field.name, ""))
        node.declare_parameter(field.name, field.default, descriptor)
        values[field.name] = node.get_parameter(field.name).value
    return RobotParams(**values)


class RobotNode(Node):
    """Readings in, command and chosen neighbours out, one step at a time."""

    def __init__(self, namespace: str | None = None, seed: int | None = None,
                 start_parameter_services: bool = True) -> None:
        """``namespace`` and ``seed`` for several robots in one process (``swarm_robot.packed``);
        alone in its process a robot takes both from its command line."""
        # No use_sim_time: nothing here reads the node's clock. The step's time is the readings'
        # stamp (the world's sim time), the watchdog and the warning rate limit run on wall
        # time, and log stamps are wall time either way (rcutils). Sim time would only add a
        # /clock subscription, one executor wake-up per step (docs/interfaces.md, "Time").
        overrides = []
        if seed is not None:
            overrides.append(Parameter("seed", value=seed))
        super().__init__(names.ROBOT_NODE, namespace=namespace, parameter_overrides=overrides,
                         start_parameter_services=start_parameter_services)
        self.robot = names.robot_from_namespace(self.get_namespace())
        self.frame = names.base_link_frame(self.robot)
        self.params = declare_robot_parameters(self)
        self.core = RobotCore(self.params)
        self.declare_parameter("watchdog_timeout", 0.8,
                               ParameterDescriptor(description=_WATCHDOG_DESCRIPTION))
        self.watchdog_timeout = float(self.get_parameter("watchdog_timeout").value)
        if self.watchdog_timeout < 0:
            raise ValueError(f"watchdog_timeout must be >= 0 s, got {self.watchdog_timeout}")
        self._stopped_by_watchdog = False
        self._warnings = RateLimit(1.0)  # per topic: a bad reading is warned once a second
        self.dropped = 0  # readings dropped as bad
        self._borders: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._detections: dict[int, np.ndarray] = {}
        self._last_stamp = -1
        self._last_answer: tuple[bytes, bytes] = (b"", b"")  # (cmd_vel, neighbours) of it
        # Topic names as they appear in error lines, built once rather than per message.
        self._labels = {topic: f"{self.get_namespace()}/{topic}"
                        for topic in (names.BORDER, names.DETECTIONS)}
        self.cmd_pub = self.create_publisher(Twist, names.CMD_VEL, qos.LOCKSTEP_QOS,
                                            event_callbacks=qos.quiet_publisher_events())
        self.report_pub = self.create_publisher(PoseArray, names.NEIGHBOURS, qos.LOCKSTEP_QOS,
                                            event_callbacks=qos.quiet_publisher_events())
        self.create_subscription(PoseArray, names.BORDER, self.on_border, qos.LOCKSTEP_QOS,
                                 raw=True, event_callbacks=qos.quiet_subscription_events())
        self.create_subscription(PoseArray, names.DETECTIONS, self.on_detections,
                                 qos.LOCKSTEP_QOS, raw=True,
                                 event_callbacks=qos.quiet_subscription_events())
        self._watchdog_timer = None
        if self.watchdog_timeout > 0:
            # Wall time, not sim time: when the world is gone, sim time stops too. A one-shot
            # deadline rather than a poll: every good reading re-arms it (``reset``), so while
            # readings flow it never fires and costs the executor no wake-up (a 10 Hz poll was
            # ~4 wake-ups per step at 2.3 steps/s); it fires once, watchdog_timeout after the
            # last reading. Not started before the first reading (nothing to guard yet).
            # The deadline follows the world's pace (core/watchdog.py): a packed swarm of 1 000
            # steps every few seconds, and must not stop every robot on every step.
            # The timer keeps its period (a check every watchdog_timeout of silence); the
            # callback stops the robot only once the silence passes the deadline.
            self._silence = SilenceDeadline(self.watchdog_timeout)
            self._watchdog_timer = self.create_timer(
                self.watchdog_timeout, self._watchdog,
                clock=Clock(clock_type=ClockType.STEADY_TIME), autostart=False)
        self.get_logger().info(f"{self.robot} up: law {self.params.law}, "
                               f"{'filtered' if self.params.filtered else 'raw'} readings")

    def _read(self, data: bytes, topic: str):
        """Decode and check one reading; None (and a warning, at most once a second per topic)
        if it is bad: malformed, NaN or infinite, wrong frame, absurdly many or far points."""
        label = self._labels[topic]
        try:
            reading = validate.check_reading(data, self.frame, self.params.sensing_radius,
                                             _MOST_POSES[topic], label)
        except MessageError as error:
            self.dropped += 1
            held = self._warnings.allow(topic, time.monotonic())
            if held is not None:
                self.get_logger().warning(
                    f"dropped a reading: {error}" + (f" [{held} more dropped since the last "
                                                     f"warning]" if held else ""))
            return None
        self._heard_world()  # only a reading that keeps the contract proves the world is there
        return reading

    def _watchdog(self) -> None:
        """Stop once readings stop: the world died, or this robot's link to it is cut.

        The timer ticks every ``watchdog_timeout`` of silence (every good reading re-arms it,
        and it is not started before the first); a tick stops the robot once the silence has
        passed the pace-following deadline (core/watchdog.py), the first tick in a fast world.
        """
        now = time.monotonic()
        if not self._silence.passed(now):
            return  # a slow world, not a dead one: look again in watchdog_timeout
        silent = self._silence.silence(now)
        self._watchdog_timer.cancel()  # said once: the next reading re-arms it
        self._stopped_by_watchdog = True
        self.cmd_pub.publish(convert.encode_twist(0.0, 0.0))
        self.get_logger().warning(
            f"no readings from the world for {silent:.1f} s (world gone or link cut): "
            f"stopping")

    def _heard_world(self) -> None:
        if self._watchdog_timer is not None:
            # Heard before the timer is re-armed: both are CLOCK_MONOTONIC, so the timer's
            # first tick is never short of the floor deadline.
            self._silence.heard(time.monotonic())
            # Re-arm the deadline (and restart a cancelled timer): measured on Jazzy's rclpy,
            # a reset from a callback adds no executor wake-up.
            self._watchdog_timer.reset()
        if self._stopped_by_watchdog:
            self._stopped_by_watchdog = False
            self.get_logger().info("readings again: resuming")

    def on_border(self, data: bytes) -> None:
        reading = self._read(data, names.BORDER)
        if reading is not None:
            # The decoded arrays are this reading's own (decode copies out of the message
            # buffer), so they are kept as they are, without another copy.
            self._borders[reading.stamp_ns] = (reading.xy, reading.yaw)
            self._try_step(reading.stamp_ns)

    def on_detections(self, data: bytes) -> None:
        reading = self._read(data, names.DETECTIONS)
        if reading is not None:
            self._detections[reading.stamp_ns] = reading.xy
            self._try_step(reading.stamp_ns)

    def _try_step(self, stamp_ns: int) -> None:
        if stamp_ns not in self._borders or stamp_ns not in self._detections:
            self._prune()
            return
        feet, tangents = self._borders.pop(stamp_ns)
        detections = self._detections.pop(stamp_ns)
        if stamp_ns < self._last_stamp:
            return  # an old step: its answer is long gone
        if stamp_ns > self._last_stamp:
            self._last_stamp = stamp_ns
            result = self.core.step(stamp_ns, detections, feet, tangents)
            chosen = [p for p in (result.s1, result.s2) if p is not None]
            self._last_answer = (convert.encode_twist(result.u, result.omega),
                                 convert.encode_pose_array(stamp_ns, self.frame,
                                                           np.array(chosen).reshape(-1, 2)))
        # The same stamp again means the world did not get our answer (its reader matched
        # ours after we published): the same answer again; the law must not run twice.
        self.cmd_pub.publish(self._last_answer[0])
        self.report_pub.publish(self._last_answer[1])
        self._prune()

    def _prune(self) -> None:
        for pending in (self._borders, self._detections):
            if len(pending) > _PENDING_STEPS:  # rarely: no sort on every reading
                for stale in sorted(pending)[:-_PENDING_STEPS]:
                    del pending[stale]


def main(argv: list[str] | None = None) -> int:
    return spin.run_nodes(lambda: [RobotNode()], "robot", argv)


if __name__ == "__main__":
    sys.exit(main())
