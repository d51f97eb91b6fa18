"""Shared test setup: LOCALHOST discovery and a private ROS domain for every test process.

Runs before any test module imports rclpy, so every context created in a test, and
every child process started with :func:`support.ros.child_env`, uses
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` that no other
process on the machine holds (see :mod:`cormcts_ros.ros.env`; pytest-xdist workers
each claim their own).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterator

import pytest

from cormcts_ros.ros import env as ros_env

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = ros_env.DISCOVERY_RANGE
os.environ["ROS_DOMAIN_ID"] = str(ros_env.claim_domain_id())
os.environ["AMENT_PREFIX_PATH"] = ros_env.ament_prefixes()
os.environ.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")


@pytest.fixture
def ros_domain() -> Iterator[int]:
    """A domain id of its own for one test's child processes (released afterwards)."""
    domain_id = ros_env.claim_domain_id()
    try:
        yield domain_id
    finally:
        ros_env.release_domain_id(domain_id)


@pytest.fixture
def ros_context(request: pytest.FixtureRequest) -> Iterator[object]:
    """A private, initialised rclpy Context; ``@pytest.mark.ros_args([...])`` passes ROS args."""
    import rclpy

    marker = request.node.get_closest_marker("ros_args")
    args = ["--ros-args", *marker.args[0]] if marker else []
    context = rclpy.Context()
    rclpy.init(context=context, args=args)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "ros_args(args): ROS arguments for the ros_context fixture")


@pytest.fixture
def session(ros_domain: int, tmp_path: Path):
    """A group of node processes on this test's private ROS domain, closed afterwards."""
    from support.ros import Session

    s = Session(ros_domain, tmp_path)
    try:
        yield s
    finally:
        s.close()


@pytest.fixture(scope="session", autouse=True)
def compiled_planner() -> None:
    """Compile (or load from numba's cache) the planner's kernels once, before any test plans:
    as the node does at startup, so no test's first plan pays for it against its deadline."""
    from cormcts_ros.planner import warm_up

    warm_up()


@pytest.fixture(scope="session", autouse=True)
def sumo_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Generate the networks of this test session into a fresh folder ($CORMCTS_SUMO_CACHE)."""
    path = tmp_path_factory.mktemp("sumo_cache")
    old = os.environ.get("CORMCTS_SUMO_CACHE")
    os.environ["CORMCTS_SUMO_CACHE"] = str(path)
    try:
        yield path
    finally:
        if old is None:
            os.environ.pop("CORMCTS_SUMO_CACHE", None)
        else:
            os.environ["CORMCTS_SUMO_CACHE"] = old


@pytest.fixture
def harness(ros_context: object) -> Iterator[object]:
    """An in-process planner node with a feeder and a recorder (support.planner_harness)."""
    from support.planner_harness import Harness

    h = Harness(ros_context)
    try:
        yield h
    finally:
        h.close()
