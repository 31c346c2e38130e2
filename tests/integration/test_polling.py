"""A polled subscription (``swarm_msgs_py.polling``, what the world's cmd_vel readers are): the
executor never runs it, however many messages arrive; it keeps the newest four
(``qos.COMMAND_QOS``), and takes get them oldest first, each with when it was written and
received, then nothing."""

from __future__ import annotations

import pytest

from swarm_msgs_py import dds

from .conftest import run_child_report

pytestmark = pytest.mark.integration

# Runs in the child: one node publishes 200 commands to its own polled subscription while an
# executor spins the node; then the child takes from the subscription.
_CHILD = r"""
import json, time
import rclpy
from geometry_msgs.msg import Twist
from rclpy.executors import SingleThreadedExecutor
from swarm_msgs_py import convert, polling, qos

rclpy.init()
node = rclpy.create_node("polling_probe", start_parameter_services=False)
subscription = node.create_subscription(Twist, "/robot_0/cmd_vel", polling.never_called,
                                        qos.COMMAND_QOS, raw=True,
                                        callback_group=polling.PolledGroup())
publisher = node.create_publisher(Twist, "/robot_0/cmd_vel", qos.LOCKSTEP_QOS)
executor = SingleThreadedExecutor()
executor.add_node(node)
deadline = time.monotonic() + 20
while subscription.get_publisher_count() == 0 and time.monotonic() < deadline:
    executor.spin_once(timeout_sec=0.05)
before = time.time_ns()
for i in range(200):
    publisher.publish(convert.encode_twist(float(i), 0.0))
    executor.spin_once(timeout_sec=0)  # a callback run here would raise (never_called)
end = time.monotonic() + 0.5
while time.monotonic() < end:
    executor.spin_once(timeout_sec=0.05)
taken = [polling.take(subscription) for _ in range(5)]
kept = [t for t in taken if t is not None]
print(json.dumps({"matched": subscription.get_publisher_count(),
                  "commands": [convert.decode_twist(t.message, "t")[0] for t in kept],
                  "written_ns": [t.source_ns for t in kept],
                  "received_ns": [t.received_ns for t in kept],
                  "before": before, "after": time.time_ns(), "then_empty": taken[-1] is None}))
node.destroy_node()
rclpy.try_shutdown()
"""


def test_a_polled_subscription_keeps_the_newest_four_and_never_runs(tmp_path, domain_id) -> None:
    # One participant alone (a SERVER needs no other to match its own endpoints).
    config = dds.write_profiles(tmp_path, domain_id)
    env = {**dds.environment(config, "server"), "ROS_LOG_DIR": str(tmp_path / "ros")}
    report = run_child_report(_CHILD, env, timeout=90)
    assert report["matched"] == 1, report
    assert report["commands"] == [196.0, 197.0, 198.0, 199.0], report  # the newest four
    written, received = report["written_ns"], report["received_ns"]
    assert written == sorted(written) and received == sorted(received), report
    assert all(report["before"] <= w <= r <= report["after"] for w, r in zip(written, received))
    assert report["then_empty"], report
