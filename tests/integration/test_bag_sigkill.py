"""The world node SIGKILLed mid-run (4 robots, lockstep): its bag is still read (the run is
summarised from it), and ``scripts/swarm bag repair`` makes it a finished bag that rosbags and
mcap-ros2-support read in full, with a metadata.yaml that matches the .mcap."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter

import pytest
import yaml
from bag_checks import check_metadata_matches_mcap, mcap_ros2_messages, rosbags_counts

from swarm_world import bag_repair

from .conftest import REPO, SWARM

pytestmark = pytest.mark.integration

ROBOTS = 4


def _recorded(bag) -> int:
    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())
        return int(info["rosbag2_bagfile_information"]["message_count"])
    except (OSError, TypeError, KeyError, yaml.YAMLError):
        return 0


@pytest.fixture(scope="module")
def killed_run(tmp_path_factory, domain_id):
    run_dir = tmp_path_factory.mktemp("sigkill") / "run"
    bag = run_dir / "bag"
    run = subprocess.Popen([sys.executable, str(SWARM), "run", "--robots", str(ROBOTS),
                            "--seed", "2", "--max-time", "3000", "--no-stop",
                            "--run-dir", str(run_dir), "--domain-id", str(domain_id)],
                           cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, start_new_session=True)
    try:
        # metadata.yaml is rewritten every 5 s while recording: wait for a few hundred messages.
        deadline = time.monotonic() + 240
        while _recorded(bag) < 40 * (4 * ROBOTS + 2) and time.monotonic() < deadline:
            assert run.poll() is None, run.communicate()[0][-3000:]
            time.sleep(0.5)
        assert _recorded(bag) > 0, "the world never recorded anything"
        world = json.loads((run_dir / "pids.json").read_text())["world"]["pid"]
        os.kill(world, signal.SIGKILL)
        output, _ = run.communicate(timeout=180)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
            run.wait(10)
    return run_dir, run.returncode, output


def test_the_orchestrator_reports_the_dead_world_and_reads_its_bag(killed_run) -> None:
    run_dir, code, output = killed_run
    assert code == 1, output[-3000:]
    assert "the world stopped (killed by SIGKILL)" in output
    assert not bag_repair.has_footer(bag_repair.locate(run_dir)[1])
    # The run was summarised from the unfinished bag, up to its last complete chunk.
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["metrics"]["robots"] == ROBOTS and summary["metrics"]["steps"] > 10
    assert "Traceback" not in output


def test_repair_makes_a_bag_both_readers_read_in_full(killed_run) -> None:
    run_dir, _, _ = killed_run
    _, mcap = bag_repair.locate(run_dir)
    salvaged = Counter(c.topic for c, _ in bag_repair.Scan(mcap).messages())
    fixed = subprocess.run([sys.executable, str(SWARM), "bag", "repair", str(run_dir)],
                           cwd=REPO, capture_output=True, text=True, timeout=300)
    assert fixed.returncode == 0, fixed.stderr
    assert "rebuilt from its readable part" in fixed.stdout
    listed, decoded = rosbags_counts(run_dir / "bag")
    assert decoded == salvaged
    assert {t: n for t, n in listed.items() if n} == salvaged
    assert Counter(c.topic for c, _ in mcap_ros2_messages(mcap)) == salvaged
    info = check_metadata_matches_mcap(run_dir / "bag")
    assert info["custom_data"]["dropped_messages"] == "0"
    expected = {"/clock", "/swarm/ground_truth", "/swarm/roster", "/swarm/markers",
                "/swarm/events", "/diagnostics"}
    for k in range(ROBOTS):
        expected |= {f"/robot_{k}/{t}" for t in ("detections", "border", "cmd_vel",
                                                 "neighbours")}
    assert set(listed) == expected
    steps = salvaged["/swarm/ground_truth"]
    assert steps > 10 and salvaged["/clock"] >= steps
    assert all(salvaged[f"/robot_{k}/detections"] >= steps - 1 for k in range(ROBOTS))
