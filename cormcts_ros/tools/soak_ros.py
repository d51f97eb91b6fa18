"""DDS soak: planner_node + fake_perception as separate processes for M minutes; print the figures.

``python -m cormcts_ros.tools.soak_ros --minutes 30`` (not part of the default tests). Both
nodes run on a private ROS domain with LOCALHOST discovery: fake_perception loops the
lane_end scenario (``on_finish: loop``, 20 Hz, ``--objects`` vehicles) and planner_node
runs the vehicle profile (10 Hz, 50 ms deadline, 50 nodes). A monitor in this process
counts every decision on ``planner/maneuver_values`` and samples the planner's VmRSS.

Reported: cycles, planned / fallback cycles, overruns (the node's own count: a cycle
longer than its period; plus tick gaps longer than 1.5 periods seen by the monitor),
deadline overruns beyond one expansion (planning time > budget + the cycle's mean time
per node), planner RSS at start (after the warm-up) and end with the growth in %, peak
RSS, and crashes (a node process that exited by itself; it is restarted so the soak
goes on). Exit code 0 when there was no crash and no overrun.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cormcts_ros.ros import env as ros_env
from cormcts_ros.ros.env import node_command, start_logged

DISCOVERY_DEADLINE_S = 30.0  # [s] for the first decision
# planned cycles before the start RSS is taken (imports, DDS pools, caches settle)
WARMUP_CYCLES = 50
RSS_SAMPLE_PERIOD_S = 5.0  # [s]
GAP_FACTOR = 1.5  # a tick gap longer than this many periods is an overrun
STOP_TIMEOUT_S = 10.0  # [s]
MAX_NON_OK_LISTED = 10  # non-OK cycles listed in the report


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="cormcts_soak_ros", description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, required=True, help="soak duration [min]")
    parser.add_argument("--rate-hz", type=float, default=10.0, help="planner rate [Hz]")
    parser.add_argument("--budget-s", type=float, default=0.05, help="planner deadline [s]")
    parser.add_argument("--objects", type=int, default=10, help="vehicles in the scene")
    parser.add_argument("--scenario", default="lane_end")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    return parser.parse_args(argv)


def rss_kib(pid: int) -> int | None:
    """VmRSS of a process [KiB] (None when it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text(encoding="utf-8").splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


@dataclass
class NodeProc:
    """One node process, restartable."""

    name: str
    argv: list[str]
    env: dict[str, str]
    log_dir: Path
    process: subprocess.Popen[bytes] | None = None
    starts: int = 0
    exit_codes: list[int] = field(default_factory=list)

    def start(self) -> None:
        log_path = self.log_dir / f"{self.name}-{self.starts}.log"
        self.process = start_logged(self.argv, self.env, log_path, new_session=True)
        self.starts += 1

    def check(self) -> bool:
        """True when it had exited by itself (a crash): recorded and restarted."""
        if self.process is None or self.process.poll() is None:
            return False
        self.exit_codes.append(int(self.process.returncode))
        self.start()
        return True

    def stop(self) -> None:
        if self.process is None or self.process.poll() is not None:
            return
        self.process.send_signal(2)
        try:
            self.process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=STOP_TIMEOUT_S)


@dataclass
class Tally:
    """What the monitor counted."""

    period_s: float
    budget_s: float
    cycles: int = 0
    planned: int = 0
    fallback: int = 0
    levels: dict[str, int] = field(default_factory=dict)
    node_overruns: int = 0  # the planner's own counter (max seen, summed over restarts)
    gap_overruns: int = 0
    deadline_overruns: int = 0
    max_planning_ms: float = 0.0
    max_latency_ms: float = 0.0
    last_stamp_ns: int | None = None
    last_node_overruns: int = 0
    worst: dict[str, Any] = field(default_factory=dict)  # the cycle with the longest planning time
    non_ok: list[dict[str, Any]] = field(
        default_factory=list
    )  # the first non-OK cycles (cycle, level, problems)

    def add(self, v: dict[str, Any]) -> None:
        self.cycles += 1
        self.levels[v["level"]] = self.levels.get(v["level"], 0) + 1
        if v["fallback"]:
            self.fallback += 1
        else:
            self.planned += 1
        overruns = int(v.get("overruns", 0))
        if overruns < self.last_node_overruns:  # the planner restarted
            self.last_node_overruns = 0
        self.node_overruns += overruns - self.last_node_overruns
        self.last_node_overruns = overruns
        stamp = int(v["stamp_ns"])
        if (
            self.last_stamp_ns is not None
            and (stamp - self.last_stamp_ns) / 1e9 > GAP_FACTOR * self.period_s
        ):
            self.gap_overruns += 1
        self.last_stamp_ns = stamp
        planning_ms = float(v.get("planning_time_ms") or 0.0)
        nodes = max(int(v.get("nodes", 1)) - 1, 1)
        if planning_ms > 1000.0 * self.budget_s + planning_ms / nodes:
            self.deadline_overruns += 1
        if planning_ms > self.max_planning_ms:
            self.worst = {
                k: v.get(k)
                for k in (
                    "cycle",
                    "planning_time_ms",
                    "latency_ms",
                    "nodes",
                    "stop_reason",
                    "level",
                )
            }
        if v["level"] != "OK" and len(self.non_ok) < MAX_NON_OK_LISTED:
            self.non_ok.append(
                {"cycle": v.get("cycle"), "level": v["level"], "problems": v.get("problems")}
            )
        self.max_planning_ms = max(self.max_planning_ms, planning_ms)
        self.max_latency_ms = max(self.max_latency_ms, float(v.get("latency_ms") or 0.0))


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run the soak; returns the summary."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    from cormcts_ros.ros import topics

    domain_id = ros_env.claim_domain_id()
    env = ros_env.ros_child_env(domain_id)
    logs = Path(tempfile.mkdtemp(prefix="cormcts_soak_ros_"))
    perception = NodeProc(
        "fake_perception",
        node_command("fake_perception", "cormcts_ros.ros.fake_perception")
        + [
            "--ros-args",
            "-p",
            f"scenario:={args.scenario}",
            "-p",
            "publish_rate_hz:=20.0",
            "-p",
            "on_finish:=loop",
            "-p",
            f"extra_vehicles:={max(0, args.objects - 1)}",
        ],
        env,
        logs,
    )
    planner = NodeProc(
        "planner_node",
        node_command("planner_node", "cormcts_ros.ros.planner_node")
        + [
            "--ros-args",
            "-p",
            f"scenario:={args.scenario}",
            "-p",
            f"planning_rate_hz:={args.rate_hz}",
            "-p",
            f"core.search.time_budget_s:={args.budget_s}",
            "-p",
            "stale_timeout_s:=0.3",
            "-p",
            "log_decisions:=false",
        ],
        env,
        logs,
    )
    tally = Tally(1.0 / args.rate_hz, args.budget_s)
    rss: dict[str, Any] = {"start_kib": None, "end_kib": None, "peak_kib": 0, "samples": []}
    crashes: list[str] = []
    context = rclpy.Context()
    ros_env.use_private_domain(domain_id)
    rclpy.init(context=context, domain_id=domain_id)
    node = Node("cormcts_soak_monitor", context=context)
    node.create_subscription(
        String, topics.VALUES_TOPIC, lambda m: tally.add(json.loads(m.data)), topics.DECISION_QOS
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    perception.start()
    planner.start()
    started = time.monotonic()
    end = started + 60.0 * args.minutes
    next_sample = started
    try:
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
            for proc in (planner, perception):
                if proc.check():
                    crashes.append(
                        f"{proc.name} exited with {proc.exit_codes[-1]} at "
                        f"{time.monotonic() - started:.0f} s"
                    )
            if (
                tally.planned >= WARMUP_CYCLES
                and rss["start_kib"] is None
                and planner.process is not None
            ):
                rss["start_kib"] = rss_kib(planner.process.pid)
            if time.monotonic() >= next_sample and planner.process is not None:
                value = rss_kib(planner.process.pid)
                if value is not None:
                    rss["peak_kib"] = max(rss["peak_kib"], value)
                    rss["samples"].append((round(time.monotonic() - started, 1), value))
                    rss["end_kib"] = value
                next_sample += RSS_SAMPLE_PERIOD_S
            if tally.cycles == 0 and time.monotonic() - started > DISCOVERY_DEADLINE_S:
                crashes.append("no decision within the discovery deadline")
                break
    except KeyboardInterrupt:
        pass
    finally:
        if planner.process is not None:
            rss["end_kib"] = rss_kib(planner.process.pid) or rss["end_kib"]
        planner.stop()
        perception.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        ros_env.release_domain_id(domain_id)
    elapsed_s = time.monotonic() - started
    growth = None
    if rss["start_kib"] and rss["end_kib"]:
        growth = 100.0 * (rss["end_kib"] - rss["start_kib"]) / rss["start_kib"]
    return {
        "minutes": round(elapsed_s / 60.0, 2),
        "rate_hz": args.rate_hz,
        "budget_s": args.budget_s,
        "objects": args.objects,
        "scenario": args.scenario,
        "cycles": tally.cycles,
        "expected_cycles": int(elapsed_s * args.rate_hz),
        "planned": tally.planned,
        "fallback": tally.fallback,
        "levels": tally.levels,
        "overruns": tally.node_overruns,
        "gap_overruns": tally.gap_overruns,
        "deadline_overruns_beyond_one_expansion": tally.deadline_overruns,
        "max_planning_ms": round(tally.max_planning_ms, 2),
        "max_latency_ms": round(tally.max_latency_ms, 2),
        "planner_rss_start_kib": rss["start_kib"],
        "planner_rss_end_kib": rss["end_kib"],
        "planner_rss_peak_kib": rss["peak_kib"],
        "planner_rss_growth_pct": None if growth is None else round(growth, 2),
        "worst_cycle": tally.worst,
        "non_ok_cycles": tally.non_ok,
        "crashes": crashes,
        "logs": str(logs),
    }


def _table(s: dict[str, Any]) -> str:
    return "\n".join(
        [
            f"DDS soak: {s['minutes']} min, planner {s['rate_hz']:g} Hz / "
            f"{1000 * s['budget_s']:g} ms, {s['objects']} vehicles, scenario {s['scenario']}",
            f"  cycles {s['cycles']} (expected ~{s['expected_cycles']}): planned {s['planned']}, "
            f"fallback "
            f"{s['fallback']}, levels {s['levels']}",
            f"  overruns {s['overruns']} (node), tick gaps > {GAP_FACTOR} periods "
            f"{s['gap_overruns']}, deadline "
            f"overruns beyond one expansion {s['deadline_overruns_beyond_one_expansion']}",
            f"  max planning {s['max_planning_ms']} ms, max latency {s['max_latency_ms']} ms; "
            f"worst cycle "
            f"{s['worst_cycle']}",
            f"  non-OK cycles (first {MAX_NON_OK_LISTED}): {s['non_ok_cycles']}",
            f"  planner RSS start {s['planner_rss_start_kib']} KiB, end "
            f"{s['planner_rss_end_kib']} KiB, peak "
            f"{s['planner_rss_peak_kib']} KiB, growth {s['planner_rss_growth_pct']} %",
            f"  crashes: {len(s['crashes'])} {s['crashes'] or ''}".rstrip(),
            f"  logs: {s['logs']}",
        ]
    )


def main(argv: list[str] | None = None) -> int:
    """Console entry point (``cormcts_soak_ros``)."""
    args = _parse(argv)
    summary = run(args)
    print(json.dumps(summary) if args.json else _table(summary))
    clean = not summary["crashes"] and summary["overruns"] == 0 and summary["gap_overruns"] == 0
    return 0 if clean else 1


if __name__ == "__main__":
    sys.exit(main())
