"""Run one closed-loop episode in the CommonRoad world, then score it.

The loop is :func:`cormcts_ros.worlds.episode.drive` (the same in every world), at the
own world's replanning rate (:class:`~cormcts_ros.worlds.sim.episode.EpisodeConfig`), on
a :class:`.world.CommonRoadWorld`; the run is the own world's :class:`EpisodeRun` (so its
metrics are the own world's, :func:`cormcts_ros.worlds.sim.metrics.episode_record`) plus
the CommonRoad scoring of :mod:`.scoring`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cormcts_ros.planner.protocol import Planner
from cormcts_ros.planner.supervised import is_supervised
from cormcts_ros.worlds.commonroad.episode_setup import CommonRoadEpisode
from cormcts_ros.worlds.commonroad.scoring import score
from cormcts_ros.worlds.commonroad.traffic import DEFAULT_INTERACTION_MARGIN_MPS2, TrafficMode
from cormcts_ros.worlds.commonroad.world import CommonRoadWorld, PoseLog
from cormcts_ros.worlds.episode import drive
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.episode import EpisodeConfig, EpisodeRun, Trace


@dataclass
class CommonRoadRun:
    """An episode's own-world run, its world poses and its CommonRoad scores."""

    episode: CommonRoadEpisode
    mode: TrafficMode
    run: EpisodeRun
    log: PoseLog
    scores: dict[str, Any]
    reactive_ids: tuple[int, ...]
    dt_s: float


def run_commonroad_episode(
    episode: CommonRoadEpisode,
    planner: Planner,
    mode: TrafficMode = TrafficMode.REPLAY,
    episode_config: EpisodeConfig | None = None,
    world_config: WorldConfig | None = None,
    solutions_dir: str | None = None,
    interaction_margin_mps2: float = DEFAULT_INTERACTION_MARGIN_MPS2,
) -> CommonRoadRun:
    """Drive ``planner`` through the episode until an ending rule fires, and score it."""
    episode_config = episode_config or EpisodeConfig()
    world = CommonRoadWorld(episode, world_config, mode, interaction_margin_mps2)
    every = episode_config.replan_every_steps(world.config.dt_s)
    trace = Trace()
    outcome, plans = drive(world, planner, every, episode_config.time_budget_s, trace.record)
    trace.record(world)
    e = world.ego
    run = EpisodeRun(
        episode.instance,
        getattr(planner, "name", type(planner).__name__),
        outcome,
        trace,
        plans,
        e.lane_changes_started,
        e.aeb_interventions,
        e.aeb_time_s,
        world.traffic.traffic_collisions,
        world.time_s,
        e.lane_change_aborts,
        is_supervised(planner),
    )
    reactive = tuple(world.traffic.reactive_ids)
    scores = score(
        world.log,
        episode.planning_problem,
        episode.scenario_id,
        episode.planning_problem_id,
        episode.replaced_vehicle_id,
        world.collided_with,
        set(reactive),
        (world.config.ego_length_m, world.config.ego_width_m),
        solutions_dir,
    )
    return CommonRoadRun(
        episode, TrafficMode(mode), run, world.log, scores, reactive, world.config.dt_s
    )
