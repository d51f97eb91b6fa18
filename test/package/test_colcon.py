"""colcon builds the package like a ROS workspace; the installed executables run and publish."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from support.paths import REPO_ROOT as ROOT
from support.ros import DISCOVERY_DEADLINE_S, NodeProcess, child_env, make_recorder, spin_until

pytestmark = [pytest.mark.ros, pytest.mark.integration, pytest.mark.colcon]

PACKAGE_FILES = (
    "setup.py",
    "setup.cfg",
    "package.xml",
    "resource",
    "cormcts_ros",
    "msg_adapters",
    "config",
    "launch",
)
COLCON = Path(sys.executable).parent / "colcon"
BUILD_TIMEOUT_S = 600


def _workspace(tmp_path: Path) -> Path:
    """A colcon workspace with a copy of the package sources in src/cormcts_ros."""
    package = tmp_path / "ws" / "src" / "cormcts_ros"
    package.mkdir(parents=True)
    for name in PACKAGE_FILES:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(
                source, package / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc")
            )
        elif source.exists():
            shutil.copy2(source, package / name)
    return tmp_path / "ws"


def _installed(ws: Path, executable: str, *ros_args: str) -> list[str]:
    """Run an installed executable the way a user would: source install/setup.sh first."""
    command = (
        f'. "{ws}/install/setup.sh" && exec '
        f'"{ws}/install/cormcts_ros/lib/cormcts_ros/{executable}"'
    )
    return ["sh", "-c", command + "".join(f' "{a}"' for a in ros_args)]


@pytest.mark.skipif(
    not COLCON.exists(),
    reason="colcon is not installed here (pip install -r requirements-tools.txt)",
)
def test_colcon_build_and_run_installed_planner(tmp_path: Path, ros_domain: int) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    ws = _workspace(tmp_path)
    env = dict(os.environ, PATH=f"{COLCON.parent}:{os.environ.get('PATH', '')}")
    build = subprocess.run(
        [str(COLCON), "build", "--base-paths", "src"],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=BUILD_TIMEOUT_S,
    )
    assert build.returncode == 0, build.stdout[-4000:] + build.stderr[-4000:]
    prefix = ws / "install" / "cormcts_ros"
    for name in ("planner_node", "fake_perception"):
        assert os.access(prefix / "lib" / "cormcts_ros" / name, os.X_OK), name
    share = prefix / "share" / "cormcts_ros"
    assert (share / "package.xml").is_file() and (
        share / "config" / "scenarios" / "lane_end.yaml"
    ).is_file()
    assert (
        prefix / "share" / "ament_index" / "resource_index" / "packages" / "cormcts_ros"
    ).is_file()

    params = share / "config" / "planner.yaml"
    node_env = child_env(ros_domain)
    planner = NodeProcess(
        _installed(
            ws,
            "planner_node",
            "--ros-args",
            "--params-file",
            str(params),
            "-p",
            "scenario:=lane_end",
        ),
        node_env,
        tmp_path / "planner.log",
    ).start()
    perception = NodeProcess(
        _installed(ws, "fake_perception"), node_env, tmp_path / "perception.log"
    ).start()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    recorder = make_recorder(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    try:
        planned = lambda: [v for _, v in recorder.values if not v["fallback"]]  # noqa: E731
        # a fresh install compiles the kernels at startup (no numba cache yet): allow for it
        assert spin_until(executor, lambda: len(planned()) >= 5, DISCOVERY_DEADLINE_S + 90.0), (
            planner.output()[-3000:] + perception.output()[-3000:]
        )
        assert all(
            v["period_s"] == pytest.approx(0.1) for v in planned()
        )  # 10 Hz: from the params file
        assert recorder.maneuvers
    finally:
        planner_code = planner.stop()
        perception.stop()
        executor.shutdown()
        recorder.destroy_node()
        rclpy.try_shutdown(context=context)
    log = planner.output()
    assert f"package at {prefix}/lib/python" in log, log[
        -2000:
    ]  # the installed code ran, not the source tree
    assert f"({share}/config/scenarios/lane_end.yaml)" in log, log[
        -2000:
    ]  # scenario found via the ament index
    assert planner_code == 0, log[-2000:]
