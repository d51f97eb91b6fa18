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
from cormcts_ros.worlds.commonroad.episode_setup import CommonRoadEpisode
from cormcts_ros.worlds.commonroad.scoring import score
from cormcts_ros.worlds.commonroad.traffic import DEFAULT_INTERACTION_MARGIN_MPS2, TrafficMode
from cormcts_ros.worlds.commonroad.world import CommonRoadWorld, PoseLog
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.episode import EpisodeConfig, EpisodeRun, drive_world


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
    world = CommonRoadWorld(episode, world_config, mode, interaction_margin_mps2)
    run = drive_world(world, episode.instance, planner, episode_config)
    reactive = tuple(world.traffic.reactive_ids)
    scores = score(
        world.log,
        episode.planning_problem,
        episode.scenario_id,
        episode.planning_problem_id,
        episode.replaced_vehicle_id,
        world.collided_with,
        None if run.collision_kind is None else (run.collision_kind, bool(run.at_fault)),
        (world.config.ego_length_m, world.config.ego_width_m),
        solutions_dir,
    )
    return CommonRoadRun(
        episode, TrafficMode(mode), run, world.log, scores, reactive, world.config.dt_s
    )
