"""The README demo: planner_node + fake_perception on the paper's lane_end scenario.

Starts both nodes as separate processes with their default configuration (no
arguments: the vehicle profile, 10 Hz) on a private ROS domain (LOCALHOST discovery),
prints the decisions with their per-maneuver values as they arrive on
``planner/maneuver_values`` (each change of maneuver, else one a second), and the episode's
outcome from ``fake_perception/outcome``; stops the nodes and exits when the episode
ends (exit code 0 on success). Usage: ``python scripts/demo.py [--scenario NAME]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from cormcts_ros.ros import env as ros_env
from cormcts_ros.worlds.scenario import KPH_PER_MPS, load_scenario

SHORT = {
    "CHANGE_LANE_LEFT": "left",
    "CHANGE_LANE_RIGHT": "right",
    "KEEP_LANE_ACCELERATE": "accel",
    "KEEP_LANE_SAME_SPEED": "same",
    "KEEP_LANE_DECELERATE": "decel",
    "STOP": "stop",
}
EXTRA_TIME_S = 60.0  # [s] allowed beyond the scenario's own duration (start-up, discovery)
PRINT_PERIOD_S = 1.0  # [s] an unchanged decision is printed at most this often


def _decision_line(v: dict[str, Any], t0: float) -> str:
    ego = v.get("ego") or {}
    where = (
        f"s={ego['s_m']:6.1f} m lane {ego['lane']} {ego['speed_mps'] * KPH_PER_MPS:5.1f} km/h"
        if ego
        else "ego unknown"
    )
    values = "  ".join(
        f"{SHORT[e['maneuver']]}:"
        + ("--" if not e["feasible"] else format(e["accumulated_value"], ".2f"))
        for e in v["maneuvers"]
    )
    tag = " FALLBACK" if v["fallback"] else f" {v['nodes']} nodes {v['planning_time_ms']:.1f} ms"
    return f"t={time.monotonic() - t0:5.1f} s  {where}  -> {v['chosen']:<21}| U: {values} |{tag}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenario", default="lane_end", help="scenario for both nodes (default lane_end)"
    )
    args = parser.parse_args(argv)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    from cormcts_ros.ros import topics

    duration_s = load_scenario(args.scenario).nominal().duration_s
    domain_id = ros_env.claim_domain_id()
    env = ros_env.ros_child_env(domain_id)
    logs = Path(tempfile.mkdtemp(prefix="cormcts_demo_"))
    extra = ["--ros-args", "-p", f"scenario:={args.scenario}"]
    processes = []
    for name, module in (
        ("fake_perception", "cormcts_ros.ros.fake_perception"),
        ("planner_node", "cormcts_ros.ros.planner_node"),
    ):
        processes.append(
            ros_env.start_logged(
                ros_env.node_command(name, module) + extra, env, logs / f"{name}.log"
            )
        )
    print(
        f"demo: planner_node + fake_perception on ROS domain {domain_id} (LOCALHOST), scenario "
        f"{args.scenario}; node logs in {logs}"
    )
    print(
        "U = accumulated value of each maneuver (paper eq. 3: the largest wins; -- = infeasible)"
    )
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = Node("cormcts_demo", context=context)
    state: dict[str, Any] = {"outcome": None, "t0": time.monotonic(), "last": None}

    def on_values(msg: String) -> None:
        values = json.loads(msg.data)
        now = time.monotonic()
        last = state["last"]
        if last is None or values["chosen"] != last[0] or now - last[1] >= PRINT_PERIOD_S:
            state["last"] = (values["chosen"], now)
            print(_decision_line(values, state["t0"]), flush=True)

    def on_outcome(msg: String) -> None:
        state["outcome"] = json.loads(msg.data)

    node.create_subscription(String, topics.VALUES_TOPIC, on_values, topics.DECISION_QOS)
    node.create_subscription(String, topics.OUTCOME_TOPIC, on_outcome, topics.OUTCOME_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + duration_s + EXTRA_TIME_S
    outcome: dict[str, Any] | None = None
    try:
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            outcome = state["outcome"]
            if outcome and outcome["status"] != "running":
                break
            if any(p.poll() is not None for p in processes):
                print("demo: a node exited early; see its log", file=sys.stderr)
                break
    except KeyboardInterrupt:
        pass
    finally:
        ros_env.stop_processes(processes)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    if not outcome or outcome["status"] == "running":
        print(f"demo: no outcome before the deadline; node logs in {logs}", file=sys.stderr)
        return 1
    for event in outcome["events"]:
        print(f"event: {event}")
    print(
        f"OUTCOME ({outcome['scenario']}): {outcome['status'].upper()} - {outcome['message']} "
        f"(simulated t={outcome['t_s']:.1f} s, {outcome['lane_changes']} lane changes)"
    )
    return 0 if outcome["status"] == "success" else 1


if __name__ == "__main__":
    sys.exit(main())
