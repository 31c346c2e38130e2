"""The DDS configuration of every swarm process, in one place: loopback only, 120+ participants.

Why a discovery server. Jazzy's default discovery multicasts on every interface, which is not
allowed here. ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone finds only 32 processes
(rmw_fastrtps probes ``maxInitialPeersRange`` = 32 participant ports). Simple discovery with a
wider unicast range works, but every participant then pings every port: 22% of two cores idle
with 120 robots, measured. A Fast DDS discovery server on 127.0.0.1 costs ~1.5% idle and found
120 of 120 processes in our measurements (``docs/dds.md``).

What the profiles pin down:

* one UDPv4 transport, white-listed to 127.0.0.1, and no built-in transports: nothing is sent or
  bound anywhere but loopback, and no shared-memory segments are left in /dev/shm by a robot
  that is killed with SIGKILL (a fault we inject on purpose);
* 4 MiB socket buffers (the kernel caps them at ``net.core.rmem_max``): the server receives
  bursts from every client at start-up;
* ``mutation_tries`` 1000: Fast DDS picks a participant id by trying ports one after another and
  gives up after 100 by default, which caps a domain at ~100 processes per host;
* data sharing off in the default writer and reader profiles: Fast DDS otherwise shares
  bounded samples (Twist, Clock) through /dev/shm segments, which a SIGKILLed robot leaves
  behind, and we saw a writer's thread spin at 20% CPU once its peers were gone;
* discovery protocol CLIENT (robots, world, supervisor), SERVER (one process,
  ``swarm_world.discovery_server``) or SUPER_CLIENT (a user's ``ros2`` CLI, graph tests), which
  sees the whole graph where a CLIENT only learns what it needs.

The server's port is chosen per run (a free UDP port on 127.0.0.1, unless given), so that runs,
tests and a user's other ROS work never meet.

Test hosts (``scripts/swarm run --hosts K``, ``docs/hosts.md``): every process then lives in a
network namespace of its own test host, and its profiles white-list that host's test address
instead of 127.0.0.1 (``address``), with the discovery server at host 0's test address
(``server_address``). Loopback stays the default.
"""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass
from pathlib import Path

# GUID prefix of server 0, as Fast DDS derives it for ROS_DISCOVERY_SERVER; any fixed value works.
SERVER_PREFIX = "44.53.00.5f.45.50.52.4f.53.49.4d.41"
LOOPBACK = "127.0.0.1"
SOCKET_BUFFER_BYTES = 4 * 1024 * 1024
MUTATION_TRIES = 1000

ROLES = ("server", "client", "super_client")

# Variables that would override or fight the profiles if a user had them set.
_CONFLICTING = (
    "ROS_DISCOVERY_SERVER",
    "ROS_SUPER_CLIENT",
    "ROS_STATIC_PEERS",
    "ROS_LOCALHOST_ONLY",
    "RMW_FASTRTPS_USE_QOS_FROM_XML",
    "FASTDDS_DEFAULT_PROFILES_FILE",
    "FASTDDS_ENVIRONMENT_FILE",
)


@dataclass(frozen=True)
class DdsConfig:
    """Where a swarm's DDS lives.

    Attributes:
        domain_id: ROS_DOMAIN_ID of every process of the swarm (0-101 keeps clear of the
            ephemeral port range).
        server_port: UDP port of the discovery server on 127.0.0.1.
        profile_dir: folder holding the three XML profiles.
        address: the only IPv4 address this process's DDS binds and sends from.
        server_address: where the discovery server listens.
    """

    domain_id: int
    server_port: int
    profile_dir: Path
    address: str = LOOPBACK
    server_address: str = LOOPBACK

    def __post_init__(self) -> None:
        if not 0 <= self.domain_id <= 101:
            raise ValueError(f"ROS_DOMAIN_ID must be in 0..101, got {self.domain_id}")
        if not 1024 <= self.server_port <= 65535:
            raise ValueError(f"discovery server port must be in 1024..65535, got "
                             f"{self.server_port}")

    def profile(self, role: str) -> Path:
        """Path of the XML profile for ``role`` (server, client or super_client)."""
        if role not in ROLES:
            raise ValueError(f"unknown DDS role {role!r}; expected one of {ROLES}")
        return self.profile_dir / f"{role}.xml"


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nothing holds right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind((LOOPBACK, 0))
        return probe.getsockname()[1]


# A domain is reserved by binding 127.0.0.1:(DOMAIN_GUARD_BASE + domain) over TCP, in the style
# of ament's domain_coordinator: the reservation lasts exactly as long as the process holding
# the socket, and the kernel arbitrates between swarms, test runs and anything else using it.
DOMAIN_GUARD_BASE = 22119
DOMAINS = range(1, 102)  # 0 is everybody's default; above 101 the ports reach the ephemeral range


def reserve_domain(domain: int | None = None) -> tuple[int, socket.socket] | None:
    """Reserve a ROS_DOMAIN_ID that no other swarm or test run on this machine holds.

    With ``domain`` None, a free one is picked at random from 1..101; otherwise that one is
    tried. Returns (domain, guard socket): keep the socket open for as long as the domain is
    used. None if none (or not the one asked for) is free.
    """
    import random

    candidates = [domain] if domain is not None else random.sample(DOMAINS, len(DOMAINS))
    for candidate in candidates:
        guard = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            guard.bind((LOOPBACK, DOMAIN_GUARD_BASE + candidate))
        except OSError:
            guard.close()
            continue
        return candidate, guard
    return None


def _transport(address: str) -> str:
    return f"""  <transport_descriptors>
    <transport_descriptor>
      <transport_id>swarm_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>{address}</address></interfaceWhiteList>
      <sendBufferSize>{SOCKET_BUFFER_BYTES}</sendBufferSize>
      <receiveBufferSize>{SOCKET_BUFFER_BYTES}</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>"""


def _endpoints() -> str:
    return """  <data_writer profile_name="swarm_writer" is_default_profile="true">
    <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
  </data_writer>
  <data_reader profile_name="swarm_reader" is_default_profile="true">
    <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
  </data_reader>"""


def _locator(port: int, address: str = LOOPBACK) -> str:
    return (f"<metatrafficUnicastLocatorList><locator><udpv4><address>{address}</address>"
            f"<port>{port}</port></udpv4></locator></metatrafficUnicastLocatorList>")


def profile_xml(role: str, server_port: int, address: str = LOOPBACK,
                server_address: str = LOOPBACK) -> str:
    """The Fast DDS XML profile of one role, bound to ``address`` only."""
    if role == "server":
        prefix = f"\n      <prefix>{SERVER_PREFIX}</prefix>"
        discovery = "<discoveryProtocol>SERVER</discoveryProtocol>"
        if server_address != address:
            raise ValueError(f"the discovery server listens on its own address: "
                             f"server_address {server_address} != address {address}")
        listen = "\n        " + _locator(server_port, server_address)
    elif role in ("client", "super_client"):
        prefix = ""
        protocol = "CLIENT" if role == "client" else "SUPER_CLIENT"
        discovery = (f"<discoveryProtocol>{protocol}</discoveryProtocol>"
                     f"<discoveryServersList><RemoteServer prefix=\"{SERVER_PREFIX}\">"
                     f"{_locator(server_port, server_address)}</RemoteServer>"
                     f"</discoveryServersList>")
        listen = ""
    else:
        raise ValueError(f"unknown DDS role {role!r}; expected one of {ROLES}")
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- Written by swarm_msgs_py.dds for role '{role}'; see that module for why. -->
<dds>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
{_transport(address)}
  <participant profile_name="swarm_{role}" is_default_profile="true">
    <rtps>{prefix}
      <userTransports><transport_id>swarm_loopback_udp</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>{discovery}</discovery_config>{listen}
        <mutation_tries>{MUTATION_TRIES}</mutation_tries>
      </builtin>
    </rtps>
  </participant>
{_endpoints()}
</profiles>
</dds>
"""


def write_profiles(profile_dir: Path, domain_id: int, server_port: int | None = None,
                   address: str = LOOPBACK, server_address: str = LOOPBACK) -> DdsConfig:
    """Write the server, client and super-client profiles of a swarm into ``profile_dir``.

    ``address`` is the one address the processes using these profiles bind (127.0.0.1, or a
    test host's address); ``server_address`` is the discovery server's. The server profile is
    written only where the server lives (``address == server_address``).
    """
    config = DdsConfig(domain_id, server_port or free_udp_port(), Path(profile_dir).resolve(),
                       address, server_address)
    config.profile_dir.mkdir(parents=True, exist_ok=True)
    for role in ROLES:
        if role == "server" and address != server_address:
            continue
        config.profile(role).write_text(profile_xml(role, config.server_port, address,
                                                    server_address))
    return config


def environment(config: DdsConfig, role: str, base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment a swarm process of ``role`` must run with.

    Every role runs with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``: the profile alone
    confines it. With LOCALHOST, rmw_fastrtps replaces the profile's transports with its own
    loopback UDP *plus a shared-memory transport* (measured: ``dds.shm.*`` threads and
    ``/dev/shm/fastrtps_*`` files). A robot killed with SIGKILL then leaves a locked
    shared-memory port behind, and every participant that writes to it blocks in
    ``SharedMemManager::Port::regenerate_port`` (seen as whole groups of robots falling silent
    after a restart, and an orchestrator hanging at exit). The server could not have LOCALHOST
    anyway: rmw_fastrtps then adds a default unicast locator beside the server's fixed one and
    Fast DDS refuses to start it ("wasn't able to allocate the specified listening port").
    """
    env = dict(os.environ if base is None else base)
    for name in _CONFLICTING:
        env.pop(name, None)
    env["ROS_DOMAIN_ID"] = str(config.domain_id)
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config.profile(role))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    return env


def shell_exports(config: DdsConfig) -> str:
    """A sourceable script that lets a user's own ``ros2`` CLI see a running swarm."""
    return f"""# Source this to inspect the running swarm with your own ROS 2 Jazzy tools, e.g.
#   source {config.profile_dir.parent}/ros2_env.sh && ros2 topic list
# The daemon keeps the discovery settings it was started with, hence the restart.
export ROS_DOMAIN_ID={config.domain_id}
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export FASTRTPS_DEFAULT_PROFILES_FILE={config.profile('super_client')}
export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT   # the profile confines DDS to {config.address}
unset {' '.join(_CONFLICTING)}
ros2 daemon stop >/dev/null 2>&1 || true
"""
