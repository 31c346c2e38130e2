"""A bag whose writer is SIGKILLed mid-run is readable up to its last complete chunk, and
``bag repair`` (``swarm_world.bag_repair``) turns it into a finished bag that both independent
readers accept, with a metadata.yaml that matches it. The writer here is a plain Python process
running the world's recorder (no ROS graph); tests/integration/test_bag_sigkill.py kills the
real world node."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from bag_checks import check_metadata_matches_mcap, mcap_ros2_messages, rosbags_counts
from mcap.reader import make_reader

from swarm_world import bag_repair
from swarm_world.bag import BagWriter

REPO = Path(__file__).resolve().parents[1]

WRITER = """
import sys, time
from swarm_msgs_py import convert
from swarm_world.recorder import BagRecorder
bag = BagRecorder(sys.argv[1], flush_period=0.05, metadata_period=0.2, chunk_size=1 << 16)
bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
bag.add_topic("/swarm/ground_truth", "geometry_msgs/msg/PoseArray")
bag.add_topic("/robot_0/cmd_vel", "geometry_msgs/msg/Twist")  # never written
step = 0
while True:
    stamp = step * 100_000_000
    bag.write("/clock", stamp, convert.encode_clock(stamp))
    bag.write("/swarm/ground_truth", stamp,
              convert.encode_pose_array(stamp, "world", [[0.01 * step, 1.0], [2.0, 3.0]]))
    if step == 300:
        print("written", flush=True)
    step += 1
    time.sleep(0.001)
"""


def _metadata(folder: Path) -> dict:
    return yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


@pytest.fixture
def killed_bag(tmp_path: Path) -> Path:
    folder = tmp_path / "bag"
    child = subprocess.Popen([sys.executable, "-c", WRITER, str(folder)], cwd=REPO,
                             stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert child.stdout.readline().strip() == "written"
        time.sleep(0.5)  # several chunk flushes and metadata refreshes
    finally:
        os.killpg(child.pid, signal.SIGKILL)
        child.wait(10)
    assert child.returncode == -signal.SIGKILL
    return folder


def test_a_killed_writer_leaves_a_readable_unfinished_file(killed_bag: Path) -> None:
    mcap = killed_bag / "bag_0.mcap"
    assert not bag_repair.has_footer(mcap)
    with mcap.open("rb") as stream, pytest.raises(Exception):  # noqa: B017 - no summary
        list(make_reader(stream).iter_messages())
    scan = bag_repair.Scan(mcap)
    found = [(c.topic, m.log_time) for c, m in scan.messages()]
    assert not scan.complete and "footer" in scan.problem
    clock = [t for topic, t in found if topic == "/clock"]
    assert len(clock) > 300 and clock == [k * 100_000_000 for k in range(len(clock))]
    provisional = _metadata(killed_bag)  # refreshed while running: a count, if a low one
    assert 0 < provisional["message_count"] <= len(found)


def test_repair_rebuilds_a_finished_bag_both_readers_accept(killed_bag: Path) -> None:
    mcap = killed_bag / "bag_0.mcap"
    salvaged = Counter(c.topic for c, _ in bag_repair.Scan(mcap).messages())
    report = bag_repair.repair(killed_bag.parent)  # a run folder works: it holds bag/
    assert report.action == "rebuilt" and "footer" in report.problem
    assert report.counts == {**salvaged, "/robot_0/cmd_vel": 0}
    assert report.kept == killed_bag / "bag_0.mcap.before-repair" and report.kept.exists()
    assert bag_repair.has_footer(mcap)

    listed, decoded = rosbags_counts(killed_bag)
    assert listed == report.counts and decoded == salvaged
    assert Counter(channel.topic for channel, _ in mcap_ros2_messages(mcap)) == salvaged

    info = check_metadata_matches_mcap(killed_bag)
    assert info["message_count"] == sum(salvaged.values())
    assert info["starting_time"]["nanoseconds_since_epoch"] == 0
    assert info["custom_data"]["dropped_messages"] == "0"
    assert "footer" in info["custom_data"]["repaired"]
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0]
           for t in info["topics_with_message_count"]}
    assert qos["/clock"]["reliability"] == "reliable"  # as recorded (the writer's default)

    # A second repair finds nothing to do; a stale metadata.yaml alone is rebuilt.
    assert bag_repair.repair(killed_bag).action == "nothing"
    (killed_bag / "metadata.yaml").unlink()
    again = bag_repair.repair(killed_bag)
    assert again.action == "metadata" and _metadata(killed_bag) == info


def test_repair_of_a_file_cut_inside_a_chunk(tmp_path: Path) -> None:
    folder = tmp_path / "bag"
    with BagWriter(folder, chunk_size=200) as writer:
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for k in range(100):
            writer.write("/clock", k, bytes(12))
    mcap = folder / "bag_0.mcap"
    with mcap.open("rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert len(chunks) > 5
    cut = chunks[-3].chunk_start_offset + chunks[-3].chunk_length // 2
    survivors = chunks[-3].message_start_time  # message k is logged at k ns
    mcap.write_bytes(mcap.read_bytes()[:cut])
    report = bag_repair.repair(folder)
    assert report.messages == survivors
    check_metadata_matches_mcap(folder)
    assert "unreadable record" in report.problem or "footer" in report.problem
    listed, decoded = rosbags_counts(folder)
    assert listed == decoded == {"/clock": survivors}


def test_repair_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no such bag"):
        bag_repair.repair(tmp_path / "nothing")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="expected one .mcap file, found 0"):
        bag_repair.repair(empty)
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "junk_0.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(ValueError, match="nothing readable"):
        bag_repair.repair(junk)


def test_cli_repair_and_info(killed_bag: Path) -> None:
    swarm = [sys.executable, str(REPO / "scripts" / "swarm"), "bag"]
    before = subprocess.run([*swarm, "info", str(killed_bag)], capture_output=True, text=True,
                            timeout=120)
    assert before.returncode == 0 and "UNFINISHED" in before.stdout
    fixed = subprocess.run([*swarm, "repair", str(killed_bag)], capture_output=True, text=True,
                           timeout=120)
    assert fixed.returncode == 0 and "rebuilt from its readable part" in fixed.stdout
    after = subprocess.run([*swarm, "info", "--topics", str(killed_bag)], capture_output=True,
                           text=True, timeout=120)
    assert "finished" in after.stdout and "/swarm/ground_truth" in after.stdout
    missing = subprocess.run([*swarm, "repair", str(killed_bag / "nope")], capture_output=True,
                             text=True, timeout=120)
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1
