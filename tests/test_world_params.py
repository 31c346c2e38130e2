"""ros2_ws/params/world.yaml is the world node's declared parameters, with the same defaults
(a parameter the file lacks, or a default it contradicts, would be a second source of truth)."""

from __future__ import annotations

from pathlib import Path

import yaml

from swarm_world.world_node import _PARAMETERS

REPO = Path(__file__).resolve().parents[1]


def test_the_world_defaults_file_holds_every_declared_parameter_and_default() -> None:
    file = yaml.safe_load((REPO / "ros2_ws/params/world.yaml").read_text())["world"][
        "ros__parameters"]
    declared = {name: default for name, default, _, _ in _PARAMETERS}
    assert set(file) == set(declared)
    for name, default in declared.items():
        assert file[name] == default and type(file[name]) is type(default), name
