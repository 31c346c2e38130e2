"""Watchdogs: when the world dies every robot stops itself within about a second and says why;
when a robot falls silent the world holds it still from the step whose deadline it missed."""

from __future__ import annotations

import os
import re
import signal
import time

import numpy as np
import pytest

from swarm_cli import bagread

from .live import LiveRun

pytestmark = pytest.mark.integration

_STOP_LINE = re.compile(r"\[WARN\] \[(\d+\.\d+)\] \[robot_\d+\.robot\]: no readings from the "
                        r"world for (\d+\.\d+) s \(world gone or link cut\): stopping")


def test_every_robot_stops_within_a_second_of_the_worlds_death(tmp_path, domain_id) -> None:
    run = LiveRun(tmp_path / "run", "--robots", "4", "--no-stop", "--max-time", "600",
                  "--domain-id", str(domain_id), "--seed", "5")
    try:
        run.wait_stepping()
        time.sleep(1.0)
        pids = run.pids()
        # Freeze the orchestrator, which would otherwise stop the robots itself at once.
        os.kill(run.process.pid, signal.SIGSTOP)
        try:
            killed_at = time.time()
            os.kill(pids["world"], signal.SIGKILL)
            time.sleep(3.0)
            stops = {}
            for k in range(4):
                text = (run.run_dir / "logs" / f"robot_{k}.log").read_text()
                found = [float(m.group(1)) for m in _STOP_LINE.finditer(text)
                         if float(m.group(1)) >= killed_at - 1.0]
                stops[f"robot_{k}"] = found
        finally:
            os.kill(run.process.pid, signal.SIGCONT)
        output = run.finish(120)
    finally:
        run.close()
    delays = {robot: round(found[0] - killed_at, 2) for robot, found in stops.items() if found}
    print(f"stop line after the world's SIGKILL, s: {delays}")
    assert sorted(delays) == [f"robot_{k}" for k in range(4)], stops
    assert all(len(found) == 1 for found in stops.values())  # said once, not every tick
    # The issue asks 1 s; measured 0.8-0.9 s. The slack is for a robot scheduled late on a
    # loaded machine, not for the watchdog (without it no robot says anything at all).
    assert all(delay <= 1.25 for delay in delays.values()), delays
    # And the orchestrator noticed the dead world: a failed run, every process stopped.
    assert run.process.returncode == 1 and "the world stopped (killed by SIGKILL)" in output


def test_a_silent_robot_is_held_still(tmp_path, domain_id) -> None:
    run = LiveRun(tmp_path / "run", "--robots", "4", "--no-stop", "--max-time", "600",
                  "--domain-id", str(domain_id), "--seed", "6")
    world_log = run.run_dir / "logs" / "world.log"
    try:
        run.wait_stepping()
        # Early, while the robots still spread out (robot_1 moves); on a quiet machine four
        # robots settle within a few seconds of wall time.
        time.sleep(0.5)
        pid = run.pids()["robot_1"]
        os.kill(pid, signal.SIGSTOP)  # alive but silent
        try:
            deadline = time.monotonic() + 60
            while "robot_1 failed" not in world_log.read_text():
                assert time.monotonic() < deadline, "the world never gave up on robot_1"
                time.sleep(0.2)
        finally:
            os.kill(pid, signal.SIGCONT)
        time.sleep(1.0)
        os.kill(run.process.pid, signal.SIGINT)
        run.finish(120)
    finally:
        run.close()
    assert run.process.returncode == 0, run.output[-3000:]
    late = re.search(r"step (\d+): deadline [\d.]+ s passed without robot_1", world_log.read_text())
    assert late, world_log.read_text()[-2000:]
    missed = int(late.group(1))
    poses = []
    for frame in bagread.frames(run.run_dir / "bag"):
        if "robot_1" in frame.names:
            i = frame.names.index("robot_1")
            poses.append((round(frame.stamp_ns / 1e8), frame.xy[i], frame.yaw[i]))
    held = [(xy, yaw) for step, xy, yaw in poses if step >= missed]
    moving = [xy for step, xy, _ in poses if step < missed]
    assert len(held) >= 10, "robot_1 was removed too soon to tell"
    assert np.ptp(np.array(moving), axis=0).max() > 1e-3, "robot_1 was not moving: no test"
    first_xy, first_yaw = held[0]
    for xy, yaw in held:
        np.testing.assert_allclose(xy, first_xy, atol=1e-12)
        assert abs(yaw - first_yaw) < 1e-12
