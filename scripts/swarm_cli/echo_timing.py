"""The echo robot with its CPU accounted for: ``scripts/swarm run --robot-kind timed-echo``
(see :mod:`swarm_cli.robot_timing`)."""

from swarm_cli.robot_timing import main_echo as main

__all__ = ["main"]
