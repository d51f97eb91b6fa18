"""Replay one own-world evaluation episode exactly as ``eval`` runs it, and print its trace.

``python -m cormcts_ros.tools.trace_episode SCENARIO [--episode N | --nominal] [--seed S]
[--planner-config FILE] [--supervisor] [--rate-hz HZ] [--time-budget-s S]
[--world-config FILE] [--every-s 1.0] [--near-m 40]``

The episode is the one ``eval --world sim`` runs under the same flags: the same task
(:func:`.evaluate.tasks.build_tasks`: the family instance and the planner's search seed
of episode N) and the same run (:func:`.evaluate.world_sim.run`), after the same warm-up,
so that the first plan is not cut short by compiling. Every ``--every-s`` of world time it
prints the ego (station, lateral offset, speed, lane, the maneuver it executes) and the
vehicles within ``--near-m`` of it (station relative to the ego, lateral offset, speed),
then the outcome, which is the one the ``eval`` record of that episode reports.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Callable, TextIO

from cormcts_ros.planner import warm_up
from cormcts_ros.planner.config import ConfigError
from cormcts_ros.tools.evaluate import world_sim
from cormcts_ros.tools.evaluate.planner_options import planner_config_from_args, yaml_mapping
from cormcts_ros.tools.evaluate.tasks import EpisodeTask, build_tasks
from cormcts_ros.worlds.sim.world import World

TIME_EPS_S = 1e-6  # [s] a world time within this of a print time is printed


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m cormcts_ros.tools.trace_episode", description=__doc__.split("\n")[0]
    )
    parser.add_argument("scenario", help="a shipped scenario name or a scenario file")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--episode", type=int, default=0, help="family episode index")
    which.add_argument("--nominal", action="store_true", help="the scenario's nominal case")
    parser.add_argument("--seed", type=int, default=0, help="eval's base seed")
    parser.add_argument("--planner", default="cor_mcts")
    parser.add_argument("--planner-config", default=None)
    parser.add_argument("--time-budget-s", type=float, default=None)
    parser.add_argument("--node-budget", type=int, default=None)
    parser.add_argument("--tree-reuse", action="store_true")
    parser.add_argument("--supervisor", action="store_true")
    parser.add_argument("--rate-hz", type=float, default=world_sim.DEFAULT_RATE_HZ)
    parser.add_argument("--world-config", default=None)
    parser.add_argument("--every-s", type=float, default=1.0, help="print period [s]")
    parser.add_argument("--near-m", type=float, default=40.0, help="vehicles this close")
    return parser


def episode_task(args: argparse.Namespace) -> EpisodeTask:
    """The task ``eval --world sim`` builds for this episode under these flags."""
    if args.episode < 0:
        raise ConfigError("--episode: must be >= 0")
    options: dict = {}
    world_config = yaml_mapping(args.world_config, "--world-config")
    if world_config:
        options["world_config"] = world_config
    scenarios = world_sim.resolve_scenarios([args.scenario], options)
    tasks = build_tasks(
        world_sim.NAME,
        scenarios,
        [args.planner],
        0 if args.nominal else args.episode + 1,
        args.nominal,
        args.seed,
        planner_config_from_args(args),
        args.rate_hz,
        args.supervisor,
        options,
        False,
    )
    return next(t for t in tasks if t.nominal == args.nominal and t.episode == args.episode)


def printer(every_s: float, near_m: float, out: TextIO) -> Callable[[World], None]:
    """An observer that prints the ego and the vehicles near it every ``every_s``."""

    def observe(world: World) -> None:
        phase = math.remainder(world.time_s, every_s)
        if abs(phase) > TIME_EPS_S:
            return
        ego, traffic = world.ego, world.traffic
        near = " ".join(
            f"[{traffic.s_m[i] - ego.s_m:+.1f} d{traffic.d_m[i]:.1f} v{traffic.speed_mps[i]:.1f}]"
            for i in range(len(traffic))
            if abs(traffic.s_m[i] - ego.s_m) < near_m
        )
        out.write(
            f"t={world.time_s:6.1f} s={ego.s_m:7.1f} d={ego.d_m:5.2f} v={ego.speed_mps:5.2f} "
            f"lane={ego.lane} {ego.maneuver.name:<22} {near}\n"
        )

    return observe


def main(argv: list[str] | None = None, out: TextIO = sys.stdout) -> int:
    args = build_parser().parse_args(argv)
    try:
        task = episode_task(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    config = task.planner_config
    warm_up(config["search"]["backend"])
    record, _ = world_sim.run(task, observer=printer(args.every_s, args.near_m, out))
    out.write(
        f"OUTCOME {record['outcome']} ({task.scenario}, "
        f"{'nominal' if task.nominal else f'episode {task.episode}'}, seed {task.seed}) "
        f"after {record['duration_s']:.1f} s at s={record['final_s_m']:.1f} m in lane "
        f"{record['final_lane']}\n"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
