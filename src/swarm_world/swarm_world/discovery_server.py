"""The swarm's Fast DDS discovery server: one participant in SERVER mode on 127.0.0.1.

It does nothing but exist: its participant, created from the SERVER profile that
``swarm_msgs_py.dds`` writes (``FASTRTPS_DEFAULT_PROFILES_FILE``), brokers discovery for every
other swarm process, so nothing multicasts and 120+ processes find each other.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from swarm_msgs_py import names


def main(argv: list[str] | None = None) -> int:
    rclpy.init(args=argv)
    node = None
    try:
        # The participant comes with the first node; the node itself only names the process.
        node = Node(names.DISCOVERY_NODE)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
