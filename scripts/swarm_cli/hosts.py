"""Test hosts on one machine: network namespaces joined by a bridge (``swarm run --hosts K``).

The layout of one run (``docs/hosts.md``), with ``<id>`` the run's four hex digits and ``b`` its
subnet byte:

* namespaces ``swarm-<id>-h0`` .. ``swarm-<id>-h<K-1>``, each with ``lo`` up;
* in h0 a bridge ``swbr0`` holding 10.213.b.1/24 (the world and the discovery server bind it);
* for each host i >= 1 a veth pair: ``swp<i>`` in h0, a port of the bridge (the "switch port"
  a cut takes down), and ``swl0`` in host i holding 10.213.b.<i+1>/24;
* one veth pair ``sw<id>op`` (root namespace, 10.213.b.254/24) to ``swpop`` in h0, so that the
  orchestrator's own ROS node, ``scripts/swarm cut`` and a user's ``ros2`` can join.

Nothing else: the namespaces have no default route and no other link, so no packet of theirs
can reach eth0, and every DDS participant white-lists its own host's test address only
(``swarm_msgs_py.dds``). Deleting the namespaces deletes every link made here (a veth pair dies
with either end's namespace). What was made is written to ``hosts.json`` in the run folder
first, so that :func:`clean` can remove a crashed run's leftovers by those recorded names.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import secrets
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from swarm_msgs_py import dds, names

CLONE_NEWNET = 0x40000000
NETNS_DIR = Path("/run/netns")
PREFIX = "10.213"
BRIDGE = "swbr0"
HOST_LINK = "swl0"  # a host's own end, inside its namespace
OPERATOR_PORT = "swpop"
OPERATOR_HOST = 254


class HostsError(RuntimeError):
    """Test hosts cannot be made or changed; the message is one readable line."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)
    if check and result.returncode != 0:
        raise HostsError(f"ip {' '.join(args)}: {result.stderr.strip() or result.returncode}")
    return result


def why_unavailable() -> str | None:
    """Why test hosts cannot be made here, or None if they can."""
    if os.geteuid() != 0:
        return "test hosts need root (network namespaces, veth pairs, a bridge); run as root"
    try:
        _ip("-V")
    except (OSError, HostsError) as error:
        return f"test hosts need iproute2's `ip`: {error}"
    return None


def enter(namespace: str) -> None:
    """Move the calling thread into network namespace ``namespace`` (setns(2) on its
    /run/netns file). Call it in a fresh, single-threaded child before it starts DDS."""
    fd = os.open(NETNS_DIR / namespace, os.O_RDONLY | os.O_CLOEXEC)
    try:
        setns = getattr(os, "setns", None)  # Python 3.12+
        if setns is not None:
            setns(fd, CLONE_NEWNET)
            return
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.setns(fd, CLONE_NEWNET) != 0:
            errno = ctypes.get_errno()
            raise OSError(errno, f"setns into {namespace}: {os.strerror(errno)}")
    finally:
        os.close(fd)


def exec_prefix(namespace: str) -> list[str]:
    """argv prefix that runs a command inside ``namespace`` (``ip netns exec`` execs in place,
    so the PID of a Popen'd child is the PID of the command)."""
    return ["ip", "netns", "exec", namespace]


def _used_subnets() -> set[int]:
    """Third bytes of the 10.213.x.0/24 subnets the root namespace already routes."""
    used = set()
    for line in _ip("-4", "route", "show").stdout.splitlines():
        head = line.split()[0] if line.split() else ""
        if head.startswith(PREFIX + "."):
            with contextlib.suppress(ValueError, IndexError):
                used.add(int(head.split(".")[2]))
    return used


@dataclass(frozen=True)
class HostNet:
    """The test hosts of one run: names and addresses, derived from ``run_id`` and ``subnet``."""

    run_id: str
    hosts: int
    subnet: int

    def __post_init__(self) -> None:
        if not 2 <= self.hosts <= 200:
            raise ValueError(f"--hosts must be in 2..200, got {self.hosts}")
        if not 1 <= self.subnet <= 254:
            raise ValueError(f"subnet byte must be in 1..254, got {self.subnet}")

    def namespace(self, host: int) -> str:
        return f"swarm-{self.run_id}-h{host}"

    def address(self, host: int) -> str:
        """Test address of host ``host`` (host 0 is .1, host i is .i+1)."""
        return f"{PREFIX}.{self.subnet}.{host + 1}"

    @property
    def operator_address(self) -> str:
        return f"{PREFIX}.{self.subnet}.{OPERATOR_HOST}"

    @property
    def operator_link(self) -> str:
        return f"sw{self.run_id}op"  # in the root namespace: unique per run, <= 15 characters

    @staticmethod
    def port(host: int) -> str:
        """The bridge port (in h0) that links host ``host``; a cut takes it down."""
        return f"swp{host}"

    @property
    def namespaces(self) -> list[str]:
        return [self.namespace(h) for h in range(self.hosts)]

    def robot_host(self, index: int) -> int:
        """Host of robot ``index``: robots go round hosts 1..K-1."""
        return 1 + index % (self.hosts - 1)

    def record(self) -> dict:
        return {"run_id": self.run_id, "hosts": self.hosts, "subnet": self.subnet,
                "namespaces": self.namespaces, "operator_link": self.operator_link,
                "addresses": {f"h{h}": self.address(h) for h in range(self.hosts)},
                "ports": {f"h{h}": self.port(h) for h in range(1, self.hosts)}}

    # -- making and removing --------------------------------------------------------------

    @classmethod
    def create(cls, run_dir: Path, hosts: int) -> HostNet:
        """Make the namespaces and links of a new run; ``hosts.json`` is written before any."""
        reason = why_unavailable()
        if reason:
            raise HostsError(reason)
        used = _used_subnets()
        free = [b for b in range(1, 254) if b not in used]
        if not free:
            raise HostsError(f"no free {PREFIX}.x.0/24 subnet left in the root namespace")
        net = cls(secrets.token_hex(2), hosts, free[0])
        state = run_dir / "hosts.json"
        state.write_text(json.dumps({**net.record(), "robots": {}, "cut": []}, indent=1))
        try:
            net._build()
        except BaseException:
            net.remove()
            raise
        return net

    def _build(self) -> None:
        h0 = self.namespace(0)
        for namespace in self.namespaces:
            _ip("netns", "add", namespace)
            _ip("-n", namespace, "link", "set", "lo", "up")
        _ip("-n", h0, "link", "add", BRIDGE, "type", "bridge")
        _ip("-n", h0, "addr", "add", f"{self.address(0)}/24", "dev", BRIDGE)
        _ip("-n", h0, "link", "set", BRIDGE, "up")
        for host in range(1, self.hosts):
            namespace = self.namespace(host)
            _ip("-n", h0, "link", "add", self.port(host), "type", "veth", "peer", "name",
                HOST_LINK, "netns", namespace)
            _ip("-n", h0, "link", "set", self.port(host), "master", BRIDGE, "up")
            _ip("-n", namespace, "addr", "add", f"{self.address(host)}/24", "dev", HOST_LINK)
            _ip("-n", namespace, "link", "set", HOST_LINK, "up")
        _ip("link", "add", self.operator_link, "type", "veth", "peer", "name", OPERATOR_PORT,
            "netns", h0)
        _ip("-n", h0, "link", "set", OPERATOR_PORT, "master", BRIDGE, "up")
        _ip("addr", "add", f"{self.operator_address}/24", "dev", self.operator_link)
        _ip("link", "set", self.operator_link, "up")

    def remove(self) -> list[str]:
        """Delete every namespace and link of this run that still exists; returns their names.
        Idempotent, and quiet about what is already gone."""
        return remove_recorded(self.record())

    # -- cutting ----------------------------------------------------------------------------

    def set_link(self, host: int, up: bool) -> None:
        """Take host ``host``'s bridge port down (a cut) or up (a restore)."""
        if not 1 <= host < self.hosts:
            raise HostsError(f"no host h{host} to cut: robot hosts are h1..h{self.hosts - 1}")
        _ip("-n", self.namespace(0), "link", "set", self.port(host), "up" if up else "down")

    @classmethod
    def load(cls, run_dir: Path) -> HostNet:
        state = run_dir / "hosts.json"
        if not state.exists():
            raise HostsError(f"{run_dir} was not run with --hosts (no hosts.json)")
        record = json.loads(state.read_text())
        return cls(record["run_id"], record["hosts"], record["subnet"])


def update_state(run_dir: Path, **changes) -> dict:
    """Change keys of a run's ``hosts.json`` (``robots``: robot -> host, ``cut``: hosts)."""
    state = run_dir / "hosts.json"
    record = json.loads(state.read_text())
    record.update(changes)
    temporary = state.with_suffix(".tmp")
    temporary.write_text(json.dumps(record, indent=1))
    temporary.replace(state)
    return record


def existing_namespaces() -> set[str]:
    result = _ip("netns", "list", check=False)
    return {line.split()[0] for line in result.stdout.splitlines() if line.strip()}


def remove_recorded(record: dict) -> list[str]:
    """Delete the namespaces and the root-namespace link named in a ``hosts.json`` record."""
    removed = []
    present = existing_namespaces()
    link = record.get("operator_link")
    if link and _ip("link", "show", "dev", link, check=False).returncode == 0:
        _ip("link", "del", "dev", link, check=False)
        removed.append(link)
    for namespace in record.get("namespaces", []):
        if namespace in present:
            _ip("netns", "del", namespace, check=False)
            removed.append(namespace)
    return removed


def namespace_pids(namespace: str) -> list[int]:
    """PIDs of the processes still inside one of our recorded namespaces."""
    result = _ip("netns", "pids", namespace, check=False)
    return [int(p) for p in result.stdout.split() if p.isdigit()]


def clean(run_dir: Path) -> list[str]:
    """Remove what a crashed ``--hosts`` run left: processes still inside its recorded
    namespaces (by PID), then the namespaces and links. Returns what was removed."""
    state = run_dir / "hosts.json"
    if not state.exists():
        return []
    record = json.loads(state.read_text())
    if os.geteuid() != 0:
        present = existing_namespaces() & set(record.get("namespaces", []))
        return [f"(not root: cannot remove {' '.join(sorted(present))})"] if present else []
    ended = []
    present = existing_namespaces()
    for namespace in record.get("namespaces", []):
        if namespace not in present:
            continue
        # What pids.json listed was just SIGKILLed (procs.clean): give it a moment to go.
        deadline = time.monotonic() + 2.0
        while namespace_pids(namespace) and time.monotonic() < deadline:
            time.sleep(0.1)
        for pid in namespace_pids(namespace):
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(pid, 9)
                ended.append(f"pid {pid}")
    return ended + remove_recorded(record)


@dataclass
class Layout:
    """Where each process of a run lives and which DDS profiles it runs with.

    Attributes:
        operator: profiles in ``<run>/dds`` for the root namespace: the orchestrator's own
            node, ``scripts/swarm kill/spawn/cut``, a user's ``ros2`` (``ros2_env.sh``).
        configs: profiles of each host (host 0: discovery server and world); on one host,
            just ``[operator]``.
        net: the test hosts, or None on one host (loopback).
    """

    operator: dds.DdsConfig
    configs: list[dds.DdsConfig]
    net: HostNet | None = None

    @classmethod
    def create(cls, run_dir: Path, hosts: int, domain_id: int,
               server_port: int | None = None) -> Layout:
        """One host: loopback profiles in ``dds/``. K hosts: the namespaces (removed again if
        anything fails), operator profiles in ``dds/`` and each host's in ``dds/h<i>``."""
        profiles = run_dir / "dds"
        if hosts <= 1:
            config = dds.write_profiles(profiles, domain_id, server_port)
            return cls(config, [config])
        net = HostNet.create(run_dir, hosts)
        try:
            server = net.address(0)
            operator = dds.write_profiles(profiles, domain_id, server_port,
                                          net.operator_address, server)
            configs = [dds.write_profiles(profiles / f"h{h}", domain_id, operator.server_port,
                                          net.address(h), server) for h in range(hosts)]
        except BaseException:
            net.remove()
            raise
        return cls(operator, configs, net)

    def netns(self, host: int) -> str | None:
        return self.net.namespace(host) if self.net is not None else None

    def robot_host(self, name: str) -> int:
        return self.net.robot_host(names.robot_index(name)) if self.net is not None else 0

    def env(self, host: int, role: str, extra: dict[str, str]) -> dict[str, str]:
        return {**dds.environment(self.configs[host], role), **extra}

    def describe(self) -> str:
        if self.net is None:
            return f"discovery server {dds.LOOPBACK}:{self.operator.server_port}"
        return (f"{self.net.hosts} test hosts {PREFIX}.{self.net.subnet}.0/24 (namespaces "
                f"{self.net.namespace(0)}..h{self.net.hosts - 1}), discovery server "
                f"{self.net.address(0)}:{self.operator.server_port}")

    def remove(self) -> list[str]:
        return self.net.remove() if self.net is not None else []


class CutSchedule:
    """``--cut-host H --cut-at T [--restore-after S]``: cut host H's link once sim time
    reaches T, restore it S wall seconds later (never without S)."""

    def __init__(self, run_dir: Path, net: HostNet, host: int, cut_at: float,
                 restore_after: float | None, robots_on: Callable[[int], list[str]],
                 report: Callable[[str, str, list[str]], None]) -> None:
        if not 1 <= host < net.hosts:
            raise HostsError(f"--cut-host {host}: robot hosts are 1..{net.hosts - 1}")
        self.run_dir, self.net, self.host = run_dir, net, host
        self.cut_at, self.restore_after = cut_at, restore_after
        self.robots_on, self.report = robots_on, report
        self.cut_wall: float | None = None
        self.restored = False
        self.log: list[str] = []

    def update(self, status: dict[str, str], now: float) -> list[str]:
        """Act if it is time; returns the lines to show."""
        before = len(self.log)
        if (self.cut_wall is None and status.get("phase") == "running"
                and float(status.get("sim_time", 0.0)) >= self.cut_at):
            self.log.append(cut(self.run_dir, self.net, self.host, self.robots_on(self.host),
                                self.report, status))
            self.cut_wall = now
        elif (self.cut_wall is not None and not self.restored
              and self.restore_after is not None and now - self.cut_wall >= self.restore_after):
            self.log.append(restore(self.run_dir, self.net, self.host,
                                    self.robots_on(self.host), self.report, status))
            self.restored = True
        return self.log[before:]


def cut(run_dir: Path, net: HostNet, host: int, robots: list[str],
        report: Callable[[str, str, list[str]], None], status: dict | None = None) -> str:
    """Take host ``host``'s link down, then tell the world (which records the event)."""
    net.set_link(host, up=False)
    state = json.loads((run_dir / "hosts.json").read_text())
    update_state(run_dir, cut=sorted(set(state.get("cut", [])) | {host}))
    report("cut", f"h{host}", robots)
    return (f"{_when(status)}link of host h{host} ({net.address(host)}) down: "
            f"{' '.join(robots) or 'no robots'} cut off")


def restore(run_dir: Path, net: HostNet, host: int, robots: list[str],
            report: Callable[[str, str, list[str]], None], status: dict | None = None) -> str:
    """Bring host ``host``'s link back up, then tell the world."""
    net.set_link(host, up=True)
    state = json.loads((run_dir / "hosts.json").read_text())
    update_state(run_dir, cut=sorted(set(state.get("cut", [])) - {host}))
    report("restored", f"h{host}", robots)
    return (f"{_when(status)}link of host h{host} up again: "
            f"{' '.join(robots) or 'no robots'} may rejoin")


def _when(status: dict | None) -> str:
    return f"t = {float(status['sim_time']):.1f} s: " if status and "sim_time" in status else ""


def parse_host(text: str) -> int:
    """``h2`` or ``2`` -> 2."""
    try:
        return int(text[1:] if text.lower().startswith("h") else text)
    except ValueError:
        raise HostsError(f"not a host: {text!r} (expected h<k> or <k>)") from None
