"""Topic, node and frame names shared by the world and the robots.

Every name a swarm process uses on the ROS graph is defined here, once.

Robot ``k`` lives in namespace ``/robot_<k>``; its node is ``/robot_<k>/robot`` and its body frame
``robot_<k>/base_link`` (x forward, y left, z up, metres). The world node is ``/world`` and works
in the fixed frame ``world``.
"""

from __future__ import annotations

import re

# Frames.
WORLD_FRAME = "world"

# Nodes.
WORLD_NODE = "world"
ROBOT_NODE = "robot"
DISCOVERY_NODE = "swarm_discovery"
SUPERVISOR_NODE = "swarm_supervisor"

# Global topics.
CLOCK_TOPIC = "/clock"
GROUND_TRUTH_TOPIC = "/swarm/ground_truth"
ROSTER_TOPIC = "/swarm/roster"
MARKERS_TOPIC = "/swarm/markers"
EVENTS_TOPIC = "/swarm/events"
STATUS_TOPIC = "/diagnostics"
KILL_TOPIC = "/swarm/kill"
SPAWN_TOPIC = "/swarm/spawn"
HOST_LINK_TOPIC = "/swarm/host_link"  # a test host's link cut or restored

# Per-robot topics, relative to the robot's namespace.
DETECTIONS = "detections"
BORDER = "border"
CMD_VEL = "cmd_vel"
NEIGHBOURS = "neighbours"

ROBOT_TOPICS = (DETECTIONS, BORDER, CMD_VEL, NEIGHBOURS)

_ROBOT_NAME = re.compile(r"^robot_(\d+)$")


def robot_name(index: int) -> str:
    """Name (and namespace without the slash) of robot ``index``: ``robot_<index>``."""
    if index < 0:
        raise ValueError(f"robot index must be >= 0, got {index}")
    return f"robot_{index}"


def robot_index(name: str) -> int:
    """Inverse of :func:`robot_name`; raises ``ValueError`` for anything else."""
    match = _ROBOT_NAME.match(name.strip("/"))
    if match is None:
        raise ValueError(f"not a robot name (expected robot_<k>): {name!r}")
    return int(match.group(1))


def robot_namespace(name: str) -> str:
    """ROS namespace of a robot: ``/robot_<k>``."""
    return "/" + name.strip("/")


def robot_topic(name: str, topic: str) -> str:
    """Absolute name of one of a robot's topics, e.g. ``/robot_3/detections``."""
    if topic not in ROBOT_TOPICS:
        raise ValueError(f"unknown robot topic {topic!r}; expected one of {ROBOT_TOPICS}")
    return f"{robot_namespace(name)}/{topic}"


def base_link_frame(name: str) -> str:
    """Body frame of a robot: ``robot_<k>/base_link`` (x forward, y left)."""
    return f"{name.strip('/')}/base_link"


def robot_from_namespace(namespace: str) -> str:
    """Robot name from a node namespace (``/robot_3`` -> ``robot_3``); validates the form."""
    name = namespace.strip("/")
    robot_index(name)
    return name
