"""A trivial robot for measuring the transport floor: it answers every step, computing nothing.

It speaks the robot's lockstep contract (docs/interfaces.md): it subscribes to its
``detections`` and ``border`` (the world counts a robot discovered only when both are matched)
and answers each ``detections`` message with a zero ``cmd_vel`` Twist and an empty
``neighbours`` PoseArray stamped with that step. No decoding beyond the stamp, no filter, no
law: a swarm of these steps as fast as DDS, rclpy and the world let it (``scripts/swarm bench``).

Run as ``python -m swarm_robot.echo_node --ros-args -r __ns:=/robot_3`` (what
``scripts/swarm run --robot-kind echo`` does), or several in one process with
``swarm_robot.packed --kind echo``.
"""

from __future__ import annotations

import struct
import sys

from geometry_msgs.msg import PoseArray, Twist
from rclpy.node import Node

from swarm_msgs_py import convert, names, qos, spin

_STAMP = struct.Struct("<iI")  # header stamp (sec, nanosec) after the 4-byte CDR encapsulation


class EchoNode(Node):
    """One zero Twist and one empty report per detections message."""

    def __init__(self, namespace: str | None = None, seed: int | None = None,
                 start_parameter_services: bool = True) -> None:
        del seed  # nothing random here; the argument keeps the robot node's signature
        # Like the robot node, no use_sim_time (no /clock subscription): the floor measures
        # what the lockstep contract costs, and the contract needs no clock.
        super().__init__(names.ROBOT_NODE, namespace=namespace,
                         start_parameter_services=start_parameter_services)
        self.robot = names.robot_from_namespace(self.get_namespace())
        self.frame = names.base_link_frame(self.robot)
        self._stop = convert.encode_twist(0.0, 0.0)
        self.cmd_pub = self.create_publisher(Twist, names.CMD_VEL, qos.LOCKSTEP_QOS,
                                            event_callbacks=qos.quiet_publisher_events())
        self.report_pub = self.create_publisher(PoseArray, names.NEIGHBOURS, qos.LOCKSTEP_QOS,
                                            event_callbacks=qos.quiet_publisher_events())
        self.create_subscription(PoseArray, names.BORDER, lambda _data: None, qos.LOCKSTEP_QOS,
                                 raw=True, event_callbacks=qos.quiet_subscription_events())
        self.create_subscription(PoseArray, names.DETECTIONS, self.on_detections,
                                 qos.LOCKSTEP_QOS, raw=True,
                                 event_callbacks=qos.quiet_subscription_events())

    def on_detections(self, data: bytes) -> None:
        if len(data) < 4 + _STAMP.size:
            return
        sec, nanosec = _STAMP.unpack_from(data, 4)
        self.cmd_pub.publish(self._stop)
        self.report_pub.publish(convert.encode_pose_array(convert.stamp_to_ns(sec, nanosec),
                                                          self.frame, []))


def main(argv: list[str] | None = None) -> int:
    return spin.run_nodes(lambda: [EchoNode()], "echo robot", argv)


if __name__ == "__main__":
    sys.exit(main())
