"""A rosbag2-compatible MCAP bag writer that needs neither rosbag2 nor rclpy.

A bag is a folder ``<name>/`` holding ``metadata.yaml`` and ``<name>_0.mcap``, laid out the way
``ros2 bag record -s mcap`` on Jazzy (rosbag2 0.26, metadata version 9) writes it, so that
``ros2 bag info/play/reindex``, the ``rosbags`` library and MCAP tools (``mcap`` CLI, Foxglove)
read it. Messages arrive already CDR-serialized; this module only frames, indexes and describes
them. All times are integer nanoseconds on the caller's clock (wall or simulated), as in rosbag2.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import re
import struct
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.exceptions import UnsupportedCompressionError
from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer

# Jazzy writes version 9: QoS policies as names ("reliable"), and in metadata.yaml the offered
# profiles as a YAML list (version 8 and older stored them as one string of integer enums).
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
LIBRARY = "swarm_world bag.py"
_NO_MESSAGES_START = 2**63 - 1  # rosbag2's starting_time before any message (time_point::max)
_INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE, as Jazzy records it
CHUNK_SIZE = 256 * 1024  # bytes; smaller than rosbag2's 768 KiB: a crash loses less
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}

# rosbag2's dependency scan (rosbag2_cpp local_message_definition_source.cpp): the first word of
# every non-comment line, with an optional array suffix, is a field or constant type. Bounded
# strings ("string<=5 name") never match, which is right since they are primitive.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
# rosbag2's list plus "wstring", which rosbag2 forgets (it would then fall back to IDL).
_PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                         "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"})
# An MCAP Message record's head: opcode 0x05, record length, channel id, sequence, log time,
# publish time (little endian, as the spec says).
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"({_NAME})/(?:({_NAME})/)?({_NAME})")  # pkg/Type or pkg/msg/Type
_MAX_DEPTH = 50  # rosbag2's recursion limit; only a cyclic definition can reach it
_PLAIN = re.compile(r"[A-Za-z_/][A-Za-z0-9_/.\-]*")  # strings yaml-cpp would leave unquoted
_YAML_WORDS = {"true", "false", "yes", "no", "on", "off", "null", "y", "n"}


@dataclass(frozen=True)
class QoSDescription:
    """The QoS a topic's publisher offers, recorded in the bag and re-offered by ``ros2 bag play``.

    Attributes:
        reliability: "reliable" or "best_effort".
        durability: "volatile" or "transient_local" (latched topics such as a static map).
        depth: history depth (keep_last), messages.
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    depth: int = 10

    def __post_init__(self) -> None:
        if self.reliability not in ("reliable", "best_effort"):
            raise ValueError(f"QoS reliability must be reliable or best_effort, not "
                             f"{self.reliability!r}")
        if self.durability not in ("volatile", "transient_local"):
            raise ValueError(f"QoS durability must be volatile or transient_local, not "
                             f"{self.durability!r}")
        if not isinstance(self.depth, int) or self.depth < 1:
            raise ValueError(f"QoS history depth must be a positive int, not {self.depth!r}")

    def profile(self) -> dict[str, Any]:
        """One profile in rosbag2's key order (Jazzy's convert<Rosbag2QoS>::encode)."""
        return {"history": "keep_last", "depth": self.depth, "reliability": self.reliability,
                "durability": self.durability, "deadline": _INFINITE, "lifespan": _INFINITE,
                "liveliness": "automatic", "liveliness_lease_duration": _INFINITE,
                "avoid_ros_namespace_conventions": False}

    def offered_qos_profiles(self) -> str:
        """The MCAP channel's ``offered_qos_profiles`` string: a YAML list of one profile."""
        return _yaml([self.profile()])


def _scalar(value: Any) -> str:
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    text = str(value)
    if _PLAIN.fullmatch(text) and text.lower() not in _YAML_WORDS:
        return text
    return json.dumps(text)  # a JSON string is a valid YAML double-quoted scalar


class _Unchanging(dict):
    """A mapping that never changes once built, so its YAML is rendered once per depth.

    metadata.yaml is rewritten every few seconds while recording, and most of it (each topic's
    name, type, QoS and hash: ~20 lines a topic, 4 000 topics at 1 000 robots) never changes;
    rendering it afresh took ~0.3 s of the world's interpreter each time.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._rendered: dict[int, list[str]] = {}

    def lines(self, indent: int) -> list[str]:
        if indent not in self._rendered:
            self._rendered[indent] = _yaml_lines(dict(self), indent)
        return self._rendered[indent]


def _yaml_lines(value: Any, indent: int) -> list[str]:
    """Block YAML in yaml-cpp's layout (how rosbag2 writes it), ``indent`` spaces deep."""
    if isinstance(value, _Unchanging):
        return value.lines(indent)
    pad = " " * indent
    if isinstance(value, list):
        lines: list[str] = []
        for item in value:
            sub = _yaml_lines(item, indent + 2) if isinstance(item, dict | list) and item else [
                f"{pad}  {_scalar(item)}"]
            lines += [f"{pad}- {sub[0][indent + 2:]}", *sub[1:]]
        return lines
    lines = []
    for key, item in value.items():
        if isinstance(item, dict | list) and item:
            lines += [f"{pad}{key}:", *_yaml_lines(item, indent + 2)]
        elif isinstance(item, list):
            lines += [f"{pad}{key}:", f"{pad}  []"]
        else:
            lines.append(f"{pad}{key}: {_scalar(item)}")
    return lines


def _yaml(value: Any) -> str:
    return "\n".join(_yaml_lines(value, 0))


def _prefixes() -> tuple[str, ...]:
    ament = os.environ.get("AMENT_PREFIX_PATH", "")
    return tuple(p for p in ament.split(os.pathsep) if p) or (sys.prefix,)


def _share_file(type_name: str, suffix: str, prefixes: tuple[str, ...]) -> tuple[Path | None,
                                                                               list[Path]]:
    """The first ``<prefix>/share/<pkg>/<msg>/<Type><suffix>``, and every path looked at."""
    match = _TYPE_NAME.fullmatch(type_name)
    if match is None:
        raise ValueError(f"type name {type_name!r} is not of the form pkg/msg/Type")
    package, namespace, name = match.group(1), match.group(2) or "msg", match.group(3)
    tried = [Path(p, "share", package, namespace, name + suffix) for p in prefixes]
    return next((path for path in tried if path.is_file()), None), tried


def _dependencies(text: str, package: str) -> list[str]:
    """The non-primitive types a .msg text uses, as ``pkg/Type``, sorted as rosbag2's std::set."""
    found = set()
    for word in _FIELD_TYPE.findall(text):
        if word in _PRIMITIVES:
            continue
        if word == "Header":  # ROS 1 shorthand; ROS 2 files spell it std_msgs/Header
            word = "std_msgs/Header"
        found.add(word if "/" in word else f"{package}/{word}")
    return sorted(found)


@functools.cache
def _full_text(type_name: str, prefixes: tuple[str, ...]) -> str:
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise ValueError(f"message definition of {type_name} nests deeper than {_MAX_DEPTH}")
        path, tried = _share_file(name, ".msg", prefixes)
        if path is None:
            needed = "" if name == type_name else f" (used by {type_name})"
            raise ValueError(f"no message definition for {name}{needed}: looked in "
                             + ", ".join(map(str, tried)))
        text = path.read_bytes().decode("utf-8")  # bytes as-is: no newline translation
        for dep in _dependencies(text, name.split("/")[0]):
            if dep not in seen:  # each dependency once, depth-first, as rosbag2 does
                seen.add(dep)
                text += "\n" + "=" * 80 + "\nMSG: " + dep + "\n" + append(dep, depth - 1)
        return text

    return append(type_name, _MAX_DEPTH)


def message_definition(type_name: str) -> str:
    """The "ros2msg" schema text rosbag2 (Jazzy) stores for a type.

    The type's .msg file, then for each dependency (recursively, each once, in rosbag2's
    depth-first sorted order) a line of 80 '=', a line ``MSG: pkg/Type`` and that .msg file,
    comments kept. Files come from ``<prefix>/share`` for the prefixes in AMENT_PREFIX_PATH, or
    ``sys.prefix`` if that is unset. Cached per type and prefix list.

    Args:
        type_name: e.g. "geometry_msgs/msg/PoseArray" (or "geometry_msgs/PoseArray").

    Raises:
        ValueError: malformed name, or a .msg file of the type or a dependency is missing.
    """
    return _full_text(type_name, _prefixes())


def type_description_hash(type_name: str) -> str:
    """The RIHS01 hash of a ``pkg/msg/Type`` from its installed type-description .json, or "".

    Jazzy records this per topic (``type_description_hash``); readers only display it.
    """
    path, _ = _share_file(type_name, ".json", _prefixes())
    if path is None:
        return ""
    hashes = json.loads(path.read_text()).get("type_hashes", [])
    return next((h["hash_string"] for h in hashes if h.get("type_name") == type_name), "")


@dataclass
class TopicRecord:
    """A topic of a bag: name, type, offered QoS, type hash, MCAP channel and message count."""

    name: str
    type_name: str
    qos: QoSDescription
    type_hash: str
    channel_id: int
    count: int = 0

    @functools.cached_property
    def metadata(self) -> _Unchanging:
        """Its ``topic_metadata`` in metadata.yaml (everything but the count)."""
        return _Unchanging(name=self.name, type=self.type_name, serialization_format="cdr",
                           offered_qos_profiles=[self.qos.profile()],
                           type_description_hash=self.type_hash)


class BagWriter:
    """Writes one rosbag2 bag (Jazzy layout, MCAP storage) from CDR-serialized messages.

    Use as a context manager, or call ``close()``: the MCAP summary and indexes and the final
    ``metadata.yaml`` are written then. A provisional ``metadata.yaml`` is written at open, and
    ``flush_metadata()`` refreshes it; every full chunk goes to the file at once and ``flush()``
    closes the open one. So a killed writer leaves a file readable up to its last complete
    chunk, which ``swarm_world.bag_repair.repair`` (``scripts/swarm bag repair``) or
    ``ros2 bag reindex`` turn into a finished bag. Not thread-safe: ``BagRecorder`` puts one
    on a writer thread.
    """

    def __init__(self, folder: Path, compression: str = "zstd", chunk_size: int = CHUNK_SIZE,
                 file_name: str | None = None) -> None:
        """Create the bag folder and start the MCAP file.

        Args:
            folder: bag folder; must not exist yet or be empty. Its name names the .mcap file.
            compression: MCAP chunk compression, "zstd", "lz4" or "none". This is not rosbag2's
                whole-file compression, so metadata.yaml's compression fields stay empty.
            chunk_size: uncompressed chunk size before a chunk is written out, bytes. A writer
                killed mid-run loses the open chunk (at most this much), see ``flush``.
            file_name: the .mcap file's name; default ``<folder name>_0.mcap`` as rosbag2.

        Raises:
            ValueError: folder not empty or a file, unknown compression, bad chunk size.
        """
        self._folder = Path(folder)
        if self._folder.exists() and (not self._folder.is_dir() or any(self._folder.iterdir())):
            raise ValueError(f"bag folder {self._folder} already exists and is not an empty folder")
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, "
                             f"not {compression!r}")
        if not isinstance(chunk_size, int) or chunk_size < 1:
            raise ValueError(f"chunk_size must be a positive number of bytes, not {chunk_size!r}")
        self._folder.mkdir(parents=True, exist_ok=True)
        self._path = self._folder / (file_name or f"{self._folder.name}_0.mcap")
        self._stream = self._path.open("wb")
        try:
            self._writer = Writer(self._stream, chunk_size=chunk_size,
                                  compression=_COMPRESSION[compression])
        except UnsupportedCompressionError as err:
            self._stream.close()
            raise ValueError(f"compression {compression!r} needs a package not installed: {err}"
                             ) from err
        self._writer.start(profile="ros2", library=LIBRARY)
        self._chunk_size = chunk_size
        self._fast = self._fast_path()
        self._topics: dict[str, TopicRecord] = {}
        self._schemas: dict[str, int] = {}
        self._start = _NO_MESSAGES_START
        self._end = 0
        self._count = 0
        self._closed = False
        self.custom_data: dict[str, str] = {}  # metadata.yaml custom_data (strings, as rosbag2)
        # The record rosbag2 reads back to learn the metadata version: without it, reindex of a
        # crashed file would parse the QoS names as version-8 integers and fail.
        self._writer.add_metadata("rosbag2", {"serialized_metadata": _yaml(self._metadata())})
        self.flush_metadata()

    @property
    def folder(self) -> Path:
        """The bag folder."""
        return self._folder

    @property
    def path(self) -> Path:
        """The .mcap file inside the bag folder."""
        return self._path

    @property
    def message_count(self) -> int:
        """Messages written so far, all topics."""
        return self._count

    @property
    def topics(self) -> list[TopicRecord]:
        """The registered topics with their message counts so far (copies)."""
        return [dataclasses.replace(t) for t in self._topics.values()]

    def add_topic(self, topic: str, type_name: str, qos: QoSDescription | None = None,
                  definition: str | None = None, type_hash: str | None = None) -> int:
        """Register a topic (once per topic; its type's schema once per type).

        Args:
            topic: fully qualified topic name, e.g. "/robot_3/pose".
            type_name: message type, e.g. "geometry_msgs/msg/PoseArray".
            qos: offered QoS; None means reliable, volatile, depth 10. Only the first
                registration of a topic counts.
            definition: the "ros2msg" schema text; None builds it from the installed .msg
                files (``message_definition``). A repair passes the text the bag recorded.
            type_hash: the RIHS01 type hash; None looks it up (``type_description_hash``).

        Returns:
            The MCAP channel id.

        Raises:
            ValueError: closed bag, bad topic or type name, unknown type, or the topic is
                already registered with another type.
        """
        self._check_open()
        if topic in self._topics:
            known = self._topics[topic]
            if known.type_name != type_name:
                raise ValueError(f"topic {topic} already has type {known.type_name}, "
                                 f"not {type_name}")
            return known.channel_id
        if not topic.startswith("/") or topic.endswith("/") or any(c.isspace() for c in topic):
            raise ValueError(f"topic {topic!r} is not a fully qualified ROS topic name")
        if _TYPE_NAME.fullmatch(type_name) is None or type_name.count("/") != 2:
            raise ValueError(f"type name {type_name!r} is not of the form pkg/msg/Type")
        qos = qos or QoSDescription()
        if type_name not in self._schemas:
            text = message_definition(type_name) if definition is None else definition
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=text.encode("utf-8"))
        type_hash = type_description_hash(type_name) if type_hash is None else type_hash
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos.offered_qos_profiles(),
                      "topic_type_hash": type_hash})
        self._topics[topic] = TopicRecord(topic, type_name, qos, type_hash, channel_id)
        return channel_id

    def write(self, topic: str, log_time_ns: int, data: bytes,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message.

        Args:
            topic: a topic registered with ``add_topic``.
            log_time_ns: receive (record) time, ns; what ``ros2 bag play`` paces by.
            data: CDR bytes including the 4-byte encapsulation header, as
                ``rclpy.serialization.serialize_message`` returns them.
            publish_time_ns: send time, ns; defaults to ``log_time_ns``.

        Raises:
            ValueError: closed bag, unregistered topic, negative time or non-bytes data.
        """
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise ValueError(f"topic {topic} was not added to the bag (call add_topic first)")
        publish_time_ns = log_time_ns if publish_time_ns is None else publish_time_ns
        if min(log_time_ns, publish_time_ns) < 0:
            raise ValueError(f"message times must be >= 0 ns, got {log_time_ns}, "
                             f"{publish_time_ns}")
        if not isinstance(data, bytes | bytearray | memoryview):
            raise ValueError(f"message data must be bytes, not {type(data).__name__}")
        if self._fast is not None:
            self._fast_add(entry.channel_id, int(log_time_ns), bytes(data), int(publish_time_ns))
        else:
            self._writer.add_message(channel_id=entry.channel_id, log_time=int(log_time_ns),
                                     data=bytes(data), publish_time=int(publish_time_ns))
        entry.count += 1
        self._count += 1
        self._start = min(self._start, log_time_ns)
        self._end = max(self._end, log_time_ns)

    def _fast_path(self) -> tuple | None:
        """The mcap 1.6 writer's chunk builder and statistics, if they are where we expect.

        ``Writer.add_message`` costs about 70 us a message in Python (a record object, seven
        small writes, a seek back for the length); appending one packed head and the data to
        the open chunk does the same in a fraction of that. If a future mcap moves its
        internals, this returns None and ``write`` uses the public method.
        """
        builder = getattr(self._writer, "_Writer__chunk_builder", None)
        stats = getattr(self._writer, "_Writer__statistics", None)
        finalize = getattr(self._writer, "_Writer__finalize_chunk", None)
        buffer = getattr(getattr(builder, "record_writer", None), "_buffer", None)
        needed = ("message_indices", "num_messages", "message_start_time", "message_end_time")
        if (builder is None or stats is None or finalize is None or buffer is None
                or not all(hasattr(builder, n) for n in needed)
                or not hasattr(stats, "channel_message_counts")):
            return None
        return builder, stats, finalize

    def _fast_add(self, channel_id: int, log_time: int, data: bytes, publish_time: int) -> None:
        """What ``Writer.add_message`` does for a chunked file, with one pack per message."""
        builder, stats, finalize = self._fast
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        if builder.num_messages == 0 or log_time < builder.message_start_time:
            builder.message_start_time = log_time
        if log_time > builder.message_end_time:
            builder.message_end_time = log_time
        buffer = builder.record_writer._buffer  # replaced by a new one after every chunk
        offset = buffer.tell()
        index = builder.message_indices.get(channel_id)
        if index is None:
            index = builder.message_indices[channel_id] = MessageIndex(channel_id=channel_id,
                                                                       records=[])
        index.records.append((log_time, offset))
        builder.num_messages += 1
        buffer.write(_MESSAGE_HEAD.pack(0x05, _MESSAGE_FIELDS + len(data), channel_id, 0,
                                        log_time, publish_time))
        buffer.write(data)
        if offset + 31 + len(data) > self._chunk_size:
            finalize()

    def flush(self) -> None:
        """Close the open chunk (with its message indexes) and push everything to the OS.

        After this, a killed writer's file is readable up to here. Small chunks compress
        less well, so call it every second or so, not per message.
        """
        self._check_open()
        self._writer.flush()

    def flush_metadata(self) -> None:
        """Rewrite metadata.yaml with the counts so far and push written chunks to the OS."""
        if not self._stream.closed:
            self._stream.flush()
        write_metadata_yaml(self._folder, self._metadata())

    def close(self) -> None:
        """Finish the MCAP file (summary, indexes) and write the final metadata.yaml. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._writer.add_metadata("rosbag2", {"serialized_metadata": _yaml(self._metadata())})
        self._writer.finish()
        self.flush_metadata()
        self._stream.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()  # also on error: a finished bag is more useful than a reindexable one

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"bag {self._folder} is already closed")

    def _metadata(self) -> dict[str, Any]:
        return bag_metadata(self._path.name, list(self._topics.values()), self._start, self._end,
                            self._count, self.custom_data)


def bag_metadata(file_name: str, topics: list[TopicRecord], start_ns: int, end_ns: int,
                 count: int, custom_data: dict[str, str] | None = None) -> dict[str, Any]:
    """rosbag2's BagMetadata (Jazzy's convert<BagMetadata>::encode key order).

    Args:
        file_name: the .mcap file, relative to the bag folder.
        topics: every topic with its message count.
        start_ns, end_ns: first and last log time, ns (start is time_point::max when empty).
        count: messages in the bag.
        custom_data: string pairs; empty or None is written as rosbag2 writes an empty map.
    """
    duration = end_ns - start_ns if count else 0
    entries = [{"topic_metadata": t.metadata, "message_count": t.count} for t in topics]
    return {"version": METADATA_VERSION, "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start_ns},
            "message_count": count, "topics_with_message_count": entries,
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [file_name],
            "files": [{"path": file_name,
                       "starting_time": {"nanoseconds_since_epoch": start_ns},
                       "duration": {"nanoseconds": duration},
                       "message_count": count}],
            "custom_data": dict(custom_data) if custom_data else None, "ros_distro": ROS_DISTRO}


def write_metadata_yaml(folder: Path, metadata: dict[str, Any]) -> None:
    """Write ``folder/metadata.yaml`` atomically (readers never see half a file)."""
    text = _yaml({"rosbag2_bagfile_information": metadata}) + "\n"
    temporary = Path(folder) / "metadata.yaml.tmp"
    temporary.write_text(text)
    os.replace(temporary, Path(folder) / "metadata.yaml")


def serialized_metadata(metadata: dict[str, Any]) -> str:
    """The YAML of the MCAP ``rosbag2`` metadata record's ``serialized_metadata`` value."""
    return _yaml(metadata)
