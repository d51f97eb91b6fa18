"""Small scene builders shared by the core tests."""

from __future__ import annotations

import math

from cormcts_ros.planner import Agent, EgoState, Lane, Mission, Road, Scene
from cormcts_ros.worlds.scenario import load_scenario

KPH = 1.0 / 3.6


def two_lane_road(left_end_m: float = math.inf) -> Road:
    return Road(
        (Lane(speed_limit_mps=50 * KPH), Lane(speed_limit_mps=50 * KPH, end_s_m=left_end_m))
    )


def scene(
    agents=(),
    road: Road | None = None,
    ego_speed_mps: float = 20 * KPH,
    ego_lane: int = 0,
    mission: Mission | None = None,
) -> Scene:
    road = road or two_lane_road()
    ego = EgoState(0.0, road.lane_center_d_m(ego_lane), ego_speed_mps)
    return Scene.build(ego, list(agents), road, mission)


def lead(
    s_m: float = 30.0, speed_mps: float = 20 * KPH, lane_d_m: float = 0.0, agent_id: int = 1
) -> Agent:
    return Agent(agent_id, s_m, lane_d_m, speed_mps)


def nominal_scene(name: str) -> Scene:
    instance = load_scenario(name).nominal()
    return Scene.build(instance.ego_state(), instance.agents(), instance.road, instance.mission)
