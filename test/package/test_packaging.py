"""Package metadata that colcon and ros2 rely on: package.xml, setup.py, launch file."""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET

from support.paths import REPO_ROOT as ROOT

RUNTIME_DEPENDS = {
    "rclpy",
    "std_msgs",
    "nav_msgs",
    "geometry_msgs",
    "visualization_msgs",
    "diagnostic_msgs",
    "python3-numpy",
}


def test_package_xml_is_format_3_ament_python_with_real_dependencies() -> None:
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == "cormcts_ros"
    assert root.findtext("export/build_type") == "ament_python"
    assert RUNTIME_DEPENDS <= {e.text for e in root.iter("exec_depend")}


def test_package_xml_parses_with_catkin_pkg() -> None:
    from catkin_pkg.package import parse_package

    package = parse_package(str(ROOT / "package.xml"))
    package.validate()  # checks e.g. the maintainer e-mail
    assert package.name == "cormcts_ros"


def test_launch_file_is_valid_python_with_a_launch_description() -> None:
    tree = ast.parse((ROOT / "launch" / "cormcts_ros.launch.py").read_text(encoding="utf-8"))
    assert "generate_launch_description" in {
        n.name for n in tree.body if isinstance(n, ast.FunctionDef)
    }
