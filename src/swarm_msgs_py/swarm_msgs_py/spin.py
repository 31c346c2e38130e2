"""Running nodes in a process: one place for init, spin, the readable error and the shutdown.

Every process of the swarm (robot, packed robots, echo robot, discovery server) ends the same
way: Ctrl-C or an external shutdown quietly, a bad parameter as one line and exit code 2.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


def run_nodes(make_nodes: Callable[[], Iterable[Node]], label: str,
              ros_args: list[str] | None = None) -> int:
    """Init rclpy with ``ros_args``, spin the nodes ``make_nodes`` builds on one executor until
    shutdown; returns the process exit code (2 for a bad parameter, printed as ``label: ...``)."""
    rclpy.init(args=ros_args)
    nodes: list[Node] = []
    executor = SingleThreadedExecutor()
    code = 0
    try:
        for node in make_nodes():
            nodes.append(node)
            executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as error:
        # One readable line for a bad parameter (a wrong type too), no traceback.
        print(f"{label}: {' '.join(str(error).split())}", file=sys.stderr)
        code = 2
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
