"""Metric definitions and the rule-based IDM + MOBIL reference driver."""

from __future__ import annotations

from cormcts_ros.planner import Decision, Maneuver
from cormcts_ros.tools.evaluate import results
from cormcts_ros.tools.evaluate.planners import make_eval_planner
from cormcts_ros.worlds.scenario import VehicleSpec, load_scenario
from cormcts_ros.worlds.sim import (
    EpisodeOutcome,
    IdmMobilPlanner,
    World,
    aggregate,
    count_reversals,
    decision_changes,
    episode_record,
    run_episode,
)
from support.results import RESULT_ROW_KEYS
from support.sim_worlds import instance, road

A, B, C = 2, 3, 4


def test_decision_changes_and_reversals() -> None:
    assert decision_changes([A, A, B, B, A]) == 2
    times = [0.0, 0.2, 0.4, 0.6, 0.8]
    assert count_reversals(times, [A, A, B, B, A]) == 1  # B held 0.4 s
    assert count_reversals(times, [A, B, C, B, A]) == 1  # B -> C -> B
    slow = [0.0, 1.0, 4.0]
    assert count_reversals(slow, [A, B, A]) == 0  # B held 3 s: a decision, not a flicker
    assert count_reversals(times, [A, A, A, A, A]) == 0


def test_episode_record_and_row_keys() -> None:
    run = run_episode(load_scenario("exit").nominal(), make_eval_planner("idm_mobil"))
    record = episode_record(run, 0.1, nominal=True)
    assert record["outcome"] == "exit_taken" and record["success"]
    assert record["plans"] == len(record["plan_times_ms"]) > 0
    record["world"] = "sim"
    crashed = dict(record, outcome="collision", success=False, aeb_interventions=1)
    own = aggregate([record, crashed])
    assert (
        own["aeb_interventions"] == record["aeb_interventions"] + 1
        and own["reversals"] == 2 * record["reversals"]
    )
    (row,) = results.aggregate([record, crashed])
    assert row["episodes"] == 2 and row["success_rate"] == 0.5 and row["collisions"] == 1
    for key in RESULT_ROW_KEYS:
        assert key in row


def test_reference_driver_returns_a_valid_decision() -> None:
    world = World(load_scenario("lane_end").nominal())
    decision = IdmMobilPlanner().plan(world.scene(), 0.1)
    assert isinstance(decision, Decision) and decision.planner == "idm_mobil"
    assert len(decision.values) == 6 and decision.value_of(decision.maneuver).feasible
    assert not decision.value_of(Maneuver.CHANGE_LANE_RIGHT).feasible  # no lane right of lane 0


def test_reference_driver_overtakes_on_open_road_and_keeps_the_lane_before_lane_end_and_exit() -> (
    None
):
    open_road = run_episode(load_scenario("open_road").nominal(), make_eval_planner("idm_mobil"))
    assert open_road.outcome is EpisodeOutcome.GOAL_REACHED and open_road.lane_changes >= 1
    for name, outcome in (
        ("lane_end", EpisodeOutcome.GOAL_REACHED),
        ("exit", EpisodeOutcome.EXIT_TAKEN),
    ):
        run = run_episode(load_scenario(name).nominal(), make_eval_planner("idm_mobil"))
        assert run.outcome is outcome and run.lane_changes == 0


def test_reference_driver_merges_out_of_an_ending_lane() -> None:
    inst = instance(
        road(ends={1: 150.0}),
        [VehicleSpec(1, 60.0, 0, 12.0)],
        ego_lane=1,
        ego_speed_mps=12.0,
        goal_s_m=250.0,
    )
    run = run_episode(inst, make_eval_planner("idm_mobil"))
    assert run.outcome is EpisodeOutcome.GOAL_REACHED and run.lane_changes == 1
