"""``python -m cormcts_ros.eval``: scenarios x planners x seeded episodes in a world -> result
tables.

    python -m cormcts_ros.eval --world sim --scenarios lane_end,exit --planners cor_mp,cor_mcts \\
        --episodes 200 --seed 0 --out eval_out/family200
    python -m cormcts_ros.eval --world sumo --episodes 200 --executor ray --jobs 2

Runs the nominal case of every scenario once per planner and, unless ``--nominal``,
``--episodes`` randomised instances of each scenario's family (the same seeds for all
planners and both worlds: :mod:`.tasks`), on ``--executor local`` (this process, or
``--jobs`` worker processes) or ``--executor ray`` (a local Ray cluster on loopback, or
the one at ``--address``). With ``--supervisor`` the decisions go through the core's
TacticalSupervisor, as in the planner node. Writes to ``--out``: ``results.json``,
``results.md`` (with the command), ``episodes.jsonl`` and ``episodes.parquet`` (one
record per episode) and, in the own world, ``trajectories/`` (the nominal episodes) and
``plots/``. ``python -m cormcts_ros.sumo_eval`` is this command with ``--world sumo``.
See docs/evaluation.md and docs/sumo.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import yaml

from cormcts_ros.planner import BACKEND_NAMES
from cormcts_ros.planner.config import ConfigError
from cormcts_ros.tools.evaluate.executors import EXECUTORS, run_tasks, world_module
from cormcts_ros.tools.evaluate.planner_options import (
    add_planner_arguments,
    planner_config_from_args,
    yaml_mapping,
)
from cormcts_ros.tools.evaluate.planners import EVAL_PLANNER_NAMES
from cormcts_ros.tools.evaluate.report import results_markdown
from cormcts_ros.tools.evaluate.results import aggregate, sort_records, write_results
from cormcts_ros.tools.evaluate.tasks import build_tasks

WORLDS: tuple[str, ...] = ("sim", "sumo", "commonroad")
DEFAULT_EPISODES = 20


def _split(text: str) -> list[str]:
    return [item.strip() for item in text.split(",") if item.strip()]


def build_parser(default_world: str = "sim") -> argparse.ArgumentParser:
    prog = (
        "python -m cormcts_ros.eval"
        if default_world == "sim"
        else "python -m cormcts_ros.sumo_eval"
    )
    parser = argparse.ArgumentParser(
        prog=prog,
        description=__doc__.split("\n\n")[0].strip("`: "),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--world", choices=WORLDS, default=default_world, help="where the episodes run"
    )
    parser.add_argument(
        "--scenarios",
        default=None,
        help="comma-separated scenario names (own world: or scenario "
        "file paths; SUMO: also <name>_curved); default: all of the world's",
    )
    parser.add_argument(
        "--planners",
        default=None,
        help=f"comma-separated planners ({', '.join(EVAL_PLANNER_NAMES)}); default: the world's "
        "reference set",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=DEFAULT_EPISODES,
        help="randomised family episodes per scenario and planner",
    )
    parser.add_argument(
        "--nominal", action="store_true", help="run only the nominal case of each scenario"
    )
    parser.add_argument("--seed", type=int, default=0, help="base seed of the family instances")
    parser.add_argument("--out", default=None, help="output directory (default: eval_out/<world>)")
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="local: this process or --jobs processes; ray: Ray actors (local cluster on "
        "loopback, or --address)",
    )
    parser.add_argument(
        "--address", default=None, help="Ray: the address of an existing cluster (HOST:PORT)"
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=os.cpu_count() or 1,
        help="worker processes or Ray actors (1 with --executor local: in this process)",
    )
    parser.add_argument(
        "--rate-hz",
        type=float,
        default=None,
        help="planner calls per second of world time (default: sim 5, sumo 2)",
    )
    parser.add_argument(
        "--decision-period", type=float, default=None, help=argparse.SUPPRESS
    )  # = 1 / --rate-hz
    parser.add_argument(
        "--supervisor",
        action="store_true",
        help="decisions go through the TacticalSupervisor (commitment, gate, hold, hysteresis, "
        "recovery), as in the planner node",
    )
    add_planner_arguments(parser)
    parser.add_argument(
        "--backend",
        choices=BACKEND_NAMES,
        default=None,
        help="search.backend of the planners (default: the planner configuration's)",
    )
    parser.add_argument(
        "--world-config", default=None, help="own world: YAML file with WorldConfig overrides"
    )
    parser.add_argument(
        "--stuck-time", type=float, default=None, help="SUMO: [s] window of the stuck test (10)"
    )
    net = parser.add_argument_group("SUMO on a network of your own (--world sumo)")
    net.add_argument("--net", default=None, help="a SUMO .net.xml (instead of --scenarios)")
    net.add_argument("--route", default=None, help="the ego's route: comma-separated edge ids")
    net.add_argument(
        "--goal-edge", default=None, help="the route ends here (default: its last edge)"
    )
    net.add_argument(
        "--demand-vph",
        type=float,
        default=None,
        help="[veh/h] background traffic per lane of every entry (the route's start, on-ramps); "
        "300",
    )
    net.add_argument(
        "--ego-depart-lane", type=int, default=None, help="SUMO lane of the ego on the first edge"
    )
    net.add_argument(
        "--ego-depart-pos",
        type=float,
        default=None,
        help="[m] SUMO departPos (front bumper) of the ego on the first edge (20)",
    )
    parser.add_argument(
        "--traffic",
        default=None,
        help="own world: reactive (default) or non_reactive (the other vehicles drive as if the "
        "ego were not there); CommonRoad: replay (recorded trajectories, the benchmark's way, "
        "default) or reactive (recorded paths, IDM speed once interacting with the ego)",
    )
    cr = parser.add_argument_group("CommonRoad scenario files (--world commonroad)")
    cr.add_argument(
        "--ego-from-recorded",
        default=None,
        metavar="all|ID,...",
        help="the ego takes the place of these recorded vehicles (one episode each) instead of "
        "the files' planning problems",
    )
    cr.add_argument(
        "--min-recorded-s",
        type=float,
        default=None,
        help="[s] with --ego-from-recorded: vehicles on the road at least this long (5)",
    )
    parser.add_argument(
        "--no-plots", action="store_true", help="own world: do not render the PNG plots"
    )
    parser.add_argument("--quiet", "--no-progress", action="store_true", help="no progress bar")
    return parser


def _options(args: argparse.Namespace) -> dict[str, Any]:
    options: dict[str, Any] = {}
    if args.world in ("sim", "commonroad"):
        options["world_config"] = yaml_mapping(args.world_config, "--world-config")
    elif args.world_config:
        raise ConfigError("--world-config: the own world's option (--world sim)")
    modes = getattr(world_module(args.world), "TRAFFIC_MODES", ())  # the world's own list
    if args.traffic is not None and args.traffic not in modes:
        raise ConfigError(
            f"--traffic {args.traffic}: --world {args.world} has "
            + (f"the modes {', '.join(modes)}" if modes else "no traffic modes")
        )
    if args.world == "sim" and args.traffic is not None:
        options["world_config"] = {
            **(options["world_config"] or {}),
            "traffic_reacts_to_ego": args.traffic == modes[0],  # the first is reactive
        }
    options.update(_commonroad_options(args))
    if args.stuck_time is not None:
        if args.world != "sumo":
            raise ConfigError("--stuck-time: SUMO's option (--world sumo)")
        options["stuck_time_s"] = args.stuck_time
    net = _net_options(args)
    if net:
        options["net"] = net
    return options


def _commonroad_options(args: argparse.Namespace) -> dict[str, Any]:
    """CommonRoad's --traffic, --ego-from-recorded, --min-recorded-s (and where solutions
    go)."""
    given = [args.ego_from_recorded, args.min_recorded_s]
    if args.world != "commonroad":
        if any(value is not None for value in given):
            raise ConfigError("--ego-from-recorded, --min-recorded-s: need --world commonroad")
        return {}
    from cormcts_ros.tools.evaluate import world_commonroad as cr

    options: dict[str, Any] = {
        "traffic": args.traffic or cr.DEFAULT_TRAFFIC,
        "solutions_dir": str(Path(args.out or f"eval_out/{args.world}") / "solutions"),
    }
    selection = cr.recorded_selection(args.ego_from_recorded)
    if selection is not None:
        options["ego_from_recorded"] = selection
        options["min_recorded_s"] = (
            cr.DEFAULT_MIN_RECORDED_S if args.min_recorded_s is None else args.min_recorded_s
        )
    elif args.min_recorded_s is not None:
        raise ConfigError("--min-recorded-s: needs --ego-from-recorded")
    return options


NET_FLAGS = {  # option -> RouteNetworkParams field
    "goal_edge": "goal_edge",
    "demand_vph": "demand_vph_per_lane",
    "ego_depart_lane": "ego_lane",
    "ego_depart_pos": "ego_depart_pos_m",
}


def _net_options(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--net`` options as RouteNetworkParams fields ({} without --net)."""
    given = [flag for flag in NET_FLAGS if getattr(args, flag) is not None]
    if args.net is None:
        if args.route or given:
            raise ConfigError("--route, --goal-edge, --demand-vph, --ego-depart-*: need --net")
        return {}
    if args.world != "sumo":
        raise ConfigError("--net: SUMO's option (--world sumo)")
    if not args.route:
        raise ConfigError("--net: needs --route EDGE,EDGE,...")
    if args.scenarios:
        raise ConfigError("--net and --scenarios: one or the other")
    net = {"net_file": str(Path(args.net).resolve()), "route": _split(args.route)}
    net.update({NET_FLAGS[flag]: getattr(args, flag) for flag in given})
    return net


def _validate(args: argparse.Namespace):
    """(world module, scenarios, planners, rate, planner config, world options); ConfigError if
    invalid."""
    world = world_module(args.world)
    options = _options(args)
    scenarios = world.resolve_scenarios(
        _split(args.scenarios) if args.scenarios else world.default_scenarios(), options
    )
    planners = _split(args.planners) if args.planners else list(world.DEFAULT_PLANNERS)
    unknown = [p for p in planners if p not in EVAL_PLANNER_NAMES]
    if unknown:
        raise ConfigError(
            f"--planners: unknown planner {unknown[0]!r} (known: {', '.join(EVAL_PLANNER_NAMES)})"
        )
    if not scenarios or not planners:
        raise ConfigError("--scenarios and --planners must not be empty")
    if args.episodes < 0:
        raise ConfigError("--episodes: must be >= 0")
    if args.jobs < 1:
        raise ConfigError("--jobs: must be >= 1")
    if args.address and args.executor != "ray":
        raise ConfigError("--address: only with --executor ray")
    rate_hz = args.rate_hz
    if args.decision_period is not None:
        rate_hz = 1.0 / args.decision_period
    rate_hz = rate_hz if rate_hz is not None else world.DEFAULT_RATE_HZ
    if not rate_hz > 0.0:
        raise ConfigError("--rate-hz: must be > 0")
    planner_config = planner_config_from_args(args)
    if args.backend:
        planner_config = dataclasses.replace(
            planner_config, search=dataclasses.replace(planner_config.search, backend=args.backend)
        )
    world.check(scenarios, planners, rate_hz, options)
    return world, scenarios, planners, rate_hz, planner_config, options


def plan_tasks(argv: Sequence[str], default_world: str = "sim") -> list:
    """The episode tasks a command line describes (ConfigError if invalid)."""
    args = build_parser(default_world).parse_args(list(argv))
    return _tasks(args, *_validate(args)[1:])


def _tasks(
    args: argparse.Namespace, scenarios, planners, rate_hz, planner_config, options
) -> list:
    """The tasks of validated options (nominal traces kept in the own world, for its plots)."""
    if args.world == "commonroad":  # the files are the episodes
        from cormcts_ros.tools.evaluate.world_commonroad import build_tasks as commonroad_tasks

        return commonroad_tasks(
            planners, args.seed, planner_config, rate_hz, args.supervisor, options
        )
    return build_tasks(
        args.world,
        scenarios,
        planners,
        args.episodes,
        args.nominal,
        args.seed,
        planner_config,
        rate_hz,
        args.supervisor,
        options,
        keep_nominal_traces=args.world == "sim",
    )


def main(argv: Sequence[str] | None = None, default_world: str = "sim") -> int:
    """Entry point of ``python -m cormcts_ros.eval`` (and, with ``default_world="sumo"``,
    ``sumo_eval``)."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(default_world).parse_args(argv)
    try:
        _, scenarios, planners, rate_hz, planner_config, options = _validate(args)
    except (ConfigError, OSError, yaml.YAMLError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    backend = planner_config.search.backend
    tasks = _tasks(args, scenarios, planners, rate_hz, planner_config, options)
    out = Path(args.out or f"eval_out/{args.world}")
    command = (
        "python -m cormcts_ros.eval "
        if default_world == "sim"
        else "python -m cormcts_ros.sumo_eval "
    ) + " ".join(shlex.quote(a) for a in argv)
    started = time.perf_counter()
    bar = _progress_bar(len(tasks), args.quiet)
    try:
        results = run_tasks(
            tasks,
            args.executor,
            min(args.jobs, max(1, len(tasks))),
            backend,
            args.address,
            bar.update,
        )
    finally:
        bar.close()
    wall_s = time.perf_counter() - started
    records = [record for record, _ in results]
    traces = [trace for _, trace in results if trace is not None]
    sort_records(records, scenarios, planners)
    rows = aggregate(records)
    plots = _render(out, args, records, traces, scenarios, planners)
    environment = _environment(args.world, args.executor, args.jobs)
    markdown = results_markdown(
        args.world, rows, records, planners, plots, command, wall_s, environment
    )
    write_results(out, records, rows, markdown, {"command": command, "world": args.world})
    _write_traces(out, traces)
    for row in rows:
        low, high = row["success_ci95"]
        print(
            f"{row['scenario']:24s} {row['planner']:22s} "
            f"{'nominal' if row['nominal'] else 'family ':7s} n={row['episodes']:4d} "
            f"success={100 * row['success_rate']:5.1f}% ({100 * low:.0f}-{100 * high:.0f}) "
            f"collisions={row['collisions']} stuck={row['stuck']} missed={row['missed']} "
            f"timeouts={row['timeouts']} errors={row['errors']}"
        )
    print(
        f"{len(records)} episodes in {wall_s:.1f} s ({len(records) / max(wall_s, 1e-9):.2f} "
        f"episodes/s, "
        f"{args.executor} executor, {args.jobs} jobs); results in {out}/results.md"
    )
    return 0


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _progress_bar(total: int, quiet: bool):
    if quiet:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm comes with the eval extra
        return _NoBar()
    return tqdm(total=total, unit="ep", file=sys.stderr, dynamic_ncols=True)


def _render(
    out: Path, args: argparse.Namespace, records, traces, scenarios, planners
) -> list[str]:
    if args.world != "sim" or args.no_plots:
        return []
    from cormcts_ros.tools.evaluate.plots import render_all
    from cormcts_ros.worlds.scenario import load_scenario

    return render_all(
        out / "plots", records, traces, [load_scenario(s) for s in scenarios], planners
    )


def _write_traces(out: Path, traces: list[dict[str, Any]]) -> None:
    if not traces:
        return
    trace_dir = out / "trajectories"
    trace_dir.mkdir(parents=True, exist_ok=True)
    for trace in traces:
        with open(
            trace_dir / f"{trace['scenario']}__{trace['planner']}.json", "w", encoding="utf-8"
        ) as stream:
            json.dump(trace, stream)


def _environment(world: str, executor: str, jobs: int) -> str:
    where = f"{executor} executor, {jobs} jobs"
    if world == "sumo":
        from cormcts_ros.worlds.sumo.networks import sumo_version

        return f"SUMO {sumo_version()}, {where}"
    return where


def sumo_main(argv: Sequence[str] | None = None) -> int:
    """``python -m cormcts_ros.sumo_eval``: :func:`main` in SUMO."""
    return main(argv, default_world="sumo")


if __name__ == "__main__":
    sys.exit(main())
