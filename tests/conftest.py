"""Shared test fixtures: import paths, and DDS isolation for the tests that start processes."""

from __future__ import annotations

import socket
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))  # the orchestrator package, swarm_cli

from swarm_msgs_py import dds  # noqa: E402


def _reserve_domain() -> tuple[int, socket.socket]:
    """A ROS_DOMAIN_ID no other test run or swarm on this machine holds (ament
    domain_coordinator style: the reservation is a bound port that lives as long as the test
    session); the same reservation `scripts/swarm run` makes for itself."""
    reserved = dds.reserve_domain()
    if reserved is None:
        raise RuntimeError("no free ROS_DOMAIN_ID left in 1..101")
    return reserved


@pytest.fixture(scope="session")
def domain_id():
    """This test session's own ROS_DOMAIN_ID; every process a test starts uses it."""
    domain, guard = _reserve_domain()
    yield domain
    guard.close()
