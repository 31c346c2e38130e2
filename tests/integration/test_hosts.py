"""Test hosts (network namespaces, ``scripts/swarm run --hosts``): DDS stays on the test
addresses, a swarm over hosts ends where the single-host one does, and a cut host's robots
stand still while the rest keep stepping, then rejoin.

Skipped where namespaces cannot be made (not root, no iproute2).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

from swarm_cli import hosts
from swarm_msgs_py import dds

from .conftest import REPO
from .test_dds_confinement import _PROBE

UNAVAILABLE = hosts.why_unavailable()
needs_hosts = pytest.mark.skipif(UNAVAILABLE is not None, reason=str(UNAVAILABLE))

# The probe, but it first waits until the discovery server's node is in its graph.
_PROBE_JOINED = _PROBE.replace('time.sleep(1.0)', """deadline = time.monotonic() + 20.0
while "swarm_discovery" not in node.get_node_names() and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.2)
print("joined" if "swarm_discovery" in node.get_node_names() else "alone")""")


def _hex(address: str) -> str:
    """/proc/net/udp's little-endian hex form of an IPv4 address."""
    return "".join(f"{int(b):02X}" for b in reversed(address.split(".")))


def _no_leftovers(net: hosts.HostNet) -> None:
    assert not hosts.existing_namespaces() & set(net.namespaces)
    assert subprocess.run(["ip", "link", "show", "dev", net.operator_link],
                          capture_output=True).returncode != 0


@pytest.mark.integration
@needs_hosts
def test_a_robot_participant_in_a_namespace_binds_only_its_test_address(tmp_path,
                                                                         domain_id) -> None:
    net = hosts.HostNet.create(tmp_path, 2)
    server = None
    try:
        h0 = dds.write_profiles(tmp_path / "h0", domain_id, None, net.address(0), net.address(0))
        h1 = dds.write_profiles(tmp_path / "h1", domain_id, h0.server_port, net.address(1),
                                net.address(0))
        server = subprocess.Popen(
            [*hosts.exec_prefix(net.namespace(0)), sys.executable, "-m",
             "swarm_world.discovery_server"], cwd=REPO, env=dds.environment(h0, "server"),
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        probe = subprocess.run([*hosts.exec_prefix(net.namespace(1)), sys.executable, "-c",
                                _PROBE_JOINED], cwd=REPO, env=dds.environment(h1, "client"),
                               capture_output=True, text=True, timeout=90)
        assert probe.returncode == 0, probe.stderr
        lines = probe.stdout.strip().splitlines()
        assert "joined" in lines, probe.stdout  # it found the server across the bridge
        report = json.loads(lines[-1])
        assert not [t for t in report["threads"] if t.startswith("dds.shm")], report
        assert report["addresses"] and set(report["addresses"]) == {_hex(net.address(1))}, \
            report
    finally:
        if server is not None and server.poll() is None:
            os.killpg(server.pid, signal.SIGINT)
            try:
                server.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)
                server.wait(10)
        net.remove()
    _no_leftovers(net)
