"""The swarm's Fast DDS discovery server: one participant in SERVER mode on 127.0.0.1.

It does nothing but exist: its participant, created from the SERVER profile that
``swarm_msgs_py.dds`` writes (``FASTRTPS_DEFAULT_PROFILES_FILE``), brokers discovery for every
other swarm process, so nothing multicasts and 120+ processes find each other.
"""

from __future__ import annotations

import sys

from rclpy.node import Node

from swarm_msgs_py import names, spin


def main(argv: list[str] | None = None) -> int:
    # The participant comes with the first node; the node itself only names the process.
    return spin.run_nodes(lambda: [Node(names.DISCOVERY_NODE)], "discovery server", argv)



if __name__ == "__main__":
    sys.exit(main())
