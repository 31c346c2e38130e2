"""The orchestrator's own ROS node: it watches the world's status and events, and sends requests.

It lives in the orchestrator process (one more DDS client), subscribes to ``/diagnostics``,
``/swarm/events`` and the ground truth (to pick which robots fail), and publishes kill/spawn
requests. It never touches a robot's topics.
"""

from __future__ import annotations

import os

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String, UInt32

from swarm_msgs_py import convert, messages, names, qos


class Supervisor:
    """A private rclpy context with one node; the caller drives it with :meth:`spin_once`."""

    def __init__(self, env: dict[str, str], watch_truth: bool = False) -> None:
        # The DDS environment is read when the context starts: set it for this process first.
        os.environ.update(env)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(names.SUPERVISOR_NODE, context=self.context,
                         start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.status: dict[str, str] = {}
        self.events: list[messages.SwarmEvent] = []
        self.node.create_subscription(DiagnosticArray, names.STATUS_TOPIC, self._on_status,
                                      qos.STATUS_QOS)
        self.node.create_subscription(DiagnosticArray, names.EVENTS_TOPIC, self._on_events,
                                      qos.EVENTS_QOS)
        self.roster: list[str] = []
        self.truth: tuple[list[str], np.ndarray] | None = None
        if watch_truth:
            self.node.create_subscription(DiagnosticArray, names.ROSTER_TOPIC, self._on_roster,
                                          qos.LATCHED_QOS)
            self.node.create_subscription(PoseArray, names.GROUND_TRUTH_TOPIC, self._on_truth,
                                          qos.GROUND_TRUTH_QOS, raw=True)
        self.kill_pub = self.node.create_publisher(String, names.KILL_TOPIC, qos.REQUEST_QOS)
        self.spawn_pub = self.node.create_publisher(UInt32, names.SPAWN_TOPIC, qos.REQUEST_QOS)
        self.host_link_pub = self.node.create_publisher(String, names.HOST_LINK_TOPIC,
                                                        qos.REQUEST_QOS)

    def _on_status(self, array: DiagnosticArray) -> None:
        status = messages.parse_status(array)
        if status is not None:
            self.status = status

    def _on_roster(self, array: DiagnosticArray) -> None:
        self.roster = messages.parse_roster(array)

    def _on_truth(self, data: bytes) -> None:
        truth = convert.decode_pose_array(data, names.GROUND_TRUTH_TOPIC)
        if len(self.roster) == truth.positions.shape[0]:
            self.truth = (list(self.roster), truth.xy.copy())

    def _on_events(self, array: DiagnosticArray) -> None:
        self.events.extend(messages.parse_events(array))

    def spin_once(self, timeout: float) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def take_events(self) -> list[messages.SwarmEvent]:
        events, self.events = self.events, []
        return events

    def request_kill(self, robots: list[str]) -> None:
        self.kill_pub.publish(String(data=" ".join(robots)))

    def request_spawn(self, count: int) -> None:
        self.spawn_pub.publish(UInt32(data=count))

    def report_host_link(self, kind: str, host: str, robots: list[str]) -> None:
        """Tell the world a test host's link was cut or restored (it records the event)."""
        self.host_link_pub.publish(String(data=messages.host_link_request(kind, host, robots)))

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
