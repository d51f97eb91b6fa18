"""Closed-loop evaluation command: scenarios x planners x seeded episodes -> tables and plots.

    python -m cormcts_ros.eval --scenarios lane_end,exit --planners cor_mp,cor_mcts \
        --episodes 200 --seed 0 --out eval_out

Runs the nominal case of every scenario once per planner and, unless ``--nominal``,
``--episodes`` randomised instances of each scenario's family (the same seeds for all
planners), in parallel over processes. With ``--supervisor`` every planner's decisions go
through the core's TacticalSupervisor before the controller executes them. Writes to
``--out``: ``results.json`` (one row per scenario x planner x nominal/family),
``results.md``, ``episodes.jsonl`` (one line per episode), ``trajectories/`` (the nominal episodes) and ``plots/`` (paths as the paper's
Fig. 5c/d, planning-time violins as Fig. 5e). See docs/evaluation.md.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np
import yaml

from cormcts_ros.planner.config import ConfigError, PlannerConfig, config_from_dict, config_to_dict
from cormcts_ros.tools.evaluate.planner_options import (
    add_planner_arguments,
    planner_config_from_args,
    yaml_mapping,
)
from cormcts_ros.tools.evaluate.planners import EVAL_PLANNER_NAMES, make_eval_planner
from cormcts_ros.worlds.scenario import Scenario, load_scenario, sample_instance
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.episode import EpisodeConfig, EpisodeRun, run_episode
from cormcts_ros.worlds.sim.metrics import ROW_KEYS, aggregate, episode_record

DEFAULT_SCENARIOS = ("lane_end", "exit", "intersection_left_turn", "open_road")
DEFAULT_PLANNERS = EVAL_PLANNER_NAMES
DEFAULT_EPISODES = 20


@dataclass(frozen=True)
class Task:
    """One episode to run (picklable: sent to worker processes)."""

    scenario_source: str  # path of the scenario file
    scenario: str
    planner: str
    nominal: bool
    episode: int
    seed: int | None  # None for the nominal case
    planner_config: dict[str, Any]
    world_config: dict[str, Any]
    replan_rate_hz: float
    time_budget_s: float | None
    keep_trace: bool
    supervisor: bool = False


def episode_seed(base_seed: int, scenario: str, episode: int) -> int:
    """Deterministic per-episode seed, independent of the planner (same instances for all)."""
    state = np.random.SeedSequence([base_seed, zlib.crc32(scenario.encode("utf-8")), episode]).generate_state(1)
    return int(state[0])


# --- workers ------------------------------------------------------------------------------

_SCENARIO_CACHE: dict[str, Scenario] = {}


def run_task(task: Task) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Run one episode; returns its record and, when asked, its trace (for the plots)."""
    scenario = _SCENARIO_CACHE.get(task.scenario_source)
    if scenario is None:
        scenario = _SCENARIO_CACHE.setdefault(task.scenario_source, load_scenario(task.scenario_source))
    instance = scenario.nominal() if task.nominal else sample_instance(scenario, int(task.seed or 0))
    planner = make_eval_planner(task.planner, config_from_dict(PlannerConfig, task.planner_config))
    world_config = config_from_dict(WorldConfig, task.world_config)
    episode = EpisodeConfig(task.replan_rate_hz, task.time_budget_s, supervisor=task.supervisor)
    run = run_episode(instance, planner, episode, world_config)
    record = episode_record(run, world_config.dt_s, task.nominal, task.episode)
    record["scenario"] = task.scenario
    return record, (_trace_payload(run) if task.keep_trace else None)


def _trace_payload(run: EpisodeRun) -> dict[str, Any]:
    return {"scenario": run.instance.name, "planner": run.planner, "outcome": run.outcome.value,
            "trace": run.trace.as_dict(),
            "supervisor": run.supervised,
            "plans": [{"time_s": p.time_s, "maneuver": p.maneuver, "planner_maneuver": p.planner_maneuver,
                       "rule": p.rule, "elapsed_ms": round(p.elapsed_ms, 3), "nodes": p.nodes, "depth": p.depth}
                      for p in run.plans]}


def run_tasks(tasks: Sequence[Task], jobs: int, progress: bool) -> Iterator[tuple[dict[str, Any], dict | None]]:
    """Run tasks in-process (jobs == 1) or over a process pool, with a progress bar."""
    from tqdm import tqdm

    bar = tqdm(total=len(tasks), unit="ep", disable=not progress, dynamic_ncols=True)
    try:
        if jobs <= 1:
            for task in tasks:
                yield run_task(task)
                bar.update(1)
            return
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(run_task, task) for task in tasks]
            for future in as_completed(futures):
                yield future.result()
                bar.update(1)
    finally:
        bar.close()


# --- command line ---------------------------------------------------------------------

def _split(text: str) -> list[str]:
    return [item.strip() for item in text.split(",") if item.strip()]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m cormcts_ros.eval", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", default=",".join(DEFAULT_SCENARIOS),
                        help="comma-separated shipped scenario names or scenario file paths")
    parser.add_argument("--planners", default=",".join(DEFAULT_PLANNERS),
                        help=f"comma-separated planners ({', '.join(EVAL_PLANNER_NAMES)})")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES,
                        help="randomised family episodes per scenario and planner")
    parser.add_argument("--nominal", action="store_true", help="run only the nominal case of each scenario")
    parser.add_argument("--seed", type=int, default=0, help="base seed of the family instances")
    parser.add_argument("--out", default="eval_out", help="output directory")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (1: in-process)")
    parser.add_argument("--rate-hz", type=float, default=EpisodeConfig().replan_rate_hz,
                        help="replanning rate [Hz] (a whole number of 0.1 s world steps)")
    add_planner_arguments(parser)
    parser.add_argument("--world-config", default=None, help="YAML file with WorldConfig overrides")
    parser.add_argument("--supervisor", action="store_true",
                        help="run every planner through the TacticalSupervisor (commitment, gate, hold, "
                             "hysteresis, recovery)")
    parser.add_argument("--no-plots", action="store_true", help="do not render the PNG plots")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def build_tasks(args: argparse.Namespace, scenarios: Sequence[Scenario], planners: Sequence[str],
                planner_config: PlannerConfig, world_config: WorldConfig) -> list[Task]:
    """Nominal tasks (traces kept for the plots) and, unless --nominal, the family tasks."""
    pc, wc = config_to_dict(planner_config), config_to_dict(world_config)
    tasks: list[Task] = []
    for scenario in scenarios:
        for planner in planners:
            tasks.append(Task(scenario.source, scenario.name, planner, True, 0, None, pc, wc, args.rate_hz,
                              args.time_budget_s, True, args.supervisor))
            if args.nominal:
                continue
            for k in range(args.episodes):
                tasks.append(Task(scenario.source, scenario.name, planner, False, k,
                                  episode_seed(args.seed, scenario.name, k), pc, wc, args.rate_hz,
                                  args.time_budget_s, False, args.supervisor))
    return tasks


def _validate(args: argparse.Namespace) -> tuple[list[Scenario], list[str]]:
    scenarios = [load_scenario(name) for name in _split(args.scenarios)]
    planners = _split(args.planners)
    unknown = [p for p in planners if p not in EVAL_PLANNER_NAMES]
    if unknown:
        raise ConfigError(f"--planners: unknown planner {unknown[0]!r} (known: {', '.join(EVAL_PLANNER_NAMES)})")
    if not scenarios or not planners:
        raise ConfigError("--scenarios and --planners must not be empty")
    if args.episodes < 0:
        raise ConfigError("--episodes: must be >= 0")
    if args.jobs < 1:
        raise ConfigError("--jobs: must be >= 1")
    EpisodeConfig(args.rate_hz, args.time_budget_s).replan_every_steps(WorldConfig().dt_s)
    return scenarios, planners


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m cormcts_ros.eval`` and the ``cormcts_eval`` console script."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    args = build_parser().parse_args(argv)
    try:
        scenarios, planners = _validate(args)
        planner_config = planner_config_from_args(args)
        world_config = config_from_dict(WorldConfig, yaml_mapping(args.world_config, "--world-config"))
    except (ConfigError, OSError, yaml.YAMLError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    tasks = build_tasks(args, scenarios, planners, planner_config, world_config)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    records, traces = [], []
    for record, trace in run_tasks(tasks, min(args.jobs, max(1, len(tasks))), not args.no_progress):
        records.append(record)
        if trace is not None:
            traces.append(trace)
    wall_s = time.perf_counter() - started
    write_outputs(out, records, traces, scenarios, planners, args, wall_s)
    print(f"{len(records)} episodes in {wall_s:.1f} s ({wall_s / max(1, len(records)):.2f} s per episode, "
          f"{args.jobs} jobs); results in {out}/results.md")
    return 0


# --- outputs --------------------------------------------------------------------------

def _sort_key(record: dict[str, Any]) -> tuple:
    return (record["scenario"], record["planner"], not record["nominal"], record["episode"])


def build_rows(records: Sequence[dict[str, Any]], scenarios: Sequence[Scenario],
               planners: Sequence[str]) -> list[dict[str, Any]]:
    """One aggregated row per scenario x planner x nominal/family, in command-line order."""
    rows = []
    for scenario in scenarios:
        for nominal in (True, False):
            for planner in planners:
                group = [r for r in records if r["scenario"] == scenario.name and r["planner"] == planner
                         and r["nominal"] is nominal]
                if group:
                    rows.append(aggregate(group))
    return rows


def write_outputs(out: Path, records: list[dict[str, Any]], traces: list[dict[str, Any]],
                  scenarios: Sequence[Scenario], planners: Sequence[str], args: argparse.Namespace,
                  wall_s: float) -> None:
    records.sort(key=_sort_key)
    rows = build_rows(records, scenarios, planners)
    with open(out / "results.json", "w", encoding="utf-8") as stream:
        json.dump(rows, stream, indent=1)
    with open(out / "episodes.jsonl", "w", encoding="utf-8") as stream:
        for record in records:
            stream.write(json.dumps(record) + "\n")
    trace_dir = out / "trajectories"
    trace_dir.mkdir(exist_ok=True)
    for trace in traces:
        with open(trace_dir / f"{trace['scenario']}__{trace['planner']}.json", "w", encoding="utf-8") as stream:
            json.dump(trace, stream)
    plots: list[str] = []
    if not args.no_plots:
        from cormcts_ros.tools.evaluate.plots import render_all

        plots = render_all(out / "plots", records, traces, scenarios, planners)
    from cormcts_ros.tools.evaluate.report_sim import results_markdown

    text = results_markdown(rows, records, planners, plots, _command_line(args), wall_s)
    (out / "results.md").write_text(text, encoding="utf-8")


def _command_line(args: argparse.Namespace) -> str:
    parts = ["python -m cormcts_ros.eval", f"--scenarios {args.scenarios}", f"--planners {args.planners}"]
    parts.append("--nominal" if args.nominal else f"--episodes {args.episodes}")
    parts += [f"--seed {args.seed}", f"--rate-hz {args.rate_hz:g}", f"--out {args.out}"]
    if args.time_budget_s is not None:
        parts.append(f"--time-budget-s {args.time_budget_s:g}")
    if args.node_budget is not None:
        parts.append(f"--node-budget {args.node_budget}")
    if args.planner_config:
        parts.append(f"--planner-config {args.planner_config}")
    if args.world_config:
        parts.append(f"--world-config {args.world_config}")
    if args.supervisor:
        parts.append("--supervisor")
    if args.tree_reuse:
        parts.append("--tree-reuse")
    return " ".join(parts)


__all__ = ["ROW_KEYS", "Task", "build_parser", "build_rows", "episode_seed", "main", "run_task"]

if __name__ == "__main__":
    sys.exit(main())
