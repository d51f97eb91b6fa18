"""The node's reading of the decision pipeline (pure, no node): supervised, disabled, fallback."""

from __future__ import annotations

from cormcts_ros.planner import Maneuver, PlannerConfig, SupervisedPlanner, SupervisorConfig
from cormcts_ros.ros.cycle_supervision import (
    RULE_DISABLED,
    RULE_FALLBACK,
    RULE_SUPERVISOR_ERROR,
    supervise,
)
from cormcts_ros.ros.params import planner_specs, planning_settings_from_values
from cormcts_ros.ros.planning_cycle import CycleResult, InputAssessment, fallback_decision
from msg_adapters import Level
from support.scenes import scene
from support.scripted_planner import ScriptedPlanner

SETTINGS = planning_settings_from_values({s.name: s.default for s in planner_specs()})
ASSESSMENT = InputAssessment(None, (), 0.0, 0.0, Level.OK)


def planned(planner, sc) -> CycleResult:
    return CycleResult(planner.plan(sc, now_s=0.0), ASSESSMENT, Level.OK, (), scene=sc)


def fell_back(supervisor_error: bool = False) -> CycleResult:
    decision = fallback_decision(SETTINGS, None, "inputs stale")
    return CycleResult(
        decision, ASSESSMENT, Level.ERROR, ("x",), supervisor_error=supervisor_error
    )


def test_a_planned_cycle_reports_the_supervisors_record() -> None:
    inner = ScriptedPlanner(Maneuver.CHANGE_LANE_LEFT)
    pipeline = SupervisedPlanner(inner, SupervisorConfig(), PlannerConfig())
    supervision = supervise(pipeline, planned(pipeline, scene(ego_speed_mps=8.0)))
    assert supervision.supervised is pipeline.last_supervision
    assert supervision.supervised.rule == "planner" and pipeline.supervisor.lane_change_active


def test_a_fallback_forgets_the_lane_change_and_tells_the_planner() -> None:
    inner = ScriptedPlanner(Maneuver.CHANGE_LANE_LEFT)
    pipeline = SupervisedPlanner(inner, SupervisorConfig(), PlannerConfig())
    supervise(pipeline, planned(pipeline, scene(ego_speed_mps=8.0)))
    supervision = supervise(pipeline, fell_back())
    assert supervision.supervised.rule == RULE_FALLBACK and supervision.level is Level.ERROR
    assert not pipeline.supervisor.lane_change_active  # a lane change is not tracked blind
    assert inner.executed[-1] is SETTINGS.fallback_maneuver  # a kept tree must match
    assert supervise(pipeline, fell_back(True)).supervised.rule == RULE_SUPERVISOR_ERROR


def test_without_a_supervisor_the_planners_choice_is_published_as_disabled() -> None:
    inner = ScriptedPlanner(Maneuver.CHANGE_LANE_LEFT)
    supervision = supervise(inner, planned(inner, scene(ego_speed_mps=8.0)))
    assert supervision.supervised.rule == RULE_DISABLED
    assert supervision.supervised.maneuver is Maneuver.CHANGE_LANE_LEFT
