"""The nodes on their own (as `ros2 run` starts them): a bad scenario or parameter is one line
on stderr, exit 2, no traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from swarm_msgs_py import dds

pytestmark = pytest.mark.integration

BAD_SCENARIO = ("robots: 0\nfree_space: {exterior: {rect: [0, 0, 5, 5]}}\n"
                "placement: {region: {rect: [0, 0, 5, 5]}}\n")


@pytest.fixture
def env(tmp_path, domain_id) -> dict[str, str]:
    config = dds.write_profiles(tmp_path / "dds", domain_id)
    return {**dds.environment(config, "client"), "ROS_LOG_DIR": str(tmp_path / "ros")}


@pytest.mark.parametrize("module, args, expected", [
    ("swarm_world.world_node", ["-p", "scenario_file:={tmp}/bad.yaml"],
     "world: scenario bad.yaml: robots: must be > 0, got 0"),
    ("swarm_world.world_node", ["-p", "scenario_file:={tmp}/missing.yaml"],
     "world: scenario {tmp}/missing.yaml: no such file"),
    ("swarm_world.world_node", ["-p", "scenario_file:={tmp}/bad.yaml", "-p",
                                "step_deadline:=-1.0"],
     "world: Invalid parameter value (-1.0) for parameter. Reason: Parameter step_deadline out "
     "of range"),
    ("swarm_world.world_node", ["-p", "step_deadline:=soon"],
     "world: Trying to set parameter 'step_deadline' to 'soon' of type 'STRING', expecting "
     "type 'DOUBLE'"),
    ("swarm_robot.robot_node", ["-r", "__ns:=/robot_0", "-p", "max_speed:=-1.0"],
     "robot: max_speed must be > 0, got -1.0"),
    ("swarm_robot.robot_node", ["-r", "__ns:=/robot_0", "-p", "law:=7"],
     "robot: Trying to set parameter 'law' to '7' of type 'INTEGER', expecting type 'STRING'"),
    ("swarm_robot.robot_node", ["-r", "__ns:=/robot_0", "-p", "watchdog_timeout:=-2.0"],
     "robot: watchdog_timeout must be >= 0 s, got -2.0"),
    ("swarm_robot.robot_node", ["-r", "__ns:=/robot_0", "-p", "lattice.move_gain:=0"],
     "robot: lattice: move_gain must be >= 1, got 0"),
])
def test_bad_parameters_are_one_line(tmp_path, env, module, args, expected) -> None:
    (tmp_path / "bad.yaml").write_text(BAD_SCENARIO)
    args = [a.format(tmp=tmp_path) for a in args]
    result = subprocess.run([sys.executable, "-m", module, "--ros-args", *args], env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(expected.format(tmp=tmp_path)), lines
