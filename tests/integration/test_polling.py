"""A polled subscription (``swarm_msgs_py.polling``, what the world's cmd_vel readers are): the
executor never runs it, however many messages arrive, and a take gets the newest one (history
of one, ``qos.COMMAND_QOS``) with the time this process received it, then nothing."""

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
first = polling.take(subscription)
second = polling.take(subscription)
print(json.dumps({"matched": subscription.get_publisher_count(),
                  "first": None if first is None else convert.decode_twist(first[0], "t"),
                  "received_ns": None if first is None else first[1],
                  "before": before, "after": time.time_ns(), "second": second}))
node.destroy_node()
rclpy.try_shutdown()
"""


def test_a_polled_subscription_keeps_the_newest_and_never_runs(tmp_path, domain_id) -> None:
    # One participant alone (a SERVER needs no other to match its own endpoints).
    config = dds.write_profiles(tmp_path, domain_id)
    env = {**dds.environment(config, "server"), "ROS_LOG_DIR": str(tmp_path / "ros")}
    report = run_child_report(_CHILD, env, timeout=90)
    assert report["matched"] == 1, report
    assert report["first"] == [199.0, 0.0], report  # the newest; the 199 before it are gone
    assert report["before"] <= report["received_ns"] <= report["after"], report
    assert report["second"] is None, report
