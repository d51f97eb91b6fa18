"""Helpers for ROS tests: waiting by condition, recording topics, running node processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from cormcts_ros.ros import env as ros_env
from cormcts_ros.ros.env import node_command

DISCOVERY_DEADLINE_S = 20.0  # [s] DDS discovery takes up to ~3 s here; deadlines stay generous
STOP_TIMEOUT_S = 10.0  # [s] a node must exit this soon after SIGINT/SIGTERM


def spin_until(executor: Any, predicate: Callable[[], bool], timeout_s: float) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``timeout_s`` passes; returns the
    predicate."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.05)
    return predicate()


def child_env(
    domain_id: int, extra_prefixes: list[str] | None = None, **extra: str
) -> dict[str, str]:
    """Environment of a child node process (full environment, LOCALHOST, own domain)."""
    env = ros_env.ros_child_env(domain_id, extra_prefixes)
    env.update(extra)
    return env


@dataclass
class NodeProcess:
    """A node running as its own process, with its output in a log file."""

    argv: list[str]
    env: dict[str, str]
    log_path: Path
    process: subprocess.Popen[bytes] | None = field(default=None, init=False)

    def start(self) -> "NodeProcess":
        self.process = ros_env.start_logged(self.argv, self.env, self.log_path, new_session=True)
        return self

    def output(self) -> str:
        return (
            self.log_path.read_text(encoding="utf-8", errors="replace")
            if self.log_path.exists()
            else ""
        )

    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def stop(self, sig: int = signal.SIGINT) -> int | None:
        """Ask the node to exit (SIGINT by default); kill it if it does not. Returns its exit
        code."""
        if self.process is None:
            return None
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=STOP_TIMEOUT_S)
        return self.process.returncode


def rss_kib(pid: int) -> int:
    """Resident set size of a process [KiB] (VmRSS in /proc/<pid>/status)."""
    for line in Path(f"/proc/{pid}/status").read_text(encoding="utf-8").splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for pid {pid}")


def make_recorder(context: Any) -> Any:
    """A node that records planner outputs and the fake perception outcome (in ``context``)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from std_msgs.msg import String

    from cormcts_ros.ros import topics

    class Recorder(Node):
        def __init__(self) -> None:
            super().__init__("test_recorder", context=context)
            self.maneuvers: list[str] = []
            self.values: list[tuple[float, dict[str, Any]]] = []
            self.outcomes: list[dict[str, Any]] = []
            self.diagnostics: list[Any] = []
            self.debug: list[dict[str, Any]] = []
            self.create_subscription(
                String,
                topics.MANEUVER_TOPIC,
                lambda m: self.maneuvers.append(m.data),
                topics.DECISION_QOS,
            )
            self.create_subscription(
                String,
                topics.VALUES_TOPIC,
                lambda m: self.values.append((time.time(), json.loads(m.data))),
                topics.DECISION_QOS,
            )
            self.create_subscription(
                String,
                topics.OUTCOME_TOPIC,
                lambda m: self.outcomes.append(json.loads(m.data)),
                topics.OUTCOME_QOS,
            )
            self.create_subscription(
                DiagnosticArray,
                topics.DIAGNOSTICS_TOPIC,
                self.diagnostics.append,
                topics.DIAGNOSTICS_QOS,
            )
            self.create_subscription(
                String,
                topics.DEBUG_TOPIC,
                lambda m: self.debug.append(json.loads(m.data)),
                topics.DECISION_QOS,
            )

    return Recorder()


class Session:
    """Node processes on one private domain, and a recorder in this process on the same domain."""

    def __init__(self, domain_id: int, tmp_path: Path) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.env = child_env(domain_id)
        self.tmp_path = tmp_path
        self.processes: list[NodeProcess] = []
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.recorder = make_recorder(self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.recorder)

    def start(self, name: str, module: str, *ros_args: str) -> NodeProcess:
        argv = node_command(name, module) + (["--ros-args", *ros_args] if ros_args else [])
        return self.start_argv(name, argv)

    def start_argv(self, label: str, argv: list[str]) -> NodeProcess:
        """Start any command on this session's domain (log: ``<label>-<n>.log``)."""
        process = NodeProcess(
            argv, self.env, self.tmp_path / f"{label}-{len(self.processes)}.log"
        ).start()
        self.processes.append(process)
        return process

    def wait_for(self, predicate: Any, timeout_s: float) -> bool:
        return spin_until(self.executor, predicate, timeout_s)

    def logs(self) -> str:
        return "\n".join(f"--- {p.argv[0]} ---\n{p.output()[-3000:]}" for p in self.processes)

    def close(self) -> None:
        import rclpy

        for process in self.processes:
            process.stop()
        self.executor.shutdown()
        self.recorder.destroy_node()
        rclpy.try_shutdown(context=self.context)
