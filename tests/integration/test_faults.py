"""Failures are dead processes: 16 robots, 3 SIGKILLed after convergence, 3 new ones added.
And live control of a running swarm with `scripts/swarm kill` and `scripts/swarm spawn`."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from swarm_cli import bagread
from swarm_cli.faults import robots_near_neighbours
from swarm_world.core.scenario import load_scenario

from .conftest import REPO, SWARM

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def fault_run(tmp_path_factory, domain_id, swarm_cli):
    run_dir = tmp_path_factory.mktemp("faults") / "run"
    result = swarm_cli("run", "--robots", "16", "--seed", "4", "--fail", "3", "--replace", "3",
                       "--max-time", "400", "--run-dir", str(run_dir), "--domain-id",
                       str(domain_id))
    assert result.returncode == 0, result.stdout[-3000:]
    return run_dir, json.loads((run_dir / "summary.json").read_text())


def _events(bag: Path) -> list[tuple[float, str, str]]:
    found = []
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == "/swarm/events"]
        for connection, _, raw in reader.messages(connections=connections):
            message = reader.deserialize(raw, connection.msgtype)
            stamp = message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec
            found += [(stamp, s.name, s.message) for s in message.status]
    return found


def test_the_holes_of_three_killed_robots_are_repaired(fault_run) -> None:
    _, summary = fault_run
    faults = summary["faults"]
    assert len(faults["failed_robots"]) == 3
    assert faults["robots_before_failure"] == 16 and faults["robots_after_failure"] == 13
    assert faults["time_to_repair_s"] is not None
    assert faults["holes_after_repair"] <= faults["holes_before_failure"]
    assert faults["components_after_repair"] == 1


def test_three_new_robots_join_the_swarm(fault_run) -> None:
    run_dir, summary = fault_run
    faults = summary["faults"]
    new = faults["spawned_robots"]
    assert len(new) == 3
    assert faults["robots_final"] == 16
    assert faults["components_final"] == 1
    assert summary["unclean_exits"] == {}
    # Joined the lattice: each new robot's two nearest robots at d_u +- 10% in the last frame.
    # Not +- 5%: the run ends as soon as the swarm has held within5 >= 95% for 10 s, and a new
    # pair at a corner can sit at 0.95 d_u, in and out of +- 5% from step to step (a CI run
    # ended with the pair at 0.948 d_u, 1/3 of the new robots within +- 5%, after 10 s at 1.0).
    last = bagread.last_frame(run_dir / "bag")
    spacing = load_scenario(Path(summary["scenario_file"])).spacing
    assert robots_near_neighbours(last.xy, last.names, new, spacing, tolerance=0.10) == 1.0
    assert faults["new_robots_within5"] > 0


def test_the_bag_holds_every_failure_and_spawn(fault_run) -> None:
    run_dir, summary = fault_run
    events = _events(run_dir / "bag")
    killed = set(summary["faults"]["failed_robots"])
    kinds = {(robot, kind) for _, robot, kind in events}
    assert {(r, "kill_requested") for r in killed} <= kinds
    assert {(r, "failed") for r in killed} <= kinds
    assert {(r, "spawned") for r in summary["faults"]["spawned_robots"]} <= kinds
    kill_time = min(t for t, _, kind in events if kind == "kill_requested")
    spawn_time = min(t for t, _, kind in events if kind == "spawned")
    assert 0 < kill_time < spawn_time
    assert (run_dir / "faults.png").exists()



def test_a_dead_robot_costs_the_lockstep_at_most_one_deadline(fault_run) -> None:
    run_dir, summary = fault_run
    killed = summary["faults"]["failed_robots"]
    log = (run_dir / "logs" / "world.log").read_text().splitlines()
    waits = [line for line in log if "deadline" in line and any(r in line for r in killed)]
    # The kills land within a step or two of each other, so one to three deadlines in all,
    # but each dead robot is waited for once and then never again.
    assert 1 <= len(waits) <= len(killed)
    for robot in killed:
        named = [line for line in waits if re.search(rf"\b{robot}\b", line)]
        assert len(named) == 1, (robot, waits)
    # The world kept stepping: it reached the end long after the failure.
    assert summary["metrics"]["time"] > summary["faults"]["failure_time"] + 20


def test_live_kill_and_spawn(tmp_path, domain_id) -> None:
    run_dir = tmp_path / "live"
    # Sim time far beyond the test's life (it ends the swarm itself): 8 robots step at ~100
    # steps/s on a fast machine, and a 120 s run ended before the spawn command was heard.
    swarm = subprocess.Popen(
        [sys.executable, str(SWARM), "run", "--robots", "8", "--no-stop", "--max-time", "3600",
         "--run-dir", str(run_dir), "--domain-id", str(domain_id), "--quiet"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (run_dir / "bag" / "metadata.yaml").exists() or not _running(run_dir):
            assert time.monotonic() < deadline, "the swarm did not start"
            assert swarm.poll() is None, swarm.stdout.read()
            time.sleep(1.0)
        kill = subprocess.run([sys.executable, str(SWARM), "kill", "robot_2", "--run-dir",
                               str(run_dir)], capture_output=True, text=True, timeout=120)
        assert kill.returncode == 0, kill.stdout + kill.stderr
        assert "robot_2" in kill.stdout and "failed" in kill.stdout
        spawn = subprocess.run([sys.executable, str(SWARM), "spawn", "1", "--run-dir",
                                str(run_dir)], capture_output=True, text=True, timeout=120)
        assert spawn.returncode == 0, spawn.stdout + spawn.stderr
        assert "robot_8" in spawn.stdout and "spawned" in spawn.stdout
        time.sleep(5.0)
    finally:
        if swarm.poll() is None:
            os.killpg(swarm.pid, signal.SIGINT)
        swarm.wait(120)
    events = {(robot, kind) for _, robot, kind in _events(run_dir / "bag")}
    assert {("robot_2", "kill_requested"), ("robot_2", "failed"), ("robot_8", "spawned")} <= events


def _running(run_dir: Path) -> bool:
    logs = run_dir / "logs" / "world.log"
    return logs.exists() and "stepping" in logs.read_text()
