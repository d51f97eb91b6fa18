"""The supervised planner: the one decision pipeline (supervisor behind the Planner protocol)."""

from __future__ import annotations

import pytest

from cormcts_ros.planner import (
    Agent,
    CorMpPlanner,
    Maneuver,
    PlannerConfig,
    SupervisedPlanner,
    SupervisorConfig,
    VehicleConfig,
    make_decision_pipeline,
    make_planner,
    supervision_of,
)
from cormcts_ros.planner.supervised import SupervisorError, is_supervised, keep_supervision
from cormcts_ros.tools.evaluate.planners import make_eval_planner
from support.scenes import nominal_scene, scene, two_lane_road
from support.scripted_planner import ScriptedPlanner


def alongside_left() -> list[Agent]:
    """A faster vehicle 6 m behind in the left lane: no gap for a lane change."""
    return [Agent(3, -6.0, two_lane_road().lane_center_d_m(1), 12.0)]


def test_an_unsafe_lane_change_is_replaced_and_the_planner_is_told() -> None:
    inner = ScriptedPlanner(Maneuver.CHANGE_LANE_LEFT)
    pipeline = SupervisedPlanner(inner, SupervisorConfig(), PlannerConfig())
    decision = pipeline.plan(scene(alongside_left(), ego_speed_mps=8.0), 0.05, now_s=0.0)
    record = supervision_of(decision)
    assert record is not None and record.rule == "gate" and record.gate is not None
    assert not record.gate.safe
    assert decision.maneuver is record.maneuver and not decision.maneuver.is_lane_change
    assert record.decision.maneuver is Maneuver.CHANGE_LANE_LEFT  # the planner's own choice
    assert inner.executed == [decision.maneuver]  # told what is executed, not its choice
    assert pipeline.last_supervision is record and pipeline.name == "scripted"
    # everything else of the planner's decision is kept for the reports
    assert decision.values == record.decision.values and decision.reason == "scripted"
    assert decision.extra["tree_reuse"] == "rebuilt"


def test_a_safe_lane_change_passes_and_reset_forgets_both() -> None:
    inner = ScriptedPlanner(Maneuver.CHANGE_LANE_LEFT)
    pipeline = SupervisedPlanner(inner, SupervisorConfig(), PlannerConfig())
    decision = pipeline.plan(scene(ego_speed_mps=8.0), now_s=0.0)
    assert decision.maneuver is Maneuver.CHANGE_LANE_LEFT
    assert supervision_of(decision).rule == "planner"
    assert inner.executed == [Maneuver.CHANGE_LANE_LEFT]
    assert pipeline.supervisor.lane_change_active
    pipeline.reset()
    assert not pipeline.supervisor.lane_change_active and pipeline.last_supervision is None
    assert inner.dropped == ["decision pipeline reset"]  # the planner's kept tree too


def test_the_supervised_planner_needs_the_scene_time() -> None:
    pipeline = SupervisedPlanner(ScriptedPlanner(Maneuver.KEEP_LANE_SAME_SPEED))
    with pytest.raises(ValueError, match="now_s"):
        pipeline.plan(scene())


def test_a_raising_supervisor_is_reported_as_such(monkeypatch: pytest.MonkeyPatch) -> None:
    inner = ScriptedPlanner(Maneuver.KEEP_LANE_SAME_SPEED)
    pipeline = SupervisedPlanner(inner)

    def broken(*args):
        raise ZeroDivisionError("bug")

    monkeypatch.setattr(pipeline.supervisor, "step", broken)
    with pytest.raises(SupervisorError, match="supervisor raised ZeroDivisionError: bug"):
        pipeline.plan(scene(), now_s=0.0)
    assert inner.executed == []  # nothing executable came out


def test_the_factory_builds_supervised_and_plain_pipelines() -> None:
    config = PlannerConfig(vehicle=VehicleConfig(length_m=5.0))
    plain = make_planner("cor_mp", config)
    assert isinstance(plain, CorMpPlanner) and not is_supervised(plain)
    rules = SupervisorConfig(hysteresis=0.1)
    supervised = make_planner("cor_mp", config, supervisor=rules)
    assert isinstance(supervised, SupervisedPlanner) and isinstance(supervised.inner, CorMpPlanner)
    assert supervised.name == "cor_mp"
    assert supervised.supervisor.config == rules and supervised.supervisor.planner_config == config
    assert make_decision_pipeline(plain, None, config) is plain
    # the evaluation's planners come through the same factory (scripted policies never)
    assert is_supervised(make_eval_planner("idm_mobil", config, rules))
    assert is_supervised(make_eval_planner("cor_mcts", config, rules))
    assert not is_supervised(make_eval_planner("cor_mcts", config))
    assert not is_supervised(make_eval_planner("scripted_keep_lane", config, rules))
    assert make_eval_planner("sumo_driver", config, rules) is None


def test_the_supervised_planner_passes_the_planners_decision_through() -> None:
    sc = nominal_scene("open_road")
    own = make_planner("cor_mp").plan(sc)
    executed = make_planner("cor_mp", supervisor=SupervisorConfig()).plan(sc, now_s=0.0)
    record = supervision_of(executed)
    assert record.decision.maneuver is own.maneuver and record.decision.values == own.values
    assert executed.maneuver is record.maneuver
    assert supervision_of(own) is None


def test_a_rebuilt_pipeline_keeps_the_supervisor_only_under_the_same_rules() -> None:
    old = make_planner("cor_mp", supervisor=SupervisorConfig())
    same = make_planner("cor_mp", supervisor=SupervisorConfig())
    keep_supervision(same, old)
    assert same.supervisor is old.supervisor
    other = make_planner("cor_mp", supervisor=SupervisorConfig(lane_change_hold_s=1.0))
    keep_supervision(other, old)
    assert other.supervisor is not old.supervisor
    longer = make_planner(
        "cor_mp", PlannerConfig(vehicle=VehicleConfig(length_m=6.0)), supervisor=SupervisorConfig()
    )
    keep_supervision(longer, old)
    assert longer.supervisor is not old.supervisor
    keep_supervision(make_planner("cor_mp"), old)  # an unsupervised pipeline has none to keep
