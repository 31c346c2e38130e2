"""A participant started with the project's DDS environment binds only 127.0.0.1 and has no
shared-memory transport (which would outlive a SIGKILLed robot and block its peers)."""

from __future__ import annotations

import pytest

from swarm_msgs_py import dds

from .conftest import run_child_report

# Runs in the child: one node, then report its DDS threads and the local addresses of its UDP
# sockets (from /proc, matched by socket inode).
_PROBE = r"""
import json, os, time
from pathlib import Path
import rclpy
rclpy.init()
node = rclpy.create_node("dds_probe")
time.sleep(1.0)
threads = sorted({(t / "comm").read_text().strip() for t in Path("/proc/self/task").iterdir()})
inodes = set()
for fd in Path("/proc/self/fd").iterdir():
    try:
        target = os.readlink(fd)
    except OSError:
        continue
    if target.startswith("socket:["):
        inodes.add(target[8:-1])
addresses = []
for table in ("/proc/self/net/udp", "/proc/self/net/udp6"):
    for line in Path(table).read_text().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            addresses.append(fields[1].split(":")[0])
print(json.dumps({"threads": threads, "addresses": addresses}))
node.destroy_node()
rclpy.shutdown()
"""


@pytest.mark.integration
@pytest.mark.parametrize("role", ["client", "super_client"])
def test_a_participant_stays_on_loopback_without_shared_memory(tmp_path, domain_id,
                                                               role: str) -> None:
    config = dds.write_profiles(tmp_path, domain_id)
    env = dds.environment(config, role)
    report = run_child_report(_PROBE, env, timeout=60)
    assert any(t.startswith("dds.udp") for t in report["threads"]), report
    assert not [t for t in report["threads"] if t.startswith("dds.shm")], report
    # /proc/net/udp holds addresses as little-endian hex: 0100007F is 127.0.0.1.
    assert report["addresses"] and set(report["addresses"]) == {"0100007F"}, report
