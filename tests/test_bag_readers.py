"""A bag of every topic the world records, written as the world writes it (``BagRecorder``, the
contract's CDR codecs and message builders), read back by two independent readers: ``rosbags``
(rosbag2 layout, types rebuilt from the bag's own schema text) and ``mcap-ros2-support``
(``mcap_ros2.reader``, its own CDR decoder). Every topic and every count must agree, and
metadata.yaml must describe the .mcap exactly. Also: drops are counted and reported."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from bag_checks import check_metadata_matches_mcap, mcap_ros2_messages, rosbags_counts
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader

from swarm_msgs_py import convert, messages, names, qos
from swarm_world.bag import QoSDescription
from swarm_world.recorder import BagRecorder

ROBOTS = [names.robot_name(i) for i in range(3)]
STEPS = 40
DT_NS = 100_000_000


def _qos(profile) -> QoSDescription:
    return QoSDescription(
        reliability="reliable" if profile.reliability.name == "RELIABLE" else "best_effort",
        durability="transient_local" if profile.durability.name == "TRANSIENT_LOCAL"
        else "volatile", depth=profile.depth)


GLOBAL = {
    names.CLOCK_TOPIC: ("rosgraph_msgs/msg/Clock", qos.CLOCK_QOS),
    names.GROUND_TRUTH_TOPIC: ("geometry_msgs/msg/PoseArray", qos.GROUND_TRUTH_QOS),
    names.ROSTER_TOPIC: ("diagnostic_msgs/msg/DiagnosticArray", qos.LATCHED_QOS),
    names.MARKERS_TOPIC: ("visualization_msgs/msg/MarkerArray", qos.LATCHED_QOS),
    names.EVENTS_TOPIC: ("diagnostic_msgs/msg/DiagnosticArray", qos.EVENTS_QOS),
    names.STATUS_TOPIC: ("diagnostic_msgs/msg/DiagnosticArray", qos.STATUS_QOS),
}
PER_ROBOT = {names.DETECTIONS: "geometry_msgs/msg/PoseArray",
             names.BORDER: "geometry_msgs/msg/PoseArray",
             names.CMD_VEL: "geometry_msgs/msg/Twist",
             names.NEIGHBOURS: "geometry_msgs/msg/PoseArray"}


def _types() -> dict[str, str]:
    found = {topic: type_name for topic, (type_name, _) in GLOBAL.items()}
    for robot in ROBOTS:
        found.update({names.robot_topic(robot, t): type_name for t, type_name in PER_ROBOT.items()})
    return found


def write_world_like_bag(folder: Path, steps: int = STEPS, **options) -> Counter:
    """What the world node records over ``steps`` steps; returns the count per topic."""
    rng = np.random.default_rng(5)
    written: Counter[str] = Counter()
    with BagRecorder(folder, **options) as bag:
        for topic, (type_name, profile) in GLOBAL.items():
            bag.add_topic(topic, type_name, _qos(profile))
        for robot in ROBOTS:
            for topic, type_name in PER_ROBOT.items():
                bag.add_topic(names.robot_topic(robot, topic), type_name,
                              _qos(qos.LOCKSTEP_QOS))

        def record(topic: str, data: bytes, stamp: int) -> None:
            assert bag.write(topic, stamp, data)
            written[topic] += 1

        for step in range(steps):
            stamp = step * DT_NS
            record(names.CLOCK_TOPIC, convert.encode_clock(stamp), stamp)
            for robot in ROBOTS:
                frame = names.base_link_frame(robot)
                seen = rng.normal(size=(step % 4, 2))
                feet = seen[:1]  # at most one border in range, none at first
                record(names.robot_topic(robot, names.BORDER),
                       convert.encode_pose_array(stamp, frame, feet, np.full(len(feet), 0.5)),
                       stamp)
                record(names.robot_topic(robot, names.DETECTIONS),
                       convert.encode_pose_array(stamp, frame, seen), stamp)
            if step == 0:
                record(names.ROSTER_TOPIC,
                       serialize_message(messages.roster_message(stamp, ROBOTS)), stamp)
            xy = rng.normal(size=(len(ROBOTS), 2))
            record(names.GROUND_TRUTH_TOPIC,
                   convert.encode_pose_array(stamp, names.WORLD_FRAME, xy,
                                             rng.normal(size=len(ROBOTS))), stamp)
            if step % 10 == 0:
                record(names.MARKERS_TOPIC, serialize_message(messages.swarm_markers(
                    stamp, ROBOTS, xy, rng.normal(size=len(ROBOTS)), 0.1, [])), stamp)
                record(names.STATUS_TOPIC, serialize_message(messages.status_message(
                    stamp, {"phase": "running", "step": step})), stamp)
            if step == 20:
                event = messages.SwarmEvent(stamp, ROBOTS[1], "failed", {"reason": "killed"})
                record(names.EVENTS_TOPIC, serialize_message(messages.events_message([event])),
                       stamp)
            for robot in ROBOTS:
                record(names.robot_topic(robot, names.CMD_VEL),
                       convert.encode_twist(0.1, -0.2), stamp)
                record(names.robot_topic(robot, names.NEIGHBOURS),
                       convert.encode_pose_array(stamp, names.base_link_frame(robot),
                                                 rng.normal(size=(2, 2))), stamp)
        assert bag.dropped == 0
    return written


@pytest.fixture(scope="module")
def world_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Counter]:
    folder = tmp_path_factory.mktemp("world") / "bag"
    # Small chunks and a short flush period: many chunks, as in a long run.
    counts = write_world_like_bag(folder, chunk_size=4096, flush_period=0.01)
    return folder, counts


def test_every_topic_is_recorded(world_bag) -> None:
    _, counts = world_bag
    assert set(counts) == set(_types())


def test_rosbags_reads_every_topic_and_count(world_bag) -> None:
    folder, counts = world_bag
    listed, decoded = rosbags_counts(folder)
    assert listed == decoded == counts
    with Reader(folder) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == _types()


def test_mcap_ros2_reads_every_topic_and_count(world_bag) -> None:
    folder, counts = world_bag
    decoded: Counter[str] = Counter()
    truth = []
    for channel, message in mcap_ros2_messages(folder / "bag_0.mcap"):
        decoded[channel.topic] += 1
        if channel.topic == names.GROUND_TRUTH_TOPIC:
            truth.append(message)
        if channel.topic == names.CLOCK_TOPIC:
            assert message.clock.sec == len(truth) // 10
        if channel.topic.endswith("/cmd_vel"):
            assert (message.linear.x, message.angular.z) == (0.1, -0.2)
        if channel.topic == names.EVENTS_TOPIC:
            assert message.status[0].name == ROBOTS[1]
    assert decoded == counts
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in truth] == [
        k * DT_NS for k in range(STEPS)]
    assert all(m.header.frame_id == names.WORLD_FRAME and len(m.poses) == 3 for m in truth)


def test_metadata_yaml_describes_the_mcap(world_bag) -> None:
    folder, counts = world_bag
    info = check_metadata_matches_mcap(folder)
    assert info["message_count"] == sum(counts.values())
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"]} == counts
    assert info["custom_data"] == {"dropped_messages": "0"}
    with (folder / "bag_0.mcap").open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary.statistics.chunk_count > 1
    clock = next(c for c in summary.channels.values() if c.topic == names.CLOCK_TOPIC)
    assert yaml.safe_load(clock.metadata["offered_qos_profiles"])[0]["reliability"] == \
        "best_effort"


def test_a_full_queue_blocks_briefly_then_drops_and_counts(tmp_path: Path) -> None:
    folder = tmp_path / "bag"
    bag = BagRecorder(folder, queue_size=3, block_timeout=0.01)
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    with bag._lock:  # the writer thread stalls (as on a slow disk) while we hold its lock
        results = [bag.write("/clock", k, convert.encode_clock(k)) for k in range(12)]
        assert results.count(False) == bag.dropped > 0
        assert bag.dropped_by_topic == {"/clock": bag.dropped}
    bag.close()
    assert bag.message_count == results.count(True)
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"] == {"dropped_messages": str(bag.dropped)}
    assert info["message_count"] == bag.message_count
    with pytest.raises(ValueError, match="closed"):
        bag.write("/clock", 0, convert.encode_clock(0))


def test_recorder_errors_are_raised_on_the_callers_side(tmp_path: Path) -> None:
    with BagRecorder(tmp_path / "bag") as bag:
        with pytest.raises(ValueError, match="add_topic"):
            bag.write("/nobody", 0, b"\x00\x01\x00\x00")
        with pytest.raises(ValueError, match="no message definition"):
            bag.add_topic("/bar", "foo_msgs/msg/Bar")
