"""The planning cycle's rating of a decision (pure, no node)."""

from __future__ import annotations

from cormcts_ros.planner import PlannerConfig, make_planner
from cormcts_ros.ros.params import planner_specs, planning_settings_from_values
from cormcts_ros.ros.planning_cycle import InputAssessment, cycle_level
from msg_adapters import Level
from support.scenes import exit_blocked


def test_the_node_reports_a_given_up_mission_as_warn() -> None:
    settings = planning_settings_from_values({s.name: s.default for s in planner_specs()})
    decision = make_planner("cor_mcts", PlannerConfig()).plan(exit_blocked())
    assessment = InputAssessment(None, (), 0.0, 0.0, Level.OK)
    level, problems = cycle_level(decision, assessment, settings)
    assert level is Level.WARN
    assert "planner: mission unreachable (take_exit): driving on" in problems
