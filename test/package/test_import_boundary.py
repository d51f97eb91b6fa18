"""The planner core (and the other pure modules) import no rclpy and no ROS message package."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

ROS_MODULE_PREFIXES = (
    "rclpy",
    "rcl_interfaces",
    "builtin_interfaces",
    "std_msgs",
    "nav_msgs",
    "geometry_msgs",
    "visualization_msgs",
    "diagnostic_msgs",
    "rosidl",
    "rpyutils",
    "ament_index_python",
)
PROBE = """
import json, sys
import {module}
print(json.dumps(sorted(sys.modules)))
"""


def _modules_after_import(module: str) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(module=module)],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _ros_modules(modules: list[str]) -> list[str]:
    return [
        m
        for m in modules
        if m.split(".")[0] in ROS_MODULE_PREFIXES or m.endswith(".msg") or ".msg." in m
    ]


@pytest.mark.parametrize(
    "module",
    [
        "cormcts_ros.planner",
        "cormcts_ros.worlds.scenario",
        "cormcts_ros.worlds.fake_world",
        "cormcts_ros.ros.env",
    ],
)
def test_pure_module_imports_no_ros(module: str) -> None:
    modules = _modules_after_import(module)
    assert module in modules
    assert _ros_modules(modules) == []


def test_probe_detects_ros_imports() -> None:
    """The check above would notice rclpy: importing the node module pulls it in."""
    assert "rclpy" in _ros_modules(_modules_after_import("cormcts_ros.ros.planner_node"))
