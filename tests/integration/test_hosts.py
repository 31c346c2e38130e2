"""Test hosts (network namespaces, ``scripts/swarm run --hosts``): DDS stays on the test
addresses, a swarm over hosts ends where the single-host one does, and a cut host's robots
stand still while the rest keep stepping, then rejoin.

Skipped where namespaces cannot be made (not root, no iproute2).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from swarm_cli import bagread, hosts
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


def _run_args(domain_id: int, run_dir: Path, *extra: str) -> list[str]:
    return ["run", "--robots", "6", "--seed", "4", "--no-stop", "--quiet", "--domain-id",
            str(domain_id), "--run-dir", str(run_dir), *extra]


def _removed(run_dir: Path) -> None:
    record = json.loads((run_dir / "hosts.json").read_text())
    assert not hosts.existing_namespaces() & set(record["namespaces"]), record
    assert subprocess.run(["ip", "link", "show", "dev", record["operator_link"]],
                          capture_output=True).returncode != 0


@pytest.mark.integration
@needs_hosts
def test_a_swarm_over_three_hosts_ends_where_the_single_host_one_does(tmp_path, domain_id,
                                                                     swarm_cli) -> None:
    # Lockstep with one seed fixes a run: where the processes live must not matter.
    single = swarm_cli(*_run_args(domain_id, tmp_path / "one", "--max-time", "5"), timeout=180)
    assert single.returncode == 0, single.stdout[-3000:]
    split = swarm_cli(*_run_args(domain_id, tmp_path / "two", "--max-time", "5", "--hosts",
                                 "3"), timeout=180)
    assert split.returncode == 0, split.stdout[-3000:]
    _removed(tmp_path / "two")
    placed = json.loads((tmp_path / "two" / "summary.json").read_text())["hosts"]["robots"]
    assert sorted(placed.values()) == [1, 1, 1, 2, 2, 2]  # the world alone on host 0
    one = bagread.last_frame(tmp_path / "one" / "bag")
    two = bagread.last_frame(tmp_path / "two" / "bag")
    assert one.stamp_ns == two.stamp_ns == 5_000_000_000
    assert one.names == two.names
    assert np.array_equal(one.xy, two.xy) and np.array_equal(one.yaw, two.yaw)


class _Swarm:
    """`scripts/swarm run` in the background; its output is collected as it comes, so a test
    can wait for a line (sim time during a cut runs at whatever speed the machine gives, so a
    test cannot pick a --max-time that ends the run just after the rejoin)."""

    def __init__(self, args: list[str]) -> None:
        self.lines: list[str] = []
        self.process = subprocess.Popen([sys.executable, str(REPO / "scripts" / "swarm"),
                                         *args], cwd=REPO, stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True,
                                        start_new_session=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.process.stdout:
            self.lines.append(line)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def wait_for(self, text: str, count: int = 1, timeout: float = 120.0) -> None:
        deadline = time.monotonic() + timeout
        while sum(text in line for line in self.lines) < count:
            assert self.process.poll() is None, f"the run ended:\n{self.output[-3000:]}"
            assert time.monotonic() < deadline, f"no {count}x {text!r}:\n{self.output[-3000:]}"
            time.sleep(0.2)

    def interrupt(self) -> int:
        """Ctrl-C, as a user would; SIGKILL only if it does not stop."""
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGINT)
        try:
            self.process.wait(120)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(10)
        self._reader.join(10)
        return self.process.returncode


@pytest.mark.integration
@needs_hosts
def test_a_cut_host_stands_still_while_the_rest_step_then_rejoins(tmp_path,
                                                                  domain_id) -> None:
    run_dir = tmp_path / "cut"
    # Cut for 6 s, longer than the world's failure_timeout (5 s): a dead robot would be
    # removed by then, a cut one must not be.
    args = [a for a in _run_args(domain_id, run_dir, "--max-time", "10000", "--hosts", "3",
                                 "--cut-host", "2", "--cut-at", "2", "--restore-after", "6")
            if a != "--quiet"]
    swarm = _Swarm(args)
    try:
        swarm.wait_for("rejoined", count=3, timeout=180)
        time.sleep(1.0)  # a few steps with everyone back
    finally:
        code = swarm.interrupt()
    assert code == 0, swarm.output[-3000:]  # a requested stop
    _removed(run_dir)
    placed = json.loads((run_dir / "summary.json").read_text())["hosts"]["robots"]
    cut_robots = sorted(r for r, h in placed.items() if h == 2)
    assert len(cut_robots) == 3
    bag = run_dir / "bag"
    events = bagread.events(bag)
    by_kind: dict[str, dict[str, int]] = {}
    for event in events:
        by_kind.setdefault(event.kind, {})[event.robot] = event.stamp_ns
    assert "failed" not in by_kind, events
    for kind in ("cut", "restored", "rejoined"):
        assert sorted(by_kind.get(kind, {})) == cut_robots, (kind, events)
    cut_ns = max(by_kind["cut"].values())
    restored_ns = min(by_kind["restored"].values())
    # The rest kept stepping: sim time went on while the host was cut off (6 wall s).
    assert restored_ns - cut_ns >= 1_500_000_000, events
    # The world holds silent robots still once a deadline passed: from two steps after the
    # cut (the step being answered, then the one that waits a deadline) to the restore.
    frames = [f for f in bagread.frames(bag) if cut_ns + 200_000_000 <= f.stamp_ns <= restored_ns]
    assert len(frames) >= 10
    index = [frames[0].names.index(r) for r in cut_robots]
    held = np.stack([f.xy[index] for f in frames])
    assert np.array_equal(held.min(axis=0), held.max(axis=0))
    # Each cut robot stopped itself within about a second (its watchdog), then resumed.
    for robot in cut_robots:
        log = (run_dir / "logs" / f"{robot}.log").read_text()
        silent = re.search(r"no readings from the world for ([0-9.]+) s", log)
        assert silent and float(silent.group(1)) < 1.5, log[-2000:]
        assert "readings again: resuming" in log, log[-2000:]


@pytest.mark.integration
@needs_hosts
def test_live_cut_and_restore_then_ctrl_c_leaves_nothing(tmp_path, domain_id,
                                                        swarm_cli) -> None:
    run_dir = tmp_path / "live"
    args = [a for a in _run_args(domain_id, run_dir, "--max-time", "10000", "--hosts", "2")
            if a != "--quiet"]
    swarm = _Swarm(args)
    try:
        swarm.wait_for("robots discovered", timeout=120)
        cut = swarm_cli("cut", "h1", "--run-dir", str(run_dir), timeout=90)
        assert cut.returncode == 0 and " cut " in cut.stdout, cut.stdout
        assert json.loads((run_dir / "hosts.json").read_text())["cut"] == [1]
        restore = swarm_cli("restore", "h1", "--run-dir", str(run_dir), timeout=90)
        assert restore.returncode == 0 and " restored " in restore.stdout, restore.stdout
        assert json.loads((run_dir / "hosts.json").read_text())["cut"] == []
        wrong = swarm_cli("cut", "h0", "--run-dir", str(run_dir), timeout=60)
        assert wrong.returncode == 2 and "robot hosts are h1..h1" in wrong.stdout
        swarm.wait_for("rejoined", count=6, timeout=60)
    finally:
        code = swarm.interrupt()  # Ctrl-C
    assert code == 0, swarm.output[-3000:]  # a requested stop
    _removed(run_dir)
    kinds = {}
    for event in bagread.events(run_dir / "bag"):
        kinds.setdefault(event.kind, set()).add(event.robot)
    robots = {f"robot_{i}" for i in range(6)}
    assert kinds.get("cut") == robots and kinds.get("restored") == robots, kinds
    assert kinds.get("rejoined") == robots and "failed" not in kinds, kinds


@pytest.mark.integration
@needs_hosts
def test_clean_removes_the_test_hosts_of_a_crashed_run(tmp_path, swarm_cli) -> None:
    net = hosts.HostNet.create(tmp_path, 3)  # as a crashed orchestrator leaves them
    sleeper = subprocess.Popen([*hosts.exec_prefix(net.namespace(1)), sys.executable, "-c",
                                "import time; time.sleep(600)"], start_new_session=True)
    try:
        assert set(net.namespaces) <= hosts.existing_namespaces()
        result = swarm_cli("clean", str(tmp_path), timeout=60)
        assert result.returncode == 0, result.stdout
        assert f"pid {sleeper.pid}" in result.stdout and net.namespace(2) in result.stdout
        assert sleeper.wait(10) == -signal.SIGKILL
    finally:
        if sleeper.poll() is None:
            os.killpg(sleeper.pid, signal.SIGKILL)
            sleeper.wait(10)
        net.remove()
    _no_leftovers(net)
