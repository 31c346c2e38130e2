"""Shared test fixtures: import paths, and DDS isolation for the tests that start processes."""

from __future__ import annotations

import random
import socket
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))  # the orchestrator package, swarm_cli


def _reserve_domain() -> tuple[int, socket.socket]:
    """A ROS_DOMAIN_ID no other test run on this machine holds (ament domain_coordinator style:
    the reservation is a bound port that lives as long as the test session)."""
    candidates = list(range(1, 102))
    random.shuffle(candidates)
    for domain in candidates:
        guard = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            guard.bind(("127.0.0.1", 22119 + domain))
        except OSError:
            guard.close()
            continue
        return domain, guard
    raise RuntimeError("no free ROS_DOMAIN_ID left in 1..101")


@pytest.fixture(scope="session")
def domain_id():
    """This test session's own ROS_DOMAIN_ID; every process a test starts uses it."""
    domain, guard = _reserve_domain()
    yield domain
    guard.close()
