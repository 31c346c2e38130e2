"""Test hosts without making any: names, addresses, profiles, host-link requests, refusals."""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree

import pytest

from swarm_cli import cli, hosts, run
from swarm_msgs_py import dds, messages
from swarm_msgs_py.errors import MessageError

NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"


def test_names_and_addresses_of_a_run() -> None:
    net = hosts.HostNet("ab12", 3, 7)
    assert net.namespaces == ["swarm-ab12-h0", "swarm-ab12-h1", "swarm-ab12-h2"]
    assert [net.address(h) for h in range(3)] == ["10.213.7.1", "10.213.7.2", "10.213.7.3"]
    assert net.operator_address == "10.213.7.254"
    # Linux interface names are at most 15 characters.
    assert all(len(n) <= 15 for n in (net.operator_link, net.port(199), hosts.BRIDGE,
                                      hosts.HOST_LINK, hosts.OPERATOR_PORT))
    assert [net.robot_host(i) for i in range(5)] == [1, 2, 1, 2, 1]  # never host 0
    record = net.record()
    assert record["namespaces"] == net.namespaces and record["ports"] == {"h1": "swp1",
                                                                          "h2": "swp2"}
    with pytest.raises(ValueError, match="2..200"):
        hosts.HostNet("ab12", 1, 7)
    assert hosts.parse_host("h2") == 2 and hosts.parse_host("3") == 3
    with pytest.raises(hosts.HostsError, match="not a host"):
        hosts.parse_host("world")


def test_a_host_profile_binds_only_its_test_address(tmp_path) -> None:
    host = dds.write_profiles(tmp_path / "h1", 5, 17811, "10.213.7.2", "10.213.7.1")
    assert not host.profile("server").exists()  # the server lives on host 0 only
    tree = ElementTree.parse(host.profile("client"))
    white = [a.text for w in tree.iter(f"{NS}interfaceWhiteList") for a in w]
    assert white == ["10.213.7.2"]
    server = [a.text for r in tree.iter(f"{NS}RemoteServer") for a in r.iter(f"{NS}address")]
    assert server == ["10.213.7.1"]
    h0 = dds.write_profiles(tmp_path / "h0", 5, 17811, "10.213.7.1", "10.213.7.1")
    listen = ElementTree.parse(h0.profile("server"))
    assert {a.text for a in listen.iter(f"{NS}address")} == {"10.213.7.1"}
    with pytest.raises(ValueError, match="own address"):
        dds.profile_xml("server", 17811, "10.213.7.2", "10.213.7.1")


def test_host_link_requests_round_trip() -> None:
    text = messages.host_link_request("cut", "h2", ["robot_1", "robot_3"])
    assert messages.parse_host_link(text) == ("cut", "h2", ["robot_1", "robot_3"])
    assert messages.parse_host_link("restored h1") == ("restored", "h1", [])
    with pytest.raises(MessageError, match="host_link"):
        messages.parse_host_link("unplug h1 robot_1")
    with pytest.raises(ValueError):
        messages.host_link_request("cut", "h 2", [])


def test_hosts_without_root_is_one_line_and_exit_2(monkeypatch, capsys) -> None:
    monkeypatch.setattr(hosts.os, "geteuid", lambda: 1000)
    assert "root" in hosts.why_unavailable()
    assert cli.main(["run", "--hosts", "2", "--robots", "2", "--max-time", "1"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and "root" in error and error.startswith("swarm run:")


@pytest.mark.parametrize("options, expected", [
    (dict(hosts=1, cut_host=1), "needs test hosts"),
    (dict(hosts=3, cut_host=3), "robot hosts are 1..2"),
    (dict(hosts=3, cut_host=0), "robot hosts are 1..2"),
    (dict(hosts=2, cut_at=5.0), "need --cut-host"),
    (dict(hosts=0), ">= 1"),
])
def test_cut_options_are_checked(options, expected) -> None:
    assert expected in run._hosts_problem(run.RunOptions(**options))
