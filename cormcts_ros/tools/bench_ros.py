"""End-to-end benchmark of the planner node over DDS: ``python -m cormcts_ros.bench_ros``.

Starts a perception stand-in and planner_node (the vehicle profile: 10 Hz, 50 ms deadline,
3000 nodes, mixed-return backup) as two separate processes on a private ROS domain with LOCALHOST
discovery, listens to ``planner/maneuver_values`` from this third process, and reports per
planning cycle. The stand-in is fake_perception (a closed-loop world, 20 objects at 20 Hz by
default) for up to ``FAKE_PERCEPTION_MAX_OBJECTS`` objects, and the object flood
(:mod:`cormcts_ros.tools.object_flood`: a static city-scale object list, e.g. ``--objects
10000``) beyond that (``--perception`` chooses). The flood publishes its lists reliable and
the planner's objects subscription is overridden to reliable (``qos_overrides``): a 2.5 MB
list sent best effort is mostly lost to dropped fragments. Reported:

- latency: timer tick -> decision published (the node measures it around publish());
- delivery: timer tick -> decision received here (includes DDS transport);
- overruns: cycles whose latency exceeded the period, plus ticks that came late by more
  than half a period (a missed deadline of the timer itself);
- planning time and nodes of the core; input decoding time (parse, checks and the relevance
  filter, tick -> scene); the objects per message and those kept by the relevance filter;
- stale ego: cycles in which the ego odometry was stale or missing (the node did not keep up
  with its input).

``--decode`` measures in this process, without nodes, what one object list costs the node:
rclpy's deserialization of the MarkerArray (what a normal subscription pays) against the
node's path (the raw bytes parsed by :mod:`msg_adapters.marker_cdr`, then the per-object
checks, with and without the relevance filter), for ``DECODE_COUNTS`` objects.

``--json`` prints one JSON object with ``latency_median_ms``, ``latency_p99_ms``,
``overruns`` and ``cycles`` (and more). A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from cormcts_ros.ros import env as ros_env
from cormcts_ros.ros.env import node_command, start_logged

FAKE_PERCEPTION_MAX_OBJECTS = 200  # beyond this the flood publisher stands in for perception
DECODE_COUNTS = (200, 2000, 10_000)  # objects per list in the --decode figures
DECODE_REPEATS = 15  # [-] timed repetitions per figure (the median is reported)
LATE_TICK_FRACTION = 0.5  # [-] a tick later than this fraction of the period counts as an overrun
DISCOVERY_DEADLINE_S = 30.0  # [s]


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="cormcts_bench_ros", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--cycles", type=int, default=300, help="planning cycles to measure (default 300)"
    )
    parser.add_argument(
        "--warmup", type=int, default=10, help="cycles ignored at the start (default 10)"
    )
    parser.add_argument("--rate-hz", type=float, default=10.0, help="planning rate (default 10)")
    parser.add_argument(
        "--budget-s", type=float, default=0.05, help="planning deadline (default 0.05 s)"
    )
    parser.add_argument(
        "--nodes",
        type=int,
        default=3000,
        help="node budget (default 3000, the vehicle profile's; the paper's: 50)",
    )
    parser.add_argument(
        "--backup",
        default="mixed_return",
        help="search backup (default mixed_return, the vehicle profile's; the paper profile's: "
        "horizon_return)",
    )
    parser.add_argument(
        "--cut-in-lateral-speed-mps",
        type=float,
        default=0.4,
        help="core.prediction.cut_in_lateral_speed_mps (default 0.4, the vehicle profile's; "
        "the paper's: 0)",
    )
    parser.add_argument("--planner", default="cor_mcts", help="planner name (default cor_mcts)")
    parser.add_argument(
        "--scenario",
        default="open_road",
        help="scenario of both nodes (default open_road; open_road_curved: the same on a curve)",
    )
    parser.add_argument("--objects", type=int, default=20, help="tracked objects (default 20)")
    parser.add_argument(
        "--perception-hz",
        type=float,
        default=None,
        help="perception rate (default 20 for fake_perception, 10 for the flood)",
    )
    parser.add_argument(
        "--perception",
        choices=("auto", "fake", "flood"),
        default="auto",
        help=f"fake_perception, the object flood, or auto (flood above "
        f"{FAKE_PERCEPTION_MAX_OBJECTS} objects)",
    )
    parser.add_argument(
        "--decode",
        action="store_true",
        help="only the in-process object-list decoding figures (no nodes)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object instead of a table"
    )
    return parser.parse_args(argv)


def _median_ms(func: Any, repeats: int = DECODE_REPEATS) -> float:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        func()
        times.append(1000.0 * (time.perf_counter() - started))
    return statistics.median(times)


def decode_figures(counts: tuple[int, ...] = DECODE_COUNTS) -> list[dict[str, Any]]:
    """Per object count: median ms of rclpy's deserialization, the CDR parse, and the node's
    whole decode (parse + checks) without and with the relevance filter."""
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray

    from cormcts_ros.planner import EgoState
    from cormcts_ros.ros.input_checks import InputChecks
    from cormcts_ros.ros.params import RoadSettings
    from cormcts_ros.ros.planning_cycle import relevance_window
    from cormcts_ros.tools.object_flood import flood_agents, stamp_offsets
    from cormcts_ros.worlds.scenario import load_scenario
    from msg_adapters import decode_objects
    from msg_adapters.marker_cdr import parse_marker_array, warm_up_marker_parser

    warm_up_marker_parser()
    scenario = load_scenario("open_road")
    instance = scenario.nominal()
    road = RoadSettings(instance.frame, instance.road, instance.mission, "open_road")
    checks = InputChecks()
    window = relevance_window(EgoState(0.0, 0.0, 20.0), road, checks)
    rows = []
    for count in counts:
        data, _ = stamp_offsets(flood_agents(count), road.frame)
        kept = decode_objects(data, road.frame, relevance=window).agents
        rows.append(
            {
                "objects": count,
                "rclpy_deserialize_ms": _median_ms(
                    lambda: deserialize_message(data, MarkerArray), repeats=3
                ),
                "parse_ms": _median_ms(lambda: parse_marker_array(data)),
                "decode_ms": _median_ms(lambda: decode_objects(data, road.frame)),
                "decode_relevance_ms": _median_ms(
                    lambda: decode_objects(data, road.frame, relevance=window)
                ),
                "kept": len(kept),
            }
        )
    return rows


def _decode_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| objects | rclpy deserialize | CDR parse | parse + checks | + relevance filter | kept |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['objects']} | {r['rclpy_deserialize_ms']:.1f} ms | {r['parse_ms']:.2f} ms | "
            f"{r['decode_ms']:.2f} ms | {r['decode_relevance_ms']:.2f} ms | {r['kept']} |"
        )
    return "\n".join(lines)


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q)) if values else float("nan")


def summarize(samples: list[dict[str, Any]], period_s: float) -> dict[str, Any]:
    """Statistics over the measured cycles (pure; see the module docstring for the terms)."""
    latency = [s["latency_ms"] for s in samples]
    delivery = [s["delivery_ms"] for s in samples]
    planning = [s["planning_time_ms"] for s in samples]
    inputs = [s["inputs_ms"] for s in samples]
    stamps = [s["stamp_ns"] for s in samples]
    gaps_ms = [(b - a) / 1e6 for a, b in zip(stamps, stamps[1:])]
    period_ms = 1000.0 * period_s
    slow = sum(1 for x in latency if x > period_ms)
    late = sum(1 for g in gaps_ms if g > (1.0 + LATE_TICK_FRACTION) * period_ms)
    return {
        "cycles": len(samples),
        "latency_median_ms": statistics.median(latency) if latency else float("nan"),
        "latency_p99_ms": _percentile(latency, 99.0),
        "latency_max_ms": max(latency, default=float("nan")),
        "delivery_median_ms": statistics.median(delivery) if delivery else float("nan"),
        "delivery_p99_ms": _percentile(delivery, 99.0),
        "planning_median_ms": statistics.median(planning) if planning else float("nan"),
        "planning_p99_ms": _percentile(planning, 99.0),
        "inputs_median_ms": statistics.median(inputs) if inputs else float("nan"),
        "inputs_p99_ms": _percentile(inputs, 99.0),
        "nodes_median": statistics.median([s["nodes"] for s in samples]) if samples else 0,
        "objects_min": min((s["objects"] for s in samples), default=0),
        "objects_kept_median": statistics.median([s["kept"] for s in samples]) if samples else 0,
        "cycles_per_s": (len(stamps) - 1) / ((stamps[-1] - stamps[0]) / 1e9)
        if len(stamps) > 1
        else float("nan"),
        "tick_period_median_ms": statistics.median(gaps_ms) if gaps_ms else float("nan"),
        "tick_period_max_ms": max(gaps_ms, default=float("nan")),
        "overruns": slow + late,
        "overruns_slow_cycles": slow,
        "overruns_late_ticks": late,
        "period_ms": period_ms,
    }


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Start the two nodes, measure, stop them; returns the summary."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    from cormcts_ros.ros import topics

    domain_id = ros_env.claim_domain_id()
    env = ros_env.ros_child_env(domain_id)
    logs = Path(tempfile.mkdtemp(prefix="cormcts_bench_ros_"))
    flood = args.perception == "flood" or (
        args.perception == "auto" and args.objects > FAKE_PERCEPTION_MAX_OBJECTS
    )
    perception_hz = args.perception_hz or (10.0 if flood else 20.0)
    if flood:
        perception = (
            "object_flood",
            "cormcts_ros.tools.object_flood",
            ["--objects", str(args.objects), "--rate-hz", str(perception_hz), "--reliable"],
        )
    else:
        perception = (
            "fake_perception",
            "cormcts_ros.ros.fake_perception",
            [
                "--ros-args",
                "-p",
                f"scenario:={args.scenario}",
                "-p",
                f"publish_rate_hz:={perception_hz}",
                "-p",
                f"extra_vehicles:={max(0, args.objects - 1)}",
                "-p",
                "on_finish:=loop",
            ],
        )
    planner_args = [
        "--ros-args",
        "-p",
        f"scenario:={args.scenario}",
        "-p",
        f"planning_rate_hz:={args.rate_hz}",
        "-p",
        f"core.search.time_budget_s:={args.budget_s}",
        "-p",
        f"core.search.node_budget:={args.nodes}",
        "-p",
        f"core.search.backup:={args.backup}",
        "-p",
        f"core.prediction.cut_in_lateral_speed_mps:={args.cut_in_lateral_speed_mps}",
        "-p",
        f"planner_name:={args.planner}",
        "-p",
        "log_decisions:=false",
    ]
    if flood:  # large lists need reliable delivery end to end (lost fragments are resent)
        planner_args += [
            "-p",
            "qos_overrides./perception/objects.subscription.reliability:=reliable",
        ]
    processes = []
    for name, module, extra in (
        perception,
        ("planner_node", "cormcts_ros.ros.planner_node", planner_args),
    ):
        processes.append(
            start_logged(node_command(name, module) + extra, env, logs / f"{name}.log")
        )
    context = rclpy.Context()
    ros_env.use_private_domain(domain_id)
    rclpy.init(context=context, domain_id=domain_id)
    samples: list[dict[str, Any]] = []
    seen = {"planned": 0, "stale_ego": 0}

    def on_values(msg: String) -> None:
        received_ns = time.time_ns()
        v = json.loads(msg.data)
        if v.get("objects_in_message") != args.objects and seen["planned"] == 0:
            return  # perception not up yet
        seen["planned"] += 1
        if seen["planned"] <= args.warmup or len(samples) >= args.cycles:
            return
        if any(p.startswith("ego odometry") for p in v["problems"]):
            seen["stale_ego"] += 1
        samples.append(
            {
                "latency_ms": v["latency_ms"],
                "delivery_ms": (received_ns - v["stamp_ns"]) / 1e6,
                "planning_time_ms": v["planning_time_ms"],
                "stamp_ns": v["stamp_ns"],
                "nodes": v["nodes"],
                "objects": v["objects_in_message"] or 0,
                "kept": v["objects"] or 0,
                "inputs_ms": v["inputs_ms"],
            }
        )

    node = Node("cormcts_bench_ros", context=context)
    node.create_subscription(String, topics.VALUES_TOPIC, on_values, topics.DECISION_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = (
        time.monotonic() + DISCOVERY_DEADLINE_S + (args.cycles + args.warmup) / args.rate_hz * 3.0
    )
    try:
        while len(samples) < args.cycles and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            if any(p.poll() is not None for p in processes):
                break
    finally:
        ros_env.stop_processes(processes)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        ros_env.release_domain_id(domain_id)
    summary = summarize(samples, 1.0 / args.rate_hz)
    summary.update(
        {
            "planner": args.planner,
            "scenario": args.scenario,
            "rate_hz": args.rate_hz,
            "budget_s": args.budget_s,
            "node_budget": args.nodes,
            "backup": args.backup,
            "cut_in_lateral_speed_mps": args.cut_in_lateral_speed_mps,
            "objects": args.objects,
            "perception": perception[0],
            "perception_hz": perception_hz,
            "stale_ego_cycles": seen["stale_ego"],
            "logs": str(logs),
            "complete": len(samples) >= args.cycles,
        }
    )
    return summary


def _table(s: dict[str, Any]) -> str:
    rows = [
        (
            "setup",
            f"{s['planner']}, {s['node_budget']} nodes ({s['backup']}, cut-in from "
            f"{s['cut_in_lateral_speed_mps']:g} m/s), {s['rate_hz']:g} Hz, "
            f"{1000 * s['budget_s']:g} ms "
            f"budget; {s['objects']} objects at {s['perception_hz']:g} Hz from "
            f"{s['perception']} (min seen {s['objects_min']}); scenario {s['scenario']}",
        ),
        ("planning rate", f"{s['cycles_per_s']:.2f} cycles/s"),
        (
            "cycles measured",
            f"{s['cycles']}" + ("" if s["complete"] else " (INCOMPLETE: see logs)"),
        ),
        (
            "latency tick->publish",
            f"median {s['latency_median_ms']:.2f} ms, p99 {s['latency_p99_ms']:.2f} ms, "
            f"max {s['latency_max_ms']:.2f} ms",
        ),
        (
            "delivery tick->subscriber",
            f"median {s['delivery_median_ms']:.2f} ms, p99 {s['delivery_p99_ms']:.2f} ms",
        ),
        (
            "core planning time",
            f"median {s['planning_median_ms']:.2f} ms, p99 {s['planning_p99_ms']:.2f} ms, "
            f"median {s['nodes_median']:g} nodes",
        ),
        (
            "input decoding",
            f"median {s['inputs_median_ms']:.2f} ms, p99 {s['inputs_p99_ms']:.2f} ms "
            f"(parse, checks, relevance filter); kept median {s['objects_kept_median']:g} "
            f"objects",
        ),
        ("stale ego cycles", f"{s['stale_ego_cycles']}"),
        (
            "tick period",
            f"median {s['tick_period_median_ms']:.1f} ms, max {s['tick_period_max_ms']:.1f} ms",
        ),
        (
            "overruns",
            f"{s['overruns']} ({s['overruns_slow_cycles']} cycles > {s['period_ms']:g} ms, "
            f"{s['overruns_late_ticks']} ticks > {1 + LATE_TICK_FRACTION:g} periods apart)",
        ),
        ("node logs", s["logs"]),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    if args.decode:
        rows = decode_figures()
        print(json.dumps(rows, indent=2) if args.json else _decode_table(rows))
        return 0
    summary = run(args)
    print(json.dumps(summary, indent=2) if args.json else _table(summary))
    return 0 if summary["complete"] else 1


if __name__ == "__main__":
    sys.exit(main())
