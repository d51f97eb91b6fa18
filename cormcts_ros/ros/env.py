"""Environment for processes that start rclpy here: LOCALHOST discovery and a private domain.

Every process that starts rclpy on these machines must use
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (nothing leaves loopback) and its own
``ROS_DOMAIN_ID`` (parallel runs on one domain see each other's nodes).
:func:`claim_domain_id` hands out domain ids that no other process on this machine
holds, by an exclusive ``flock`` on ``$TMPDIR/cormcts_ros_domains/<id>.lock``; the lock
dies with the process, so a crashed run never leaks an id. Used by the demo, the
benchmark and the tests. No rclpy import here.
"""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import IO, Sequence

DISCOVERY_RANGE = "LOCALHOST"
FIRST_DOMAIN_ID = 1  # 0 is the default domain: leave it to interactive use
LAST_DOMAIN_ID = 101  # [-] highest id whose DDS ports are valid with the default port mapping
LOCK_DIR_NAME = "cormcts_ros_domains"

_held: dict[int, IO[str]] = {}


def node_command(executable: str, module: str) -> list[str]:
    """The command that starts a node: its console script next to this Python, else ``python -m
    module``."""
    script = Path(sys.executable).parent / executable
    return [str(script)] if script.exists() else [sys.executable, "-m", module]


def _lock_dir() -> Path:
    path = Path(tempfile.gettempdir()) / LOCK_DIR_NAME
    path.mkdir(parents=True, exist_ok=True)
    return path


def claim_domain_id(start: int | None = None) -> int:
    """An unused ROS domain id, held by this process until :func:`release_domain_id` or exit.

    Ids are tried from ``start`` (default: derived from the pid, so concurrent runs
    rarely contend) upwards, wrapping around the range.
    """
    span = LAST_DOMAIN_ID - FIRST_DOMAIN_ID + 1
    first = (os.getpid() * 7) % span if start is None else (start - FIRST_DOMAIN_ID) % span
    for k in range(span):
        domain_id = FIRST_DOMAIN_ID + (first + k) % span
        if domain_id in _held:
            continue
        handle = open(_lock_dir() / f"{domain_id}.lock", "w", encoding="utf-8")  # noqa: SIM115 - held open
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        _held[domain_id] = handle
        return domain_id
    raise RuntimeError(f"no free ROS domain id in [{FIRST_DOMAIN_ID}, {LAST_DOMAIN_ID}]")


def release_domain_id(domain_id: int) -> None:
    """Give a claimed domain id back."""
    handle = _held.pop(domain_id, None)
    if handle is not None:
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()


def ament_prefixes(extra: list[str] | None = None) -> str:
    """AMENT_PREFIX_PATH with ``extra`` prefixes first, then the running environment's prefix."""
    parts = (
        list(extra or [])
        + [sys.prefix]
        + [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(":") if p]
    )
    seen: list[str] = []
    for part in parts:
        if part not in seen:
            seen.append(part)
    return ":".join(seen)


def use_private_domain(domain_id: int) -> None:
    """Make this process's own rclpy use LOCALHOST discovery on ``domain_id`` (measurement
    tools that start their own nodes; call before ``rclpy.init``)."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_RANGE
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)


def ros_child_env(
    domain_id: int, extra_prefixes: list[str] | None = None, base: dict[str, str] | None = None
) -> dict[str, str]:
    """The full environment for a child ROS process (children need all of it: see
    ENVIRONMENT.md)."""
    env = dict(os.environ if base is None else base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_RANGE
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["AMENT_PREFIX_PATH"] = ament_prefixes(extra_prefixes)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env


def start_logged(
    argv: Sequence[str], env: dict[str, str], log_path: Path, new_session: bool = False
) -> subprocess.Popen[bytes]:
    """Start ``argv`` with stdout and stderr into ``log_path`` and no stdin; ``new_session``
    puts it in its own process group (so that a signal to the group reaches its children)."""
    with open(log_path, "wb") as log:  # the child holds its own descriptor
        return subprocess.Popen(
            list(argv),
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=new_session,
        )


def stop_processes(processes: Sequence[subprocess.Popen], timeout_s: float = 10.0) -> None:
    """SIGINT every still-running node process (the Jazzy shutdown path), then wait for
    each up to ``timeout_s`` and kill the ones that do not exit."""
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    for process in processes:
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
