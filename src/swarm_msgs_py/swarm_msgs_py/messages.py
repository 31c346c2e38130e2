"""Builders and parsers of the swarm's low-rate messages: status, events, roster, markers.

These are built from rclpy message classes (they are not on the per-robot hot path).

* ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``): the world's progress, one status named
  ``swarm_world`` whose key/values are listed in ``docs/interfaces.md``.
* ``/swarm/events`` (``DiagnosticArray``): one status per event; ``name`` is the robot,
  ``message`` the kind (``failed``, ``spawned``, ``removed``, ``late``, ...), values give details;
  the header stamp is the sim time of the event.
* ``/swarm/roster`` (``DiagnosticArray``, latched): one status per live robot, in the order of the
  poses of ``/swarm/ground_truth``; republished before the first ground truth whose membership
  differs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from swarm_msgs_py.convert import ns_to_stamp, stamp_to_ns
from swarm_msgs_py.errors import MessageError
from swarm_msgs_py.names import WORLD_FRAME

STATUS_NAME = "swarm_world"

LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
          "error": DiagnosticStatus.ERROR, "stale": DiagnosticStatus.STALE}


def to_time(stamp_ns: int) -> Time:
    sec, nanosec = ns_to_stamp(stamp_ns)
    return Time(sec=sec, nanosec=nanosec)


def from_time(stamp: Time) -> int:
    return stamp_to_ns(stamp.sec, stamp.nanosec)


def _values(values: dict[str, object]) -> list[KeyValue]:
    return [KeyValue(key=str(k), value=_format(v)) for k, v in values.items()]


def _format(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return " ".join(str(v) for v in value)
    return str(value)


def status_message(stamp_ns: int, values: dict[str, object], level: str = "ok",
                   message: str = "") -> DiagnosticArray:
    """The world's progress as a ``DiagnosticArray`` with one status named ``swarm_world``."""
    status = DiagnosticStatus(level=LEVELS[level], name=STATUS_NAME, message=message,
                              hardware_id=WORLD_FRAME, values=_values(values))
    array = DiagnosticArray(status=[status])
    array.header.stamp = to_time(stamp_ns)
    return array


def parse_status(array: DiagnosticArray) -> dict[str, str] | None:
    """Key/values of the ``swarm_world`` status, or None if the array holds none."""
    for status in array.status:
        if status.name == STATUS_NAME:
            values = {kv.key: kv.value for kv in status.values}
            values["message"] = status.message
            return values
    return None


@dataclass(frozen=True)
class SwarmEvent:
    """A failure, spawn or other event of one robot, at a sim time in nanoseconds."""

    stamp_ns: int
    robot: str
    kind: str
    details: dict[str, str] = field(default_factory=dict)


_WARNINGS = ("failed", "late", "cut")


def events_message(events: list[SwarmEvent]) -> DiagnosticArray:
    """Events sharing one stamp as a ``DiagnosticArray``."""
    if not events:
        raise ValueError("events_message needs at least one event")
    array = DiagnosticArray(status=[
        DiagnosticStatus(level=LEVELS["warn"] if e.kind in _WARNINGS else LEVELS["ok"],
                         name=e.robot, message=e.kind, hardware_id=e.robot,
                         values=_values(e.details))
        for e in events])
    array.header.stamp = to_time(events[0].stamp_ns)
    return array


def parse_events(array: DiagnosticArray) -> list[SwarmEvent]:
    stamp_ns = from_time(array.header.stamp)
    return [SwarmEvent(stamp_ns, s.name, s.message, {kv.key: kv.value for kv in s.values})
            for s in array.status]


HOST_LINK_KINDS = ("cut", "restored")


def host_link_request(kind: str, host: str, robots: list[str]) -> str:
    """The text of a ``/swarm/host_link`` request: ``<kind> <host> <robot> ...``.

    ``cut``: host ``host``'s link is down, its robots cannot hear the world; ``restored``: it
    is up again.
    """
    if kind not in HOST_LINK_KINDS or not host or " " in host:
        raise ValueError(f"host link request: kind must be one of {HOST_LINK_KINDS} and the "
                         f"host one word, got {kind!r} {host!r}")
    return " ".join([kind, host, *robots])


def parse_host_link(text: str) -> tuple[str, str, list[str]]:
    """Inverse of :func:`host_link_request`; raises ``MessageError`` for anything else."""
    words = text.split()
    if len(words) < 2 or words[0] not in HOST_LINK_KINDS:
        raise MessageError(f"/swarm/host_link: expected '<cut|restored> <host> <robot>...', "
                           f"got {text!r}")
    return words[0], words[1], words[2:]


def roster_message(stamp_ns: int, names: list[str]) -> DiagnosticArray:
    """The live robots, in ground-truth order."""
    array = DiagnosticArray(status=[
        DiagnosticStatus(level=LEVELS["ok"], name=name, message="alive", hardware_id=name)
        for name in names])
    array.header.stamp = to_time(stamp_ns)
    return array


def parse_roster(array: DiagnosticArray) -> list[str]:
    return [s.name for s in array.status]


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _label(name: str, marker_id: int) -> Marker:
    label = Marker(ns="names", id=marker_id, type=Marker.TEXT_VIEW_FACING, action=Marker.ADD,
                   text=name)
    label.header.frame_id = WORLD_FRAME
    label.pose.position.z = 0.3
    label.pose.orientation.w = 1.0
    label.scale.z = 0.2
    label.color = _color(0.1, 0.1, 0.1)
    return label


def swarm_markers(stamp_ns: int, names: list[str], xy: np.ndarray, yaw: np.ndarray,
                  robot_radius: float, rings: list[np.ndarray],
                  labels: dict[str, Marker] | None = None) -> MarkerArray:
    """Robots (flat discs with a heading line, a name label), and the borders as line strips,
    frame ``world``.

    Args:
        stamp_ns: sim time, nanoseconds.
        names: robot names, aligned with ``xy``.
        xy: (n, 2) robot positions, metres.
        yaw: (n,) headings, radians.
        robot_radius: disc radius, metres.
        rings: closed border polylines (m_i, 2), metres: the wall first, then obstacles.
        labels: the name labels by robot name, kept by the caller from call to call and
            updated in place (a Marker costs tens of microseconds to build, and a swarm of
            1 000 has 1 000 labels); a label keeps the id it was built with, so ids stay
            distinct as robots come and go. None: built afresh (ids 1000 + index).
    """
    stamp = to_time(stamp_ns)
    markers = [Marker(action=Marker.DELETEALL, ns="robots", id=0)]
    markers[0].header.stamp = stamp
    markers[0].header.frame_id = WORLD_FRAME
    discs = Marker(ns="robots", id=1, type=Marker.SPHERE_LIST, action=Marker.ADD)
    arrows = Marker(ns="headings", id=2, type=Marker.LINE_LIST, action=Marker.ADD)
    for marker in (discs, arrows):
        marker.header.stamp = stamp
        marker.header.frame_id = WORLD_FRAME
        marker.pose.orientation.w = 1.0
    discs.scale.x = discs.scale.y = 2.0 * robot_radius
    discs.scale.z = 0.05
    discs.color = _color(0.1, 0.45, 0.85)
    arrows.scale.x = 0.3 * robot_radius
    arrows.color = _color(0.95, 0.6, 0.1)
    for (x, y), heading in zip(np.asarray(xy), np.asarray(yaw)):
        discs.points.append(Point(x=float(x), y=float(y), z=0.0))
        arrows.points.append(Point(x=float(x), y=float(y), z=0.03))
        arrows.points.append(Point(x=float(x + 2.0 * robot_radius * np.cos(heading)),
                                   y=float(y + 2.0 * robot_radius * np.sin(heading)), z=0.03))
    markers += [discs, arrows]
    for index, ring in enumerate(rings):
        strip = Marker(ns="borders", id=10 + index, type=Marker.LINE_STRIP, action=Marker.ADD)
        strip.header.stamp = stamp
        strip.header.frame_id = WORLD_FRAME
        strip.pose.orientation.w = 1.0
        strip.scale.x = 0.05
        strip.color = _color(0.2, 0.2, 0.2) if index == 0 else _color(0.7, 0.1, 0.1)
        strip.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in ring]
        markers.append(strip)
    cache: dict[str, Marker] = {} if labels is None else labels
    shown = []
    for name, (x, y) in zip(names, np.asarray(xy).tolist()):
        label = cache.get(name)
        if label is None:
            label = cache[name] = _label(name, 1000 + len(cache))
        label.header.stamp = stamp
        label.pose.position.x, label.pose.position.y = x, y
        shown.append(label)
    return MarkerArray(markers=markers + shown)
