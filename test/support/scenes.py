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


def exit_blocked(blocked_ahead: bool = False) -> Scene:
    """The exit scenario 15 m before its window closes, the ego in lane 1 at 12 m/s and the
    exit lane beside it full: the exit cannot be reached any more."""
    instance = load_scenario("exit").nominal()
    road = instance.road
    ego = EgoState(95.0, road.lane_center_d_m(1), 12.0)
    agents = [Agent(1, 95.0, 0.0, 12.0), Agent(2, 85.0, 0.0, 12.0), Agent(3, 105.0, 0.0, 12.0)]
    if blocked_ahead:  # and a stopped car right ahead in the ego's lane
        agents.append(Agent(4, 104.0, road.lane_center_d_m(1), 0.0))
    return Scene.build(ego, agents, road, instance.mission)
