"""The own closed-loop world (:mod:`cormcts_ros.worlds.sim`) as an evaluation world."""

from __future__ import annotations

import time
from typing import Any, Callable, Sequence

from cormcts_ros.planner.config import ConfigError, PlannerConfig, config_from_dict
from cormcts_ros.planner.supervisor import SupervisorConfig
from cormcts_ros.tools.evaluate.planners import SUMO_DRIVER, make_eval_planner
from cormcts_ros.tools.evaluate.tasks import EpisodeTask
from cormcts_ros.worlds.scenario import SCENARIO_NAMES, Scenario, load_scenario, sample_instance
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.episode import EpisodeConfig, EpisodeRun, run_episode
from cormcts_ros.worlds.sim.metrics import episode_record
from cormcts_ros.worlds.sim.world import World

NAME = "sim"


def default_scenarios() -> tuple[str, ...]:
    """The shipped scenario files."""
    return SCENARIO_NAMES


DEFAULT_PLANNERS: tuple[str, ...] = ("cor_mp", "cor_mcts", "cor_mcts_no_pruning", "idm_mobil")
DEFAULT_RATE_HZ = EpisodeConfig().replan_rate_hz
# --traffic: reactive (the default) or non_reactive (WorldConfig.traffic_reacts_to_ego False)
TRAFFIC_MODES: tuple[str, ...] = ("reactive", "non_reactive")
PROCESS_START = "fork"  # worker processes: nothing here holds state that must not be forked


def resolve_scenarios(names_or_paths: Sequence[str], options: dict[str, Any]) -> list[str]:
    """Scenario names for shipped names and scenario files; the files' paths go to ``options``."""
    names = []
    for item in names_or_paths:
        scenario = load_scenario(item)
        names.append(scenario.name)
        if scenario.name != item:
            options.setdefault("scenario_sources", {})[scenario.name] = str(scenario.source)
    return names


def check(
    scenarios: Sequence[str], planners: Sequence[str], rate_hz: float, options: dict[str, Any]
) -> None:
    """Raise ConfigError for what this world cannot run."""
    if SUMO_DRIVER in planners:
        raise ConfigError(f"planner: {SUMO_DRIVER} runs in SUMO only (--world sumo)")
    world_config = config_from_dict(WorldConfig, options.get("world_config"))
    EpisodeConfig(rate_hz).replan_every_steps(world_config.dt_s)


_SCENARIO_CACHE: dict[str, Scenario] = {}


def run(
    task: EpisodeTask, observer: Callable[[World], None] | None = None
) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Run one episode; its record and, when asked, its trace (for the plots). ``observer``
    sees the world before every step (``python -m cormcts_ros.tools.trace_episode``)."""
    start = time.perf_counter()
    source = task.world_options.get("scenario_sources", {}).get(task.scenario, task.scenario)
    scenario = _SCENARIO_CACHE.get(source)
    if scenario is None:
        scenario = _SCENARIO_CACHE.setdefault(source, load_scenario(source))
    instance = scenario.nominal() if task.nominal else sample_instance(scenario, task.seed)
    planner = make_eval_planner(
        task.planner,
        config_from_dict(PlannerConfig, task.planner_config),
        SupervisorConfig() if task.supervisor else None,
    )
    world_config = config_from_dict(WorldConfig, task.world_options.get("world_config"))
    episode = EpisodeConfig(task.decision_rate_hz)
    run_ = run_episode(instance, planner, episode, world_config, observer=observer)
    record = episode_record(run_, world_config.dt_s, task.nominal, task.episode)
    record.update(
        world=NAME,
        scenario=scenario.name,
        seed=task.seed,
        detail=run_.outcome.value,
        traffic_mode=TRAFFIC_MODES[0 if world_config.traffic_reacts_to_ego else 1],
        wall_time_s=round(time.perf_counter() - start, 3),
    )
    return record, (trace_payload(run_) if task.keep_trace else None)


def trace_payload(run_: EpisodeRun) -> dict[str, Any]:
    """The nominal episode's path and decisions (the path plots read it)."""
    return {
        "scenario": run_.instance.name,
        "planner": run_.planner,
        "outcome": run_.outcome.value,
        "trace": run_.trace.as_dict(),
        "supervisor": run_.supervised,
        "plans": [
            {
                "time_s": p.time_s,
                "maneuver": p.maneuver,
                "planner_maneuver": p.planner_maneuver,
                "rule": p.rule,
                "elapsed_ms": round(p.elapsed_ms, 3),
                "nodes": p.nodes,
                "depth": p.depth,
            }
            for p in run_.plans
        ],
    }
