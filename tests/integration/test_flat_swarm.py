"""End to end: the world and ten robot processes, 10% range noise, filter on, lockstep, on a
flat wall; the bag is read back with an independent reader (rosbags)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

pytestmark = pytest.mark.integration

ROBOTS = 10


@pytest.fixture(scope="module")
def flat_run(tmp_path_factory, domain_id, swarm_cli):
    run_dir = tmp_path_factory.mktemp("flat") / "run"
    result = swarm_cli("run", "--scenario", "flat", "--robots", str(ROBOTS), "--seed", "4",
                       "--max-time", "150", "--run-dir", str(run_dir), "--domain-id",
                       str(domain_id))
    return run_dir, result


def test_the_run_finishes_cleanly_and_leaves_its_folder(flat_run) -> None:
    run_dir, result = flat_run
    assert result.returncode == 0, result.stdout[-3000:]
    for name in ("summary.json", "final.png", "bag/metadata.yaml", "ros2_env.sh",
                 "params/robot.yaml", "params/world.yaml", "dds/client.xml"):
        assert (run_dir / name).exists(), name
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["unclean_exits"] == {}
    assert summary["restarts"] == 0
    assert "Traceback" not in result.stdout


def test_the_swarm_reaches_the_lattice(flat_run) -> None:
    run_dir, _ = flat_run
    m = json.loads((run_dir / "summary.json").read_text())["metrics"]
    assert m["robots"] == ROBOTS
    assert m["within5"] >= 0.9
    assert abs(m["nn_mean"] - 1.0) < 0.03
    assert m["components"] == 1
    assert m["outside_free_space"] == 0
    assert m["contacts"] == 0
    assert m["min_distance_run"] > 0.2  # discs (radius 0.1 d_u) never touched


def test_the_bag_reads_back_with_an_independent_reader(flat_run) -> None:
    run_dir, _ = flat_run
    with AnyReader([run_dir / "bag"]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics["/swarm/ground_truth"] == "geometry_msgs/msg/PoseArray"
        assert topics["/clock"] == "rosgraph_msgs/msg/Clock"
        assert topics["/robot_0/detections"] == "geometry_msgs/msg/PoseArray"
        assert topics["/robot_0/cmd_vel"] == "geometry_msgs/msg/Twist"
        assert topics["/swarm/events"] == "diagnostic_msgs/msg/DiagnosticArray"
        counts = {c.topic: c.msgcount for c in reader.connections}
        steps = counts["/clock"]
        assert steps > 100
        assert counts["/swarm/ground_truth"] == steps
        # Lockstep: every robot got every step's readings and answered each of them (the last
        # clock and ground truth are the final state, which nobody is asked about).
        for k in range(ROBOTS):
            assert counts[f"/robot_{k}/detections"] == steps - 1
            assert counts[f"/robot_{k}/cmd_vel"] == steps - 1
            assert counts[f"/robot_{k}/neighbours"] == steps - 1
        last_truth = None
        connections = [c for c in reader.connections
                       if c.topic in ("/swarm/ground_truth", "/robot_3/detections")]
        for connection, _, raw in reader.messages(connections=connections):
            message = reader.deserialize(raw, connection.msgtype)
            if connection.topic == "/robot_3/detections":
                assert message.header.frame_id == "robot_3/base_link"
                ranges = [math.hypot(p.position.x, p.position.y) for p in message.poses]
                assert all(r < 2.5 * 1.5 for r in ranges)
            else:
                assert message.header.frame_id == "world"
                last_truth = message
    xy = np.array([[p.position.x, p.position.y] for p in last_truth.poses])
    assert xy.shape == (ROBOTS, 2)
    assert xy[:, 1].min() > 0.1  # above the wall at y = 0
