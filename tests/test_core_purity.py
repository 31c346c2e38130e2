"""The cores are pure: every core module imports with rclpy and the message packages unavailable."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CORE_PACKAGES = [REPO / "src/swarm_world/swarm_world/core",
                 REPO / "src/swarm_robot/swarm_robot/core"]
BLOCKED = ["rclpy", "geometry_msgs", "std_msgs", "rosgraph_msgs", "diagnostic_msgs",
           "visualization_msgs", "builtin_interfaces", "rcl_interfaces"]


def test_core_modules_import_without_ros() -> None:
    modules = [f"{package.parent.name}.core.{path.stem}" for package in CORE_PACKAGES
               for path in sorted(package.glob("*.py")) if path.stem != "__init__"]
    assert len(modules) >= 12
    program = "\n".join([
        "import importlib, sys",
        "class Blocker:",
        "    def find_spec(self, name, path=None, target=None):",
        f"        if name.split('.')[0] in {BLOCKED!r}:",
        "            raise ImportError(f'core imported {name}')",
        "sys.meta_path.insert(0, Blocker())",
        f"for module in {modules!r}:",
        "    importlib.import_module(module)",
        "print('ok', len(sys.modules))",
    ])
    result = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("ok")
