"""Several robots in one process: K robot nodes on one executor, nothing shared between them.

``scripts/swarm run --robots-per-process K`` starts one of these per K robots, so that one
machine can hold a thousand robots (a thousand rclpy processes would not fit in 2 cores and
24 GiB). Each robot is still its own node, in its own namespace (``/robot_<k>``), with its own
parameters (its own ``seed``) and its own :class:`~swarm_robot.core.robot.RobotCore`, filters
and watchdog; they share only the process, its rclpy context (one DDS participant) and one
executor (rclpy's ``EventsExecutor``: :func:`swarm_msgs_py.spin.run_nodes` says why). In
lockstep a robot's answer depends only on its own readings and state, so a packed swarm makes
the same trajectories as one of separate processes (``tests/integration/test_packed.py``).

Run as::

    python -m swarm_robot.packed [--kind robot|echo] --robot robot_0:100003 --robot robot_1:100004 \
        --ros-args --params-file robot.yaml

Our own flags come before ``--ros-args``; everything from ``--ros-args`` on goes to rclpy, and
must not remap ``__ns`` (that would put every node in one namespace). The nodes have no
parameter services (6 services x K robots of discovery traffic for ``ros2 param``, which a
packed run does without); their parameters are in the run folder's ``params/``.
"""

from __future__ import annotations

import argparse
import sys

from swarm_msgs_py import names, spin


def _robot(text: str) -> tuple[str, int]:
    name, _, seed = text.partition(":")
    try:
        names.robot_index(name)
        return name, int(seed)
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"expected robot_<k>:<seed>, got {text!r}") from error


def parse(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    """Our flags, and the ROS arguments (from ``--ros-args`` on)."""
    split = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    parser = argparse.ArgumentParser(prog="python -m swarm_robot.packed")
    parser.add_argument("--kind", choices=["robot", "echo"], default="robot",
                        help="real robots, or trivial echo robots (transport floor)")
    parser.add_argument("--robot", action="append", type=_robot, required=True,
                        metavar="NAME:SEED", help="one robot of this process (repeat)")
    args = parser.parse_args(argv[:split])
    if any("__ns:=" in a for a in argv[split:]):
        parser.error("a packed process must not remap __ns: every robot has its own")
    return args, argv[split:]


def main(argv: list[str] | None = None) -> int:
    args, ros_args = parse(sys.argv[1:] if argv is None else argv)
    from swarm_robot.echo_node import EchoNode
    from swarm_robot.robot_node import RobotNode

    node_class = EchoNode if args.kind == "echo" else RobotNode
    return spin.run_nodes(
        lambda: (node_class(namespace=names.robot_namespace(name), seed=seed,
                            start_parameter_services=False) for name, seed in args.robot),
        "robots", ros_args, events_executor=True)


if __name__ == "__main__":
    sys.exit(main())
