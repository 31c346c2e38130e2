"""A rogue publisher floods /robot_0/cmd_vel with NaN, infinite and huge commands at thousands
of messages a second, and /robot_1/detections with malformed readings: the world keeps
stepping, follows safe commands only (no NaN pose, ever), counts and warns once a second, and
its memory stays bounded; robot_1 drops what is malformed and keeps answering. An absurd spawn
request is refused at once."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from swarm_cli import bagread, bench
from swarm_msgs_py import dds

from .live import LiveRun, logs_with_tracebacks

pytestmark = pytest.mark.integration

FLOOD_SECONDS = 12.0

ROGUE = r"""
import math, struct, sys, time
import numpy as np
import rclpy
from geometry_msgs.msg import PoseArray, Twist
from rclpy.node import Node
from std_msgs.msg import UInt32
from swarm_msgs_py import convert, qos

seconds, rate = float(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = Node("rogue", start_parameter_services=False)
commands = node.create_publisher(Twist, "/robot_0/cmd_vel", qos.LOCKSTEP_QOS)
readings = node.create_publisher(PoseArray, "/robot_1/detections", qos.LOCKSTEP_QOS)
bad_twists = [convert.encode_twist(math.nan, 0.0), convert.encode_twist(math.inf, -math.inf),
              convert.encode_twist(1e300, 1e9), convert.encode_twist(0.1, math.nan)]
frame = "robot_1/base_link"
bad_readings = [convert.encode_pose_array(0, frame, np.array([[math.nan, 1.0]])),
                convert.encode_pose_array(0, "world", np.array([[1.0, 1.0]])),
                convert.encode_pose_array(0, frame, np.zeros((5000, 2))),
                convert.encode_pose_array(0, frame, np.array([[1e5, 0.0]]))]
deadline = time.monotonic() + 5
while commands.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.05)
spawn = node.create_publisher(UInt32, "/swarm/spawn", qos.REQUEST_QOS)
while spawn.get_subscription_count() == 0 and time.monotonic() < deadline + 5:
    time.sleep(0.05)
spawn.publish(UInt32(data=1_000_000_000))  # absurd: must be refused, not attempted
print("matched", commands.get_subscription_count(), readings.get_subscription_count(), flush=True)
start = time.monotonic()
sent = 0
while (now := time.monotonic()) - start < seconds:
    if sent > rate * (now - start):
        time.sleep(0.0005)
        continue
    commands.publish(bad_twists[sent % 4])
    if sent % 25 == 0:
        readings.publish(bad_readings[(sent // 25) % 4])
    sent += 1
print(f"sent {sent} commands in {time.monotonic() - start:.1f} s", flush=True)
node.destroy_node()
rclpy.try_shutdown()
"""


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _cpu_seconds(pid: int) -> float:
    return bench.stat_cpu_ticks(Path(f"/proc/{pid}/stat").read_text()) / bench.CLOCK_TICKS


def _rate(statuses: list[dict], start: float, end: float) -> float:
    """World steps per wall second between two of its own wall times."""
    inside = [(float(s["wall_time"]), int(s["step"])) for s in statuses
              if start <= float(s["wall_time"]) <= end and s.get("phase") == "running"]
    (t0, s0), (t1, s1) = inside[0], inside[-1]
    return (s1 - s0) / (t1 - t0), s1 - s0


def _steps_between(statuses: list[dict], start: float, end: float) -> int:
    inside = [int(s["step"]) for s in statuses if start <= float(s["wall_time"]) <= end]
    return inside[-1] - inside[0]


def test_a_rogue_flood_slows_nothing_unbounded(tmp_path, domain_id) -> None:
    run = LiveRun(tmp_path / "run", "--robots", "4", "--no-stop", "--max-time", "600",
                  "--domain-id", str(domain_id), "--seed", "9")
    rss = []
    try:
        run.wait_stepping()
        world = run.pids()["world"]
        info = run.info()
        config = dds.DdsConfig(info["domain_id"], info["server_port"], run.run_dir / "dds")
        began = time.monotonic()
        cpu = {"before": _cpu_seconds(world)}
        while time.monotonic() - began < FLOOD_SECONDS:  # the baseline
            rss.append(("before", _rss_mb(world)))
            time.sleep(0.5)
        cpu["flood"] = _cpu_seconds(world)
        world_log = (run.run_dir / "logs" / "world.log").read_text()
        rogue = subprocess.Popen(
            [sys.executable, "-c", ROGUE, str(FLOOD_SECONDS), "5000"],
            env={**dds.environment(config, "client"), "ROS_LOG_DIR": str(tmp_path / "ros")},
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            start_new_session=True)
        try:
            while rogue.poll() is None:
                rss.append(("flood", _rss_mb(world)))
                time.sleep(0.5)
        finally:
            if rogue.poll() is None:
                rogue.kill()
            rogue_output = rogue.communicate(timeout=30)[0]
        cpu["after"] = _cpu_seconds(world)
        time.sleep(3.0)
        os.kill(run.process.pid, signal.SIGINT)
        run.finish(120)
    finally:
        run.close()
    assert run.process.returncode == 0, run.output[-3000:]
    sent = re.search(r"sent (\d+) commands in ([\d.]+) s", rogue_output)
    assert sent, rogue_output
    flood_rate = int(sent.group(1)) / float(sent.group(2))
    assert flood_rate > 1000, rogue_output  # thousands a second

    statuses = bagread.statuses(run.run_dir / "bag")
    flood_statuses = [s for s in statuses if int(s.get("bad_commands", 0)) > 0]
    assert flood_statuses, "the world never counted a bad command"
    flood_start = float(flood_statuses[0]["wall_time"])
    baseline, steps_before = _rate(statuses, flood_start - FLOOD_SECONDS + 1, flood_start)
    flooded, _ = _rate(statuses, flood_start + 1, flood_start + FLOOD_SECONDS - 1)
    # The world's own CPU per step, before and during: what the flood costs the world itself,
    # apart from the CPU the rogue process takes from everyone on two cores.
    steps_flood = _steps_between(statuses, flood_start, flood_start + FLOOD_SECONDS)
    cpu_before = (cpu["flood"] - cpu["before"]) / max(steps_before, 1)
    cpu_during = (cpu["after"] - cpu["flood"]) / max(steps_flood, 1)
    before = [m for phase, m in rss if phase == "before"]
    during = [m for phase, m in rss if phase == "flood"]
    figures = {"flood_msgs_per_s": round(flood_rate), "steps_per_s_before": round(baseline, 2),
               "steps_per_s_during": round(flooded, 2),
               "slowdown": round(1 - flooded / baseline, 3),
               "world_cpu_ms_per_step_before": round(1000 * cpu_before, 2),
               "world_cpu_ms_per_step_during": round(1000 * cpu_during, 2),
               "world_rss_mb_before": round(max(before), 1),
               "world_rss_mb_during_max": round(max(during), 1),
               "bad_commands": int(statuses[-1]["bad_commands"]),
               "steps_during": steps_flood,
               "commands_after_report": int(statuses[-1].get("commands_after_report", -1))}
    print(json.dumps(figures))
    (tmp_path.parent / "rogue_figures.json").write_text(json.dumps(figures))
    # The world keeps stepping (on two shared cores the rogue itself takes CPU: the issue's
    # 20% is reported, not asserted) and its memory does not grow with the flood.
    assert flooded > 0.3 * baseline, figures
    assert max(during) - max(before) < 40.0, figures
    # The world takes robot_0's newest command once per step (a history of one: the rest of the
    # flood never reaches Python), so it counts the bad ones it took and followed, at most one
    # a step: usually the flood's, sometimes robot_0's own when it came last.
    assert 10 < figures["bad_commands"] <= steps_flood + 5, figures
    assert "robot_0:" in statuses[-1]["bad_command_robots"]

    # Warned at most once a second for robot_0, and its commands were made safe.
    log = (run.run_dir / "logs" / "world.log").read_text()[len(world_log):]
    warnings = [line for line in log.splitlines() if "/robot_0/cmd_vel:" in line]
    assert 3 <= len(warnings) <= FLOOD_SECONDS + 3, warnings[:5]
    for frame in bagread.frames(run.run_dir / "bag"):
        assert np.all(np.isfinite(frame.xy)) and np.all(np.isfinite(frame.yaw))
    # robot_1 dropped the malformed readings, warned at most once a second per topic, and
    # kept answering: nobody failed.
    robot_log = (run.run_dir / "logs" / "robot_1.log").read_text()
    dropped = [line for line in robot_log.splitlines() if "dropped a reading" in line]
    assert 3 <= len(dropped) <= FLOOD_SECONDS + 3, dropped[:5]
    events = bagread.events(run.run_dir / "bag")
    assert not [e for e in events if e.kind == "failed"]
    assert [e for e in events if e.kind == "spawn_rejected"]  # and the world went on
    assert logs_with_tracebacks(run.run_dir) == []
    assert not math.isnan(baseline)
