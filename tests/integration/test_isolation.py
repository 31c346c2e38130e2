"""Two swarms at once on one machine, each with the domain it reserved for itself: neither
sees the other's robots."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from swarm_msgs_py import dds

from .live import LiveRun, logs_with_tracebacks

pytestmark = pytest.mark.integration

# Counts, as a super-client of one swarm sees its graph, the robot nodes and the publishers of
# /robot_0/cmd_vel (names repeat between swarms: a robot of the other swarm would show up as a
# second /robot_0/robot).
PROBE = """
import json, sys, time, rclpy
from rclpy.node import Node
rclpy.init()
node = Node("isolation_probe", start_parameter_services=False)
expected = int(sys.argv[1])
deadline = time.monotonic() + 60
robots = []
while time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.2)
    robots = sorted(ns for name, ns in node.get_node_names_and_namespaces() if name == "robot")
    if len(robots) >= expected:
        break
time.sleep(3.0)  # would anyone else turn up?
for _ in range(10):
    rclpy.spin_once(node, timeout_sec=0.1)
robots = sorted(ns for name, ns in node.get_node_names_and_namespaces() if name == "robot")
worlds = [ns for name, ns in node.get_node_names_and_namespaces() if name == "world"]
print(json.dumps({"robots": robots, "worlds": worlds,
                  "cmd_vel_publishers": node.count_publishers("/robot_0/cmd_vel")}))
node.destroy_node()
rclpy.try_shutdown()
"""


def _graph(run: LiveRun, expected: int) -> dict:
    info = run.info()
    config = dds.DdsConfig(info["domain_id"], info["server_port"], run.run_dir / "dds")
    env = {**dds.environment(config, "super_client"), "ROS_LOG_DIR": str(run.run_dir / "probe")}
    probe = subprocess.run([sys.executable, "-c", PROBE, str(expected)], env=env,
                           capture_output=True, text=True, timeout=120)
    assert probe.returncode == 0, probe.stderr
    return json.loads(probe.stdout.strip().splitlines()[-1])


def _held(domain: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind(("127.0.0.1", dds.DOMAIN_GUARD_BASE + domain))
        except OSError:
            return True
    return False


def test_two_swarms_at_once_stay_apart(tmp_path, domain_id) -> None:
    # No --domain-id: each picks and reserves its own (never this test session's either).
    first = LiveRun(tmp_path / "a", "--robots", "3", "--no-stop", "--max-time", "600",
                    "--seed", "7")
    second = LiveRun(tmp_path / "b", "--robots", "5", "--no-stop", "--max-time", "600",
                     "--seed", "8")
    try:
        first.wait_stepping()
        second.wait_stepping()
        domains = first.info()["domain_id"], second.info()["domain_id"]
        assert domains[0] != domains[1] and domain_id not in domains
        assert _held(domains[0]) and _held(domains[1])  # reserved while they run
        graphs = _graph(first, 3), _graph(second, 5)
        for run in (first, second):
            os.kill(run.process.pid, signal.SIGINT)
        for run in (first, second):
            run.finish(120)
    finally:
        first.close()
        second.close()
    assert graphs[0] == {"robots": [f"/robot_{k}" for k in range(3)], "worlds": ["/"],
                         "cmd_vel_publishers": 1}, graphs[0]
    assert graphs[1] == {"robots": [f"/robot_{k}" for k in range(5)], "worlds": ["/"],
                         "cmd_vel_publishers": 1}, graphs[1]
    for run, robots in ((first, 3), (second, 5)):
        assert run.process.returncode == 0, run.output[-2000:]
        summary = json.loads((run.run_dir / "summary.json").read_text())
        assert summary["metrics"]["robots"] == robots  # its world's ground truth: its own only
        assert f"all {robots} robots discovered" in (run.run_dir / "logs" / "world.log").read_text()
        assert logs_with_tracebacks(run.run_dir) == []
    time.sleep(0.5)
    assert not _held(domains[0]) and not _held(domains[1])  # released with the runs
