"""Tests for swarm_world.bag: bags written here must read back with independent readers.

The readers are the ``rosbags`` library (parses metadata.yaml and rebuilds the message types from
the bag's own schema text) and the plain ``mcap`` reader; messages are serialized with rclpy.
"""

from __future__ import annotations

import functools
import io
import os
import sys
from pathlib import Path

import pytest
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseArray, Twist
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import Marker, MarkerArray

from swarm_world.bag import BagWriter, QoSDescription, message_definition

T0 = 1_700_000_000_000_000_000  # a wall-clock-like epoch time, ns
SEPARATOR = "=" * 80


def _pose_array(k: int) -> PoseArray:
    msg = PoseArray()
    msg.header.stamp = Time(sec=100 + k, nanosec=250_000_000)
    msg.header.frame_id = "world"
    msg.poses = [Pose(position=Point(x=1.5 * k, y=-2.0, z=0.25 * i)) for i in range(3)]
    msg.poses[1].orientation.z = 0.5
    return msg


def _twist(k: int) -> Twist:
    msg = Twist()
    msg.linear.x = 0.1 * k
    msg.angular.z = -0.3
    return msg


def _clock(k: int) -> Clock:
    return Clock(clock=Time(sec=k, nanosec=7 * k))


def _diagnostics(k: int) -> DiagnosticArray:
    status = DiagnosticStatus(level=DiagnosticStatus.WARN, name=f"robot_{k}", message="low battery",
                              hardware_id="hw-7", values=[KeyValue(key="volts", value=f"{11 + k}")])
    return DiagnosticArray(status=[status])


def _markers(k: int) -> MarkerArray:
    marker = Marker(ns="trail", id=k, type=Marker.LINE_STRIP, text=f"marker {k}")
    marker.scale.x = 0.05
    marker.color.g = 1.0
    marker.points = [Point(x=float(i), y=float(k)) for i in range(4)]
    return MarkerArray(markers=[marker])


# topic -> (type, message factory, log times in ns relative to T0)
TOPICS = {
    "/swarm/poses": ("geometry_msgs/msg/PoseArray", _pose_array, [0, 100_000_000, 200_000_000]),
    "/robot_1/cmd_vel": ("geometry_msgs/msg/Twist", _twist, [50_000_000, 150_000_000]),
    "/clock": ("rosgraph_msgs/msg/Clock", _clock, [10_000_000, 20_000_000, 30_000_000, 40_000_000]),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", _diagnostics, [900_000_000]),
    "/swarm/markers": ("visualization_msgs/msg/MarkerArray", _markers, [5, 250_000_000]),
}


@functools.cache
def _serialized(make, k: int) -> bytes:
    """The bytes written for message ``k`` of a factory, serialized once: CDR's padding bytes
    are not always zero, so two serializations of equal messages may differ in them."""
    return serialize_message(make(k))


LATCHED = QoSDescription(reliability="best_effort", durability="transient_local", depth=1)


def _write_bag(folder: Path, compression: str = "zstd") -> None:
    with BagWriter(folder, compression=compression, chunk_size=4096) as bag:
        for topic, (type_name, _, _) in TOPICS.items():
            bag.add_topic(topic, type_name, LATCHED if topic == "/diagnostics" else None)
        for topic, (_, make, times) in TOPICS.items():
            for k, t in enumerate(times):
                bag.write(topic, T0 + t, _serialized(make, k), publish_time_ns=T0 + t - 3)


def _all_log_times() -> list[int]:
    return [T0 + t for _, _, times in TOPICS.values() for t in times]


@pytest.fixture(scope="module")
def bag_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("bags") / "run_1"
    _write_bag(folder)
    return folder


def test_folder_layout(bag_folder: Path) -> None:
    assert sorted(p.name for p in bag_folder.iterdir()) == ["metadata.yaml", "run_1_0.mcap"]


def test_rosbags_reads_topics_counts_and_times(bag_folder: Path) -> None:
    with Reader(bag_folder) as reader:
        connections = {c.topic: c for c in reader.connections}
        assert set(connections) == set(TOPICS)
        for topic, (type_name, _, times) in TOPICS.items():
            assert connections[topic].msgtype == type_name
            assert connections[topic].msgcount == len(times)
            assert connections[topic].ext.serialization_format == "cdr"
            assert connections[topic].digest.startswith("RIHS01_")
        qos = connections["/diagnostics"].ext.offered_qos_profiles[0]
        assert (qos.reliability.name, qos.durability.name, qos.depth) == (
            "BEST_EFFORT", "TRANSIENT_LOCAL", 1)
        assert connections["/clock"].ext.offered_qos_profiles[0].reliability.name == "RELIABLE"
        assert reader.message_count == len(_all_log_times())
        assert reader.start_time == min(_all_log_times())
        times = [t for _, t, _ in reader.messages()]
    assert sorted(times) == sorted(_all_log_times())


def test_rosbags_deserializes_with_the_bags_own_definitions(bag_folder: Path) -> None:
    typestore = get_typestore(Stores.EMPTY)  # nothing built in: only what the bag describes
    decoded: dict[str, list] = {topic: [] for topic in TOPICS}
    with Reader(bag_folder) as reader:
        for connection in reader.connections:
            assert connection.msgdef.data == message_definition(connection.msgtype)
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        for connection, _, raw in reader.messages():
            decoded[connection.topic].append(typestore.deserialize_cdr(raw, connection.msgtype))

    poses = decoded["/swarm/poses"]
    assert [m.header.stamp.sec for m in poses] == [100, 101, 102]
    assert poses[2].header.frame_id == "world"
    assert [p.position.x for p in poses[2].poses] == [3.0, 3.0, 3.0]
    assert [p.position.z for p in poses[1].poses] == [0.0, 0.25, 0.5]
    assert poses[0].poses[1].orientation.z == 0.5 and poses[0].poses[0].orientation.w == 1.0
    assert [m.linear.x for m in decoded["/robot_1/cmd_vel"]] == [0.0, 0.1]
    assert decoded["/robot_1/cmd_vel"][1].angular.z == -0.3
    assert [(m.clock.sec, m.clock.nanosec) for m in decoded["/clock"]] == [
        (0, 0), (1, 7), (2, 14), (3, 21)]
    status = decoded["/diagnostics"][0].status[0]
    assert (status.level, status.name, status.message, status.hardware_id) == (
        1, "robot_0", "low battery", "hw-7")
    assert [(v.key, v.value) for v in status.values] == [("volts", "11")]
    marker = decoded["/swarm/markers"][1].markers[0]
    assert (marker.ns, marker.id, marker.type, marker.text) == ("trail", 1, 4, "marker 1")
    assert [(p.x, p.y) for p in marker.points] == [(0.0, 1.0), (1.0, 1.0), (2.0, 1.0), (3.0, 1.0)]
    assert marker.scale.x == 0.05 and marker.color.g == 1.0


def test_plain_mcap_reader(bag_folder: Path) -> None:
    with (bag_folder / "run_1_0.mcap").open("rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        assert summary.statistics.message_count == len(_all_log_times())
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {s.name for s in summary.schemas.values()} == {t for t, _, _ in TOPICS.values()}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        for channel in summary.channels.values():
            profiles = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            expected = "best_effort" if channel.topic == "/diagnostics" else "reliable"
            assert [p["reliability"] for p in profiles] == [expected]
        messages = list(reader.iter_messages(log_time_order=True))
        assert [m.log_time for _, _, m in messages] == sorted(_all_log_times())
        assert all(m.publish_time == m.log_time - 3 for _, _, m in messages)
        first_clock = next(m for _, c, m in messages if c.topic == "/clock")
        assert first_clock.data == serialize_message(_clock(0))
        records = {m.name: m.metadata for m in reader.iter_metadata()}
        stored = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
        assert stored["message_count"] == len(_all_log_times())


def test_metadata_yaml(bag_folder: Path) -> None:
    info = yaml.safe_load((bag_folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(info) == ["version", "storage_identifier", "duration", "starting_time",
                          "message_count", "topics_with_message_count", "compression_format",
                          "compression_mode", "relative_file_paths", "files", "custom_data",
                          "ros_distro"]
    times = _all_log_times()
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy" and info["custom_data"] is None
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["message_count"] == len(times)
    assert info["starting_time"] == {"nanoseconds_since_epoch": min(times)}
    assert info["duration"] == {"nanoseconds": max(times) - min(times)}
    assert info["relative_file_paths"] == ["run_1_0.mcap"]
    assert info["files"] == [{"path": "run_1_0.mcap", "starting_time": info["starting_time"],
                              "duration": info["duration"], "message_count": len(times)}]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(topics) == set(TOPICS)
    for topic, (type_name, _, topic_times) in TOPICS.items():
        meta = topics[topic]["topic_metadata"]
        assert topics[topic]["message_count"] == len(topic_times)
        assert list(meta) == ["name", "type", "serialization_format", "offered_qos_profiles",
                              "type_description_hash"]
        assert meta["type"] == type_name and meta["serialization_format"] == "cdr"
        (profile,) = meta["offered_qos_profiles"]
        assert list(profile) == ["history", "depth", "reliability", "durability", "deadline",
                                 "lifespan", "liveliness", "liveliness_lease_duration",
                                 "avoid_ros_namespace_conventions"]
        assert profile["history"] == "keep_last"
        assert profile["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    diag = topics["/diagnostics"]["topic_metadata"]["offered_qos_profiles"][0]
    assert (diag["reliability"], diag["durability"], diag["depth"]) == (
        "best_effort", "transient_local", 1)
    twist = topics["/robot_1/cmd_vel"]["topic_metadata"]["offered_qos_profiles"][0]
    assert (twist["reliability"], twist["durability"], twist["depth"]) == (
        "reliable", "volatile", 10)


def test_provisional_metadata_and_crash_leftovers(tmp_path: Path) -> None:
    folder = tmp_path / "crashy"
    bag = BagWriter(folder, chunk_size=1)  # one chunk per message, so each reaches the file
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 0 and info["topics_with_message_count"] == []
    assert info["relative_file_paths"] == ["crashy_0.mcap"]
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for k in range(3):
        bag.write("/clock", T0 + k, serialize_message(_clock(k)))
    bag.flush_metadata()
    assert bag.message_count == 3
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 3
    assert info["topics_with_message_count"][0]["message_count"] == 3
    # Without close() the file has no summary, but a linear scan still finds every message.
    leftover = io.BytesIO(bag.path.read_bytes())
    logged = []
    with pytest.raises(EndOfFile):  # no footer: the file just stops after the last chunk
        for record in StreamReader(leftover).records:
            if isinstance(record, Message):
                logged.append(record.log_time)
    assert logged == [T0, T0 + 1, T0 + 2]
    bag.close()
    bag.close()  # idempotent
    with pytest.raises(ValueError, match="closed"):
        bag.write("/clock", T0, serialize_message(_clock(0)))


@pytest.mark.parametrize(("compression", "chunk_codec"), [("zstd", "zstd"), ("none", ""),
                                                          ("lz4", "lz4")])
def test_compressions_round_trip(tmp_path: Path, compression: str, chunk_codec: str) -> None:
    folder = tmp_path / f"bag_{compression}"
    _write_bag(folder, compression)
    with (folder / f"{folder.name}_0.mcap").open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert {c.compression for c in summary.chunk_indexes} == {chunk_codec}
    with Reader(folder) as reader:
        assert reader.message_count == len(_all_log_times())
        raw = {(c.topic, t): data for c, t, data in reader.messages()}
    assert raw[("/swarm/poses", T0 + 200_000_000)] == _serialized(_pose_array, 2)
    assert raw[("/swarm/markers", T0 + 5)] == _serialized(_markers, 0)


def test_pose_array_definition() -> None:
    text = message_definition("geometry_msgs/msg/PoseArray")
    share = Path(sys.prefix, "share")
    assert text.startswith((share / "geometry_msgs/msg/PoseArray.msg").read_text())
    names = [line[5:] for line in text.splitlines() if line.startswith("MSG: ")]
    # rosbag2 order: depth first, each type's dependencies sorted by name, each type once.
    assert names == ["geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion",
                     "std_msgs/Header", "builtin_interfaces/Time"]
    for name in names:
        package, type_name = name.split("/")
        body = (share / package / "msg" / f"{type_name}.msg").read_text()
        assert f"\n{SEPARATOR}\nMSG: {name}\n{body}" in text
    assert text.count(SEPARATOR) == len(names)


def test_definition_syntax_cases(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    msg_dir = tmp_path / "share" / "demo_msgs" / "msg"
    msg_dir.mkdir(parents=True)
    (msg_dir / "Inner.msg").write_text("# inner\nfloat64 value 1.5\n")
    (msg_dir / "Outer.msg").write_text(
        "# Header means std_msgs/Header\nHeader header\n"
        "int32 LIMIT=3\n"
        "string<=10 short_name\n"
        "string<=5[<=2] tags\n"
        "uint8[4] raw\n"
        "float64[<=4] weights\n"
        "Inner[] items\n"
        "Inner[2] pair\n"
        "  # indented comment with words\n"
        "builtin_interfaces/Duration[<=3] waits\n"
        "bool flag true\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{tmp_path}{os.pathsep}{sys.prefix}")
    text = message_definition("demo_msgs/msg/Outer")
    names = [line[5:] for line in text.splitlines() if line.startswith("MSG: ")]
    assert names == ["builtin_interfaces/Duration", "demo_msgs/Inner", "std_msgs/Header",
                     "builtin_interfaces/Time"]
    assert f"{SEPARATOR}\nMSG: demo_msgs/Inner\n# inner\nfloat64 value 1.5\n" in text
    types = get_types_from_msg(text, "demo_msgs/msg/Outer")
    assert {"demo_msgs/msg/Outer", "demo_msgs/msg/Inner", "std_msgs/msg/Header"} <= set(types)
    with pytest.raises(ValueError, match=r"no message definition for demo_msgs/msg/Missing: "
                                         r"looked in .*Missing\.msg"):
        message_definition("demo_msgs/msg/Missing")


def test_errors(tmp_path: Path) -> None:
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("x")
    with pytest.raises(ValueError, match="not an empty folder"):
        BagWriter(busy)
    with pytest.raises(ValueError, match="not an empty folder"):
        BagWriter(busy / "notes.txt")
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "c", compression="bz2")
    with pytest.raises(ValueError, match="best_effort"):
        QoSDescription(reliability="sometimes")
    (tmp_path / "empty_ok").mkdir()
    with BagWriter(tmp_path / "empty_ok") as bag:  # an existing empty folder is fine
        with pytest.raises(ValueError, match="no message definition for foo_msgs/msg/Bar: "
                                             "looked in"):
            bag.add_topic("/bar", "foo_msgs/msg/Bar")
        first = bag.add_topic("/cmd", "geometry_msgs/msg/Twist")
        assert bag.add_topic("/cmd", "geometry_msgs/msg/Twist") == first
        with pytest.raises(ValueError, match="already has type geometry_msgs/msg/Twist"):
            bag.add_topic("/cmd", "geometry_msgs/msg/PoseArray")
        with pytest.raises(ValueError, match="add_topic"):
            bag.write("/nobody", T0, b"\x00\x01\x00\x00")
        with pytest.raises(ValueError, match="fully qualified"):
            bag.add_topic("cmd", "geometry_msgs/msg/Twist")
    info = yaml.safe_load((tmp_path / "empty_ok" / "metadata.yaml").read_text())
    assert info["rosbag2_bagfile_information"]["message_count"] == 0


def test_a_cut_bag_is_read_up_to_its_last_complete_chunk(tmp_path) -> None:
    from swarm_cli import bagread
    from swarm_msgs_py import convert, messages

    folder = tmp_path / "bag"
    writer = BagWriter(folder, chunk_size=1)  # one chunk per message
    writer.add_topic("/swarm/roster", "diagnostic_msgs/msg/DiagnosticArray")
    writer.add_topic("/swarm/ground_truth", "geometry_msgs/msg/PoseArray")
    writer.write("/swarm/roster", 0, serialize_message(messages.roster_message(0, ["robot_0"])))
    for k in range(5):
        writer.write("/swarm/ground_truth", k, convert.encode_pose_array(k, "world",
                                                                         [[float(k), 0.0]]))
    writer.close()
    mcap = next(folder.glob("*.mcap"))
    data = mcap.read_bytes()
    with mcap.open("rb") as stream:
        last_chunk = make_reader(stream).get_summary().chunk_indexes[-1]
    mcap.write_bytes(data[:last_chunk.chunk_start_offset + 20])  # killed inside the last chunk
    frames = list(bagread.frames(folder))
    assert [f.stamp_ns for f in frames] == [0, 1, 2, 3]
    assert frames[-1].names == ["robot_0"] and frames[-1].xy.tolist() == [[3.0, 0.0]]
