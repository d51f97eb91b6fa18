"""A mission that can no longer be reached is given up safely: drive on, never STOP on a
road that is free to drive on; STOP stays only where driving on has no safe maneuver."""

from __future__ import annotations

from cormcts_ros.planner import Maneuver, PlannerConfig, Scene, make_planner
from cormcts_ros.planner.search.mcts import MISSION_UNREACHABLE
from cormcts_ros.worlds.scenario import load_scenario
from support.scenes import exit_blocked


def test_unreachable_exit_drives_on_instead_of_stopping() -> None:
    decision = make_planner("cor_mcts", PlannerConfig()).plan(exit_blocked())
    assert not decision.fallback and decision.maneuver is not Maneuver.STOP
    assert decision.maneuver in (Maneuver.KEEP_LANE_ACCELERATE, Maneuver.KEEP_LANE_SAME_SPEED)
    assert decision.extra[MISSION_UNREACHABLE] == "take_exit"
    assert decision.reason.startswith("mission unreachable (take_exit): driving on")
    assert decision.ego_lane == 1 and decision.target_lane == 1


def test_a_reachable_mission_is_not_given_up() -> None:
    instance = load_scenario("exit").nominal()
    scene = Scene.build(instance.ego_state(), instance.agents(), instance.road, instance.mission)
    decision = make_planner("cor_mcts", PlannerConfig()).plan(scene)
    assert MISSION_UNREACHABLE not in decision.extra


def test_stop_stays_when_driving_on_is_not_safe_either() -> None:
    decision = make_planner("cor_mcts", PlannerConfig()).plan(exit_blocked(blocked_ahead=True))
    assert decision.fallback and decision.maneuver is Maneuver.STOP
    assert MISSION_UNREACHABLE not in decision.extra
