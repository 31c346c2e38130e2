"""Every robot process subscribes to nothing but its own topics, not even /clock (graph
introspection from a super-client, as a user's `ros2 node info` would see it)."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from swarm_cli.procs import ProcessSet
from swarm_cli.run import PARAMS, RUNS  # noqa: F401  (paths of the workspace)
from swarm_msgs_py import dds

pytestmark = pytest.mark.integration

PROBE = """
import json, sys, time, rclpy
from rclpy.node import Node
rclpy.init()
node = Node("graph_probe", start_parameter_services=False)
wanted = set(sys.argv[1].split())
deadline = time.monotonic() + 90
seen = {}
while time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.2)
    found = {ns for name, ns in node.get_node_names_and_namespaces() if name == "robot"}
    if wanted <= found:
        for ns in sorted(wanted):
            seen[ns] = {
                "subscriptions": sorted(t for t, _ in
                    node.get_subscriber_names_and_types_by_node("robot", ns)),
                "publishers": sorted(t for t, _ in
                    node.get_publisher_names_and_types_by_node("robot", ns))}
        if all(s["subscriptions"] and s["publishers"] for s in seen.values()):
            break
print(json.dumps(seen))
node.destroy_node()
rclpy.try_shutdown()
"""


def test_robots_subscribe_only_to_their_own_topics(tmp_path, domain_id) -> None:
    config = dds.write_profiles(tmp_path / "dds", domain_id)
    env = {**dds.environment(config, "client"), "ROS_LOG_DIR": str(tmp_path / "ros")}
    procs = ProcessSet(tmp_path)
    robots = ["robot_0", "robot_1", "robot_2"]
    try:
        procs.start("discovery", ["-m", "swarm_world.discovery_server"],
                    {**dds.environment(config, "server"), "ROS_LOG_DIR": str(tmp_path / "ros")})
        for name in robots:
            procs.start_robot(name, ["--ros-args", "-r", f"__ns:=/{name}", "--params-file",
                                     str(PARAMS / "robot.yaml")], env)
        time.sleep(1.0)
        probe = subprocess.run(
            [sys.executable, "-c", PROBE, " ".join(f"/{r}" for r in robots)],
            env={**dds.environment(config, "super_client"), "ROS_LOG_DIR": str(tmp_path / "ros")},
            capture_output=True, text=True, timeout=180)
    finally:
        codes = procs.stop(grace=5.0)
    assert probe.returncode == 0, probe.stderr
    graph = json.loads(probe.stdout.strip().splitlines()[-1])
    assert sorted(graph) == [f"/{r}" for r in robots]
    for name in robots:
        # No /clock: the robot does not run on sim time (docs/interfaces.md, "Time").
        assert graph[f"/{name}"]["subscriptions"] == sorted(
            [f"/{name}/border", f"/{name}/detections"])
        publishers = set(graph[f"/{name}"]["publishers"])
        assert {f"/{name}/cmd_vel", f"/{name}/neighbours"} <= publishers
        assert all(t.startswith(f"/{name}/") or t in ("/rosout", "/parameter_events")
                   for t in publishers)
    assert all(code is not None for code in codes.values())
