"""The decision names its lanes: the ego's lane, each maneuver's target lane and end speed."""

from __future__ import annotations

import pytest

from cormcts_ros.planner import Maneuver, PlannerConfig, make_planner
from msg_adapters import decision_to_values_dict
from support.scenes import nominal_scene


@pytest.mark.parametrize("planner", ["cor_mcts", "cor_mp"])
def test_lane_end_decision_names_lanes_and_speeds(planner: str) -> None:
    scene = nominal_scene("lane_end")  # ego in lane 0 of two lanes
    decision = make_planner(planner, PlannerConfig()).plan(scene)
    v0 = scene.ego.speed_mps
    assert decision.ego_lane == 0
    value = decision.value_of
    assert value(Maneuver.CHANGE_LANE_LEFT).target_lane == 1
    assert value(Maneuver.CHANGE_LANE_RIGHT).target_lane is None  # no lane to the right
    for m in (Maneuver.KEEP_LANE_ACCELERATE, Maneuver.KEEP_LANE_SAME_SPEED, Maneuver.STOP):
        assert value(m).target_lane == 0
    assert value(Maneuver.KEEP_LANE_ACCELERATE).target_speed_mps > v0
    assert value(Maneuver.KEEP_LANE_SAME_SPEED).target_speed_mps == pytest.approx(v0)
    m = PlannerConfig().maneuver  # 5 s steps at the maneuvers' accelerations
    decel_end = max(0.0, v0 - m.decel_mps2 * m.step_duration_s)
    assert value(Maneuver.KEEP_LANE_DECELERATE).target_speed_mps == pytest.approx(decel_end)
    assert value(Maneuver.STOP).target_speed_mps == 0.0
    assert decision.target_lane == value(decision.maneuver).target_lane
    payload = decision_to_values_dict(decision)
    assert payload["ego_lane"] == 0 and payload["target_lane"] == decision.target_lane
    entries = {e["maneuver"]: e for e in payload["maneuvers"]}
    assert entries["CHANGE_LANE_LEFT"]["target_lane"] == 1
    assert entries["CHANGE_LANE_RIGHT"]["target_lane"] is None
    assert entries["KEEP_LANE_ACCELERATE"]["target_speed_mps"] > v0


def test_ego_in_the_left_lane_targets_the_lane_to_its_right() -> None:
    scene = nominal_scene("open_road")
    left = type(scene.ego)(scene.ego.s_m, scene.road.lane_center_d_m(1), scene.ego.speed_mps)
    scene = type(scene).build(left, list(scene.agents.to_agents()), scene.road, scene.mission)
    decision = make_planner("cor_mcts", PlannerConfig()).plan(scene)
    assert decision.ego_lane == 1
    assert decision.value_of(Maneuver.CHANGE_LANE_RIGHT).target_lane == 0
    assert decision.value_of(Maneuver.CHANGE_LANE_LEFT).target_lane is None


@pytest.mark.parametrize("planner", ["cor_mcts", "cor_mp"])
def test_a_lane_change_in_progress_assumes_the_lane_being_entered(planner: str) -> None:
    """The ego half-way from lane 1 to lane 0 (d 2.6 m, heading to the right): the planner
    assumes lane 0, where its keep-lane maneuvers continue the change."""
    scene = nominal_scene("open_road")
    moving = type(scene.ego)(scene.ego.s_m, 2.6, scene.ego.speed_mps, 0.0, -0.14)
    scene = type(scene).build(moving, list(scene.agents.to_agents()), scene.road, scene.mission)
    assert scene.road.lane_at_d(2.6) == 1
    decision = make_planner(planner, PlannerConfig()).plan(scene)
    assert decision.ego_lane == 0
    assert decision.value_of(Maneuver.KEEP_LANE_SAME_SPEED).target_lane == 0
    assert decision.value_of(Maneuver.CHANGE_LANE_LEFT).target_lane == 1
