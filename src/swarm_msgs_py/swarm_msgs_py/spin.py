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
from rclpy.experimental import EventsExecutor
from rclpy.node import Node


def run_nodes(make_nodes: Callable[[], Iterable[Node]], label: str,
              ros_args: list[str] | None = None, events_executor: bool = False) -> int:
    """Init rclpy with ``ros_args``, spin the nodes ``make_nodes`` builds on one executor until
    shutdown; returns the process exit code (2 for a bad parameter, printed as ``label: ...``).

    ``events_executor``: spin on rclpy's ``EventsExecutor`` (C++, in ``rclpy.experimental``
    since Jazzy) instead of the ``SingleThreadedExecutor``, which rebuilds its wait set from
    every node's entities in Python on each wake-up: with K nodes and ~2 K wake-ups a step that
    is O(K^2) a step, a quarter of a packed process of 50 robots (docs/benchmarks.md).
    """
    rclpy.init(args=ros_args)
    nodes: list[Node] = []
    executor = EventsExecutor() if events_executor else SingleThreadedExecutor()
    code = 0
    try:
        for node in make_nodes():
            nodes.append(node)
            executor.add_node(node)
        if events_executor:
            # Not spin(): Jazzy's EventsExecutor.spin() blocks in C++ and never sees SIGINT
            # (measured: a process that ignores Ctrl-C). spin_once returns on shutdown, which
            # rclpy's signal handler requests.
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.5)
        else:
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
