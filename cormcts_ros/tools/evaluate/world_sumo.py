"""SUMO (:mod:`cormcts_ros.worlds.sumo`) as an evaluation world (the ``sumo`` extra)."""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Sequence

from cormcts_ros.planner.config import ConfigError, PlannerConfig, config_from_dict
from cormcts_ros.planner.supervisor import SupervisorConfig
from cormcts_ros.tools.evaluate.planners import make_eval_planner
from cormcts_ros.tools.evaluate.tasks import EpisodeTask
from cormcts_ros.worlds.outcome import STUCK_WINDOW_S

NAME = "sumo"
DEFAULT_PLANNERS: tuple[str, ...] = (
    "cor_mp",
    "cor_mcts",
    "cor_mcts_no_pruning",
    "idm_mobil",
    "sumo_driver",
)
DEFAULT_RATE_HZ = 2.0  # [Hz] decisions per second (a 0.5 s decision period)
PROCESS_START = "spawn"  # libsumo holds one simulation per process: never fork it


def available() -> str:
    """'' when the SUMO extra is importable, else the reason it is not."""
    import importlib

    try:
        importlib.import_module("libsumo")
        importlib.import_module("sumolib")
    except ImportError as exc:  # pragma: no cover - depends on the environment
        return f"the SUMO extra is not installed ({exc}); pip install 'cormcts_ros[sumo]'"
    return ""


def default_scenarios() -> tuple[str, ...]:
    """The six generated SUMO scenarios (their curved variants are named ``<name>_curved``)."""
    from cormcts_ros.worlds.sumo.networks import SUMO_SCENARIO_NAMES

    return tuple(SUMO_SCENARIO_NAMES)


def route_params(options: dict[str, Any]):
    """The user's network of ``--net/--route`` (None without it); ConfigError if invalid."""
    if "net" not in options:
        return None
    from cormcts_ros.worlds.sumo.networks import RouteNetworkParams

    net = dict(options["net"])
    net["route"] = tuple(net["route"])
    return RouteNetworkParams(**net)


def harness_config(rate_hz: float, options: dict[str, Any], planner: PlannerConfig):
    from cormcts_ros.worlds.sumo.harness import HarnessConfig

    return HarnessConfig(
        decision_period_s=1.0 / rate_hz,
        stuck_time_s=float(options.get("stuck_time_s", STUCK_WINDOW_S)),
        planner=planner,
    )


def resolve_scenarios(names: Sequence[str], options: dict[str, Any]) -> list[str]:
    """SUMO scenarios and the generated families are named (``check_scenario``); with
    ``--net`` the one scenario
    is the user's network, whose route is checked here (edges, connections)."""
    reason = available()
    if reason:
        raise ConfigError(reason)
    params = route_params(options)
    if params is not None:
        from cormcts_ros.worlds.sumo.networks import build_route_network

        build_route_network(params)
        return [params.label]
    from cormcts_ros.worlds.sumo.scenarios import check_scenario

    for name in names:
        check_scenario(name)
    return list(names)


def check(
    scenarios: Sequence[str], planners: Sequence[str], rate_hz: float, options: dict[str, Any]
) -> None:
    """Raise ConfigError for what this world cannot run."""
    harness_config(rate_hz, options, PlannerConfig())


def run(task: EpisodeTask) -> tuple[dict[str, Any], None]:
    """Run one episode (an exception becomes an ``error`` record, never hidden)."""
    from cormcts_ros.worlds.sumo.harness import run_episode
    from cormcts_ros.worlds.sumo.outcomes import ERROR_OUTCOME
    from cormcts_ros.worlds.sumo.route_scenarios import route_episode_spec
    from cormcts_ros.worlds.sumo.scenarios import episode_spec

    start = time.perf_counter()
    params = route_params(task.world_options)
    spec = (
        episode_spec(task.scenario, task.seed, task.nominal)
        if params is None
        else route_episode_spec(params, task.seed, task.nominal)
    )
    planner_config = config_from_dict(PlannerConfig, task.planner_config)
    config = harness_config(task.decision_rate_hz, task.world_options, planner_config)
    base = task.record_header(NAME)
    try:
        planner = make_eval_planner(
            task.planner, planner_config, SupervisorConfig() if task.supervisor else None
        )
        result = run_episode(spec, planner, config, task.planner)
    except Exception as exc:  # noqa: BLE001 - reported as an 'error' record, never hidden
        return {
            **base,
            "outcome": ERROR_OUTCOME,
            "success": False,
            "detail": f"{type(exc).__name__}: {exc}",
            "plan_times_ms": [],
            "wall_time_s": round(time.perf_counter() - start, 3),
        }, None
    record = dataclasses.asdict(result)
    record.update(
        base,
        success=result.success,
        duration_s=result.sim_time_s,
        plans=result.decisions,
        plan_times_ms=list(result.plan_times_ms),
        lane_changes_per_km=(
            result.lane_changes / (result.distance_m / 1000.0) if result.distance_m > 1.0 else 0.0
        ),
        time_to_complete_s=result.sim_time_s if result.success else None,
    )
    return record, None
