"""``python -m cormcts_ros.sumo_eval``: scenarios x planners x seeded episodes in SUMO.

Same options as the closed-loop evaluation command (``--scenarios``, ``--planners``,
``--episodes``, ``--nominal``, ``--seed``, ``--out``, ``--jobs`` and the planner options
``--planner-config``, ``--node-budget``, ``--time-budget-s``, ``--tree-reuse``); episodes run in
parallel worker processes (libsumo holds one simulation per process), with a progress
bar. Writes ``OUT/results.md``, ``OUT/results.json`` (one row per scenario x planner)
and ``OUT/episodes.jsonl`` (one line per episode). Needs the ``sumo`` extra
(eclipse-sumo, libsumo, sumolib). Example::

    python -m cormcts_ros.sumo_eval --scenarios lane_end,exit --planners cor_mp,cor_mcts \\
        --episodes 200 --out out/sumo --jobs 2
"""

from __future__ import annotations

import argparse
import concurrent.futures
import multiprocessing
import os
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from cormcts_ros.planner.config import ConfigError, PlannerConfig, config_from_dict, config_to_dict
from cormcts_ros.tools.evaluate.planner_options import (
    add_planner_arguments,
    planner_config_from_args,
)

DEFAULT_EPISODES = 20
DEFAULT_OUT = "out/sumo"
DEFAULT_PLANNERS = ("cor_mp", "cor_mcts", "cor_mcts_no_pruning", "idm_mobil", "sumo_driver")


@dataclass(frozen=True)
class Task:
    """One episode to run in a worker."""

    scenario: str
    planner: str
    seed: int
    nominal: bool
    decision_period_s: float
    stuck_time_s: float
    planner_config: dict = field(default_factory=dict)  # PlannerConfig overrides (config_to_dict form)
    supervisor: bool = False  # decisions go through the core's TacticalSupervisor


def sumo_available() -> str:
    """'' when the SUMO extra is importable, else the reason it is not."""
    import importlib

    try:
        importlib.import_module("libsumo")
        importlib.import_module("sumolib")
    except ImportError as exc:  # pragma: no cover - depends on the environment
        return f"the SUMO extra is not installed ({exc}); pip install 'cormcts_ros[sumo]'"
    return ""


def run_task(task: Task):
    """Worker entry point: run one episode, turn an exception into an 'error' result."""
    from cormcts_ros.worlds.sumo.harness import EpisodeResult, HarnessConfig, run_episode
    from cormcts_ros.worlds.sumo.policies import make_policy
    from cormcts_ros.worlds.sumo.scenarios import episode_spec

    start = time.perf_counter()
    spec = episode_spec(task.scenario, task.seed, task.nominal)
    config = HarnessConfig(decision_period_s=task.decision_period_s, stuck_time_s=task.stuck_time_s,
                           planner=config_from_dict(PlannerConfig, task.planner_config))
    try:
        policy = make_policy(task.planner, spec.seed, config.planner, supervised=task.supervisor)
        return run_episode(spec, policy, config)
    except Exception as exc:  # noqa: BLE001 - reported as an 'error' row, never hidden
        return EpisodeResult(
            scenario=task.scenario, planner=task.planner, seed=task.seed, nominal=task.nominal, outcome="error",
            detail=f"{type(exc).__name__}: {exc}", sim_time_s=0.0, distance_m=0.0, mean_speed_mps=0.0,
            lane_changes=0, decisions=0, plan_times_ms=(), ego_collisions=0, background_collisions=0,
            background_teleports=0, insertion_failures=0, min_accel_mps2=0.0, final_edge="", final_s_m=0.0,
            final_lane=-1, feature_s_m=spec.network.feature_s_m, wall_time_s=round(time.perf_counter() - start, 3))


def _split(text: str) -> list[str]:
    return [item.strip() for item in text.split(",") if item.strip()]


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    from cormcts_ros.worlds.sumo.networks import SUMO_SCENARIO_NAMES

    parser = argparse.ArgumentParser(prog="python -m cormcts_ros.sumo_eval", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenarios", default=",".join(SUMO_SCENARIO_NAMES),
                        help=f"comma-separated SUMO scenarios (default: all: {','.join(SUMO_SCENARIO_NAMES)})")
    parser.add_argument("--planners", default=",".join(DEFAULT_PLANNERS),
                        help="comma-separated planners/policies (default: %(default)s; idm_mobil is skipped with a "
                             "warning when cormcts_ros/worlds/sim/idm_mobil_planner.py is absent)")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES,
                        help="seeded episodes per scenario x planner (default: %(default)s)")
    parser.add_argument("--nominal", action="store_true",
                        help="only the nominal (paper) case of each scenario: no background traffic, deterministic, "
                             "so one episode each")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode k uses seed + k")
    parser.add_argument("--out", default=DEFAULT_OUT, help="output directory (default: %(default)s)")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                        help="worker processes (default: %(default)s)")
    parser.add_argument("--decision-period", type=float, default=0.5, help="[s] policy period (default: 0.5)")
    parser.add_argument("--stuck-time", type=float, default=10.0, help="[s] stuck window (default: 10)")
    add_planner_arguments(parser)
    parser.add_argument("--supervisor", action="store_true",
                        help="run our planners and idm_mobil through the core's TacticalSupervisor (as the node does)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if args.jobs < 1:
        parser.error("--jobs must be >= 1")
    return args


def _validate(scenarios: list[str], planners: list[str]) -> list[str]:
    """Check names; drop idm_mobil (with a warning) when its module is absent."""
    from cormcts_ros.worlds.sumo.policies import IDM_MOBIL, POLICY_NAMES, idm_mobil_available
    from cormcts_ros.worlds.sumo.scenarios import get_scenario

    for name in scenarios:
        get_scenario(name)
    unknown = [p for p in planners if p not in POLICY_NAMES]
    if unknown:
        raise ConfigError(f"planner: unknown {unknown[0]!r} (known: {', '.join(POLICY_NAMES)})")
    if IDM_MOBIL in planners and not idm_mobil_available():
        print("warning: idm_mobil skipped: cormcts_ros/worlds/sim/idm_mobil_planner.py is not in this tree",
              file=sys.stderr)
        planners = [p for p in planners if p != IDM_MOBIL]
    return planners


def make_tasks(args: argparse.Namespace, scenarios: list[str], planners: list[str]) -> list[Task]:
    """One task per episode; ConfigError if the planner options are invalid."""
    episodes = 1 if args.nominal else args.episodes
    planner_config = config_to_dict(planner_config_from_args(args))
    return [Task(scenario, planner, args.seed + k, args.nominal, args.decision_period, args.stuck_time,
                 planner_config, args.supervisor)
            for k in range(episodes) for scenario in scenarios for planner in planners]


class _NoBar:
    """Stand-in when tqdm (the ``eval`` extra) is not installed."""

    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress_bar(total: int, quiet: bool):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm comes with the eval extra
        return _NoBar()
    return tqdm(total=total, unit="episode", disable=quiet, file=sys.stderr, dynamic_ncols=True)


def run_tasks(tasks: list[Task], jobs: int, quiet: bool) -> list:
    """Run the tasks (in worker processes when jobs > 1) with a progress bar."""
    results = []
    bar = _progress_bar(len(tasks), quiet)
    try:
        if jobs == 1:
            for task in tasks:
                results.append(run_task(task))
                bar.update(1)
            return results
        context = multiprocessing.get_context("spawn")  # libsumo state must not be forked
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            futures = [pool.submit(run_task, task) for task in tasks]
            for future in concurrent.futures.as_completed(futures):
                results.append(future.result())
                bar.update(1)
    finally:
        bar.close()
    return results


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the process exit code."""
    args = parse_args(argv)
    reason = sumo_available()
    if reason:
        print(f"error: {reason}", file=sys.stderr)
        return 2
    from cormcts_ros.tools.evaluate.report_sumo import write_results
    from cormcts_ros.worlds.sumo.networks import sumo_version

    scenarios = _split(args.scenarios)
    try:
        planners = _validate(scenarios, _split(args.planners))
        tasks = make_tasks(args, scenarios, planners)
    except (ConfigError, OSError, yaml.YAMLError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    results = run_tasks(tasks, args.jobs, args.quiet)
    results.sort(key=lambda r: (scenarios.index(r.scenario), planners.index(r.planner), r.seed))
    command = "python -m cormcts_ros.sumo_eval " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
    rows = write_results(Path(args.out), results, command, sumo_version())
    elapsed = time.perf_counter() - start
    for row in rows:
        print(f"{row['scenario']:24s} {row['planner']:22s} n={row['episodes']:4d} "
              f"success={100 * row['success_rate']:5.1f}% collisions={row['collisions']} stuck={row['stuck']} "
              f"missed={row['missed']} teleports={row['teleports']} timeouts={row['timeouts']} "
              f"errors={row['errors']} speed={row['mean_speed_mps']} m/s plan_med={row['plan_time_median_ms']} ms")
    print(f"{len(tasks)} episodes in {elapsed:.1f} s ({elapsed / max(len(tasks), 1):.2f} s/episode wall, "
          f"{args.jobs} jobs); results in {args.out}/results.md and results.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
