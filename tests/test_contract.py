"""Names, validation, the motion model and the DDS profiles of the contract."""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest

from swarm_msgs_py import dds, names, validate
from swarm_msgs_py.convert import PoseArrayData
from swarm_msgs_py.errors import MessageError
from swarm_msgs_py.motion import arc_displacement


def test_names() -> None:
    assert names.robot_name(3) == "robot_3"
    assert names.robot_index("/robot_42") == 42
    assert names.robot_topic("robot_3", names.DETECTIONS) == "/robot_3/detections"
    assert names.base_link_frame("robot_3") == "robot_3/base_link"
    with pytest.raises(ValueError):
        names.robot_index("world")
    with pytest.raises(ValueError):
        names.robot_topic("robot_3", "secret")


def test_validation_names_the_topic() -> None:
    data = PoseArrayData(0, "robot_1/base_link", np.zeros((1, 3)), np.array([[0, 0, 0, 1.0]]))
    with pytest.raises(MessageError, match="/robot_2/detections: frame_id must be "):
        validate.require_frame(data, "robot_2/base_link", "/robot_2/detections")
    with pytest.raises(MessageError, match="beyond"):
        validate.require_within(np.array([[30.0, 0.0]]), 2.5, "/robot_2/detections")


def test_arc_displacement_matches_fine_integration() -> None:
    u, omega, dt = 0.4, 1.3, 0.1
    x = y = theta = 0.0
    for _ in range(10_000):
        x += u * np.cos(theta) * dt / 10_000
        y += u * np.sin(theta) * dt / 10_000
        theta += omega * dt / 10_000
    dx, dy, dtheta = arc_displacement(u, omega, dt)
    assert (float(dx), float(dy), float(dtheta)) == pytest.approx((x, y, theta), abs=1e-6)
    dx, dy, dtheta = arc_displacement(0.4, 0.0, 0.1)
    assert (float(dx), float(dy), float(dtheta)) == pytest.approx((0.04, 0.0, 0.0))


@pytest.mark.parametrize("role", dds.ROLES)
def test_profiles_confine_dds_to_loopback(tmp_path, role: str) -> None:
    config = dds.write_profiles(tmp_path, domain_id=7, server_port=17811)
    tree = ElementTree.parse(config.profile(role))
    text = ElementTree.tostring(tree.getroot(), encoding="unicode")
    namespace = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"
    addresses = [a.text for a in tree.iter(f"{namespace}address")]
    assert addresses and set(addresses) == {"127.0.0.1"}
    assert tree.find(f".//{namespace}useBuiltinTransports").text == "false"
    protocol = tree.find(f".//{namespace}discoveryProtocol").text
    assert protocol == {"server": "SERVER", "client": "CLIENT",
                        "super_client": "SUPER_CLIENT"}[role]
    assert "17811" in text
    env = dds.environment(config, role, base={"ROS_DISCOVERY_SERVER": "10.0.0.1:11811",
                                              "PATH": "/bin"})
    assert "ROS_DISCOVERY_SERVER" not in env and env["PATH"] == "/bin"
    assert env["ROS_DOMAIN_ID"] == "7" and env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(config.profile(role))
    # Not LOCALHOST: rmw_fastrtps would then add a shared-memory transport to the profile's.
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"


def test_domain_and_port_are_checked(tmp_path) -> None:
    with pytest.raises(ValueError, match="0..101"):
        dds.DdsConfig(150, 17811, tmp_path)
    port = dds.free_udp_port()
    assert 1024 <= port <= 65535
    assert "super_client.xml" in dds.shell_exports(dds.write_profiles(tmp_path, 3, port))
