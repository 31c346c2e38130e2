"""`scripts/swarm replay` publishes what a bag recorded, in order and with the recorded spacing;
`scripts/swarm topics` sees a replay and echoes it; Ctrl-C ends a replay cleanly."""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from swarm_cli.procs import ProcessSet
from swarm_msgs_py import convert, dds, messages, names
from swarm_world.bag import BagWriter, QoSDescription

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[2]
SWARM = REPO / "scripts" / "swarm"
# Irregular on purpose: a replay that ignored the timing (one burst) or paced evenly would fail.
TIMES_S = [0.0, 0.3, 0.4, 0.9, 1.0, 1.6, 2.2]
GAP_TOLERANCE_S = 0.3  # generous: a loaded 2-core machine
CLOCK_HZ = 20.0

SUBSCRIBER = """
import json, sys, time, rclpy
from rclpy.node import Node
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from rosgraph_msgs.msg import Clock
from swarm_msgs_py import convert, names, qos
expected = int(sys.argv[1])
rclpy.init()
node = Node("replay_probe", start_parameter_services=False)
truth, clocks, rosters = [], [], []
node.create_subscription(PoseArray, names.GROUND_TRUTH_TOPIC, lambda d: truth.append(
    (time.monotonic(), convert.decode_pose_array(d).stamp_ns)), qos.GROUND_TRUTH_QOS, raw=True)
node.create_subscription(Clock, names.CLOCK_TOPIC, lambda m: clocks.append(
    m.clock.sec * 10**9 + m.clock.nanosec), qos.CLOCK_QOS)
node.create_subscription(DiagnosticArray, names.ROSTER_TOPIC, lambda m: rosters.append(
    [s.name for s in m.status]), qos.LATCHED_QOS)
print("ready", flush=True)
deadline = time.monotonic() + 90
while time.monotonic() < deadline and len(truth) < expected:
    rclpy.spin_once(node, timeout_sec=0.1)
end = time.monotonic() + 0.5
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.1)
print(json.dumps({"truth": truth, "clocks": clocks, "rosters": rosters}), flush=True)
node.destroy_node()
rclpy.try_shutdown()
"""


def _write_bag(folder: Path, times_s: list[float]) -> Path:
    """Roster (latched, at 0), then /clock and ground truth at the given sim times."""
    with BagWriter(folder) as bag:
        bag.add_topic(names.CLOCK_TOPIC, "rosgraph_msgs/msg/Clock",
                      QoSDescription("best_effort", "volatile", 1))
        bag.add_topic(names.ROSTER_TOPIC, "diagnostic_msgs/msg/DiagnosticArray",
                      QoSDescription("reliable", "transient_local", 1))
        bag.add_topic(names.GROUND_TRUTH_TOPIC, "geometry_msgs/msg/PoseArray")
        bag.write(names.ROSTER_TOPIC, 0,
                  serialize_message(messages.roster_message(0, ["robot_0", "robot_1"])))
        for k, t in enumerate(times_s):
            stamp = convert.seconds_to_ns(t)
            bag.write(names.CLOCK_TOPIC, stamp, convert.encode_clock(stamp))
            bag.write(names.GROUND_TRUTH_TOPIC, stamp, convert.encode_pose_array(
                stamp, names.WORLD_FRAME, np.array([[k, 0.0], [k, 1.0]]), np.zeros(2)))
    return folder


def _swarm(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    process = subprocess.Popen([sys.executable, str(SWARM), *args], cwd=REPO, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               start_new_session=True)
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        output, _ = process.communicate(timeout=30)
        pytest.fail(f"scripts/swarm {' '.join(args)} did not finish in {timeout} s:\n{output}")
    return subprocess.CompletedProcess(process.args, process.returncode, output, "")


def _reap(process: subprocess.Popen) -> None:
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    process.wait(30)


@pytest.mark.parametrize("clock", ["recorded", "synthesized"])
def test_replay_keeps_order_spacing_clock_and_latched_state(tmp_path, domain_id, clock) -> None:
    bag = _write_bag(tmp_path / "bag", TIMES_S)
    run = tmp_path / "run"  # a run folder whose DDS the replay joins (as --join RUN does)
    config = dds.write_profiles(run / "dds", domain_id)
    (run / "run.json").write_text(json.dumps({"domain_id": domain_id,
                                              "server_port": config.server_port}))
    env = {**dds.environment(config, "client"), "ROS_LOG_DIR": str(tmp_path / "ros")}
    procs = ProcessSet(run)
    subscriber = None
    try:
        procs.start("discovery", ["-m", "swarm_world.discovery_server"],
                    {**dds.environment(config, "server"), "ROS_LOG_DIR": str(tmp_path / "ros")})
        subscriber = subprocess.Popen([sys.executable, "-c", SUBSCRIBER, str(len(TIMES_S))],
                                      env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True, start_new_session=True)
        assert subscriber.stdout.readline().strip() == "ready", subscriber.stderr.read()
        extra = ["--clock-hz", str(CLOCK_HZ)] if clock == "synthesized" else []
        played = _swarm("replay", str(bag), "--join", str(run), "--delay", "3", *extra)
        assert played.returncode == 0, played.stdout
        output, errors = subscriber.communicate(timeout=120)
    finally:
        if subscriber is not None:
            _reap(subscriber)
        procs.stop(grace=5.0)
    assert subscriber.returncode == 0, errors
    got = json.loads(output.strip().splitlines()[-1])
    stamps = [stamp for _, stamp in got["truth"]]
    assert stamps == [convert.seconds_to_ns(t) for t in TIMES_S], "missing or out of order"
    arrivals = np.array([wall for wall, _ in got["truth"]])
    gaps, recorded = np.diff(arrivals), np.diff(TIMES_S)
    assert np.all(np.abs(gaps - recorded) < GAP_TOLERANCE_S), (gaps, recorded)
    assert abs((arrivals[-1] - arrivals[0]) - TIMES_S[-1]) < GAP_TOLERANCE_S
    clocks = got["clocks"]
    if clock == "recorded":  # the recorded /clock (best effort) came along, recorded stamps
        assert len(clocks) >= len(TIMES_S) // 2
        assert set(clocks) <= {convert.seconds_to_ns(t) for t in TIMES_S}
    else:  # ~CLOCK_HZ ticks of the playback position, increasing, inside the bag's span
        expected = CLOCK_HZ * TIMES_S[-1]
        assert 0.5 * expected <= len(clocks) <= 1.5 * expected + 2, len(clocks)
        assert clocks == sorted(clocks) and clocks[0] >= 0
        assert clocks[-1] <= convert.seconds_to_ns(TIMES_S[-1] + GAP_TOLERANCE_S)
    assert got["rosters"] and got["rosters"][-1] == ["robot_0", "robot_1"]


def _lines(process: subprocess.Popen) -> queue.Queue:
    lines: queue.Queue = queue.Queue()

    def pump() -> None:
        for line in process.stdout:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    return lines


def test_topics_sees_a_looping_replay_and_ctrl_c_ends_it(tmp_path, domain_id) -> None:
    bag = _write_bag(tmp_path / "bag", [k * 0.1 for k in range(30)])  # 10 Hz for 3 s
    out = tmp_path / "replay"
    replay = subprocess.Popen([sys.executable, str(SWARM), "replay", str(bag), "--loop",
                               "--out", str(out), "--domain-id", str(domain_id),
                               "--delay", "0"], cwd=REPO, text=True, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, start_new_session=True)
    seen: list[str] = []
    try:
        lines = _lines(replay)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not any("look in:" in s for s in seen):
            try:
                line = lines.get(timeout=1.0)
            except queue.Empty:
                continue
            assert line is not None, "".join(seen)
            seen.append(line)
        assert (out / "run.json").exists() and (out / "ros2_env.sh").exists(), "".join(seen)

        listed = _swarm("topics", "--run-dir", str(out), "--window", "3")
        assert listed.returncode == 0, listed.stdout
        row = next(line.split() for line in listed.stdout.splitlines()
                   if line.startswith(names.GROUND_TRUTH_TOPIC + " "))
        assert row[1:4] == ["geometry_msgs/msg/PoseArray", "1", "0"], listed.stdout
        assert row[5] == "Hz" and 5.0 < float(row[4]) < 15.0, listed.stdout  # recorded: 10 Hz

        echoed = _swarm("topics", "--run-dir", str(out), "--echo", names.GROUND_TRUTH_TOPIC,
                        "--once")
        assert echoed.returncode == 0, echoed.stdout
        assert "frame_id: world" in echoed.stdout and echoed.stdout.rstrip().endswith("---")

        missing = _swarm("topics", "--run-dir", str(out), "--echo", "/nothing", "--wait", "2")
        assert missing.returncode == 2 and "no publisher of /nothing" in missing.stdout

        os.killpg(replay.pid, signal.SIGINT)
        code = replay.wait(60)
    finally:
        _reap(replay)
    while (line := lines.get(timeout=10)) is not None:
        seen.append(line)
    text = "".join(seen)
    assert code == 0, text
    assert "Traceback" not in text and "stopped (SIGINT)" in text, text
    assert json.loads((out / "pids.json").read_text()) == {}  # its discovery server is ended
