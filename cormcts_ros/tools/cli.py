"""``cormcts <verb> [options]``: every tool of the package behind one command.

    cormcts eval --world sim --episodes 200      # the evaluation runner (also python -m
    cormcts_ros.eval) cormcts bench                                 # the planner core benchmark
    cormcts --help                                # the verbs

Each verb is the ``main`` of one tool module, loaded when it is used.
"""

from __future__ import annotations

import importlib
import sys
from typing import Sequence

VERBS: dict[str, tuple[str, str, str]] = {  # verb: (module, function, what it does)
    "eval": (
        "cormcts_ros.tools.evaluate.cli",
        "main",
        "closed-loop evaluation (--world sim|sumo)",
    ),
    "sumo-eval": (
        "cormcts_ros.tools.evaluate.cli",
        "sumo_main",
        "the evaluation in SUMO (eval --world sumo)",
    ),
    "bench": ("cormcts_ros.tools.bench", "main", "planner core benchmark"),
    "bench-ros": (
        "cormcts_ros.tools.bench_ros",
        "main",
        "end-to-end benchmark of the node over DDS",
    ),
    "soak": ("cormcts_ros.tools.soak", "main", "in-process soak of the planner (memory, latency)"),
    "soak-ros": ("cormcts_ros.tools.soak_ros", "main", "DDS soak of the node and fake perception"),
    "faults": (
        "cormcts_ros.tools.faults",
        "main",
        "fault campaign against a live planner node (bad inputs, stamps, clocks, load)",
    ),
    "bag": ("cormcts_ros.tools.bags", "main", "record / replay the planner's topics (rosbag2)"),
    "param-tables": (
        "cormcts_ros.tools.param_tables",
        "main",
        "the parameter tables of docs/ros_interface.md",
    ),
    "sumo-params": (
        "cormcts_ros.worlds.sumo.planner_params",
        "main",
        "planner params file for a SUMO network",
    ),
}


def usage() -> str:
    width = max(len(verb) for verb in VERBS)
    lines = [
        "usage: cormcts <verb> [options]   (cormcts <verb> --help for its options)",
        "",
        "verbs:",
    ]
    lines += [f"  {verb:{width}s}  {what}" for verb, (_, _, what) in VERBS.items()]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(usage())
        return 0 if args else 2
    verb, rest = args[0], args[1:]
    if verb not in VERBS:
        print(f"cormcts: unknown verb {verb!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module, function, _ = VERBS[verb]
    return int(getattr(importlib.import_module(module), function)(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
