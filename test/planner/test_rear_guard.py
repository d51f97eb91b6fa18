"""The rear guard (gap.rear_guard_s): new followers that may not react to the ego's lane change."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cormcts_ros.planner import (
    Agent,
    EgoState,
    Lane,
    Maneuver,
    PlannerConfig,
    Road,
    Scene,
    StepModel,
    make_planner,
)
from cormcts_ros.planner.config import ConfigError, GapAcceptanceConfig
from cormcts_ros.planner.decision import Decision
from cormcts_ros.planner.prediction import AgentForecast
from cormcts_ros.planner.profiles import vehicle_config
from cormcts_ros.planner.rear_guard import (
    MAX_OBSERVATION_GAP_S,
    RearGuard,
    unaware_until_samples,
)
from cormcts_ros.planner.step_kernel import rear_guard_row

SEARCHING = dataclasses.replace(
    PlannerConfig(), gap=dataclasses.replace(GapAcceptanceConfig(), in_search=True)
)
GUARDED = dataclasses.replace(SEARCHING, gap=dataclasses.replace(SEARCHING.gap, rear_guard_s=3.0))
LIMIT_MPS = 10.0  # the ego drives at the limit: it cannot pull away from a speeding follower
ROAD = Road((Lane(speed_limit_mps=LIMIT_MPS), Lane(speed_limit_mps=LIMIT_MPS)))
LEFT_D_M = ROAD.lane_center_d_m(1)
FOLLOWER_MPS = 14.0  # faster than the limit, with nobody ahead of it in its lane


def change_left_scene(follower_s_m: float) -> Scene:
    """The ego at the limit behind a slow car; a faster car behind in the left lane."""
    return Scene.build(
        EgoState(0.0, 0.0, LIMIT_MPS),
        [Agent(1, 30.0, 0.0, 6.0), Agent(2, follower_s_m, LEFT_D_M, FOLLOWER_MPS)],
        ROAD,
    )


def change_left_safety(scene: Scene, config: PlannerConfig) -> float:
    model = StepModel(scene, config)
    result = model.step(
        model.root_state(), Maneuver.CHANGE_LANE_LEFT, config.maneuver.samples_per_step
    )
    assert not result.outcome.failure
    return result.levels.safety


def test_the_guard_is_validated_and_off_in_the_papers_profile() -> None:
    assert GapAcceptanceConfig().rear_guard_s == 0.0
    with pytest.raises(ConfigError, match="gap.rear_guard_s"):
        GapAcceptanceConfig(rear_guard_s=-1.0)


def test_a_change_in_front_of_a_follower_that_would_not_brake_scores_as_unsafe() -> None:
    """26 m ahead of a car closing at 4 m/s: the gap model accepts it (a reacting follower
    brakes), but a follower that does not react is 1.5 m behind the ego 5 s later."""
    close = change_left_scene(-26.0)
    assert change_left_safety(close, SEARCHING) == pytest.approx(1.0)
    assert change_left_safety(close, GUARDED) < 0.3
    far = change_left_scene(-44.0)  # it does not reach the ego within the guard
    assert change_left_safety(far, GUARDED) == pytest.approx(1.0)


def test_a_follower_in_the_lane_the_ego_leaves_is_not_guarded() -> None:
    scene = Scene.build(
        EgoState(0.0, 0.0, LIMIT_MPS),
        [Agent(1, 30.0, 0.0, 6.0), Agent(2, -26.0, 0.0, FOLLOWER_MPS)],
        ROAD,
    )
    assert change_left_safety(scene, GUARDED) == pytest.approx(
        change_left_safety(scene, SEARCHING)
    )


def test_a_lane_change_is_seen_across_plans_and_guards_the_lane_entered() -> None:
    guard = RearGuard(lane_change_s=3.0, guard_s=3.0)
    assert guard.observe(0.0, 10.0) is None  # first sight: nothing to compare
    assert guard.observe(0.0, 10.1) is None
    assert guard.observe(3.5, 10.2) == pytest.approx(16.2)  # entered the lane at 3.5 m
    assert guard.observe(3.5, 10.2) == pytest.approx(16.2)  # the same plan again
    assert guard.observe(3.5, 16.1) == pytest.approx(16.2)
    assert guard.observe(3.5, 16.3) is None  # over
    assert guard.observe(3.5 + 0.4, 16.4) is None  # the same lane, its centre moved a little


def test_no_guard_without_time_after_a_gap_or_when_the_clock_goes_back() -> None:
    guard = RearGuard(lane_change_s=3.0, guard_s=3.0)
    assert guard.observe(0.0, None) is None
    guard.observe(0.0, 1.0)
    assert guard.observe(3.5, 1.0 + MAX_OBSERVATION_GAP_S + 0.5) is None  # not seen changing
    guard.observe(0.0, 5.0)
    assert guard.observe(3.5, 5.1) is not None
    assert guard.observe(3.5, 2.0) is None  # time went back: the memory is dropped
    assert RearGuard(3.0, 0.0).observe(3.5, 1.0) is None  # off


def test_only_agents_behind_in_the_guarded_lane_are_unaware() -> None:
    until = unaware_until_samples(
        np.array([-20.0, 15.0, -5.0]), np.array([1, 1, 0]), 0.0, 1, 2.1, 0.25
    )
    assert until.tolist() == [9, 0, 0]


def test_an_unaware_follower_follows_its_own_leader_not_the_ego_until_the_guard_ends() -> None:
    """The ego's stand-in in the forecast holds back the car behind it; under the guard that
    car drives on as if the ego were not there, then follows it again."""
    ego = EgoState(0.0, 0.0, 5.0)
    agents = Scene.build(ego, [Agent(1, -30.0, 0.0, 15.0)], ROAD).agents
    config = dataclasses.replace(
        PlannerConfig().prediction, model="idm", idm_desired_speed_factor=1.0
    )
    held = AgentForecast(agents, ROAD, config, 0.25, ego)
    blind = AgentForecast(agents, ROAD, config, 0.25, ego, unaware_until_sample=np.array([8]))
    held.ensure(16)
    blind.ensure(16)
    s_held, v_held = held.window(0, 16)
    s_blind, v_blind = blind.window(0, 16)
    assert v_held[8, 0] < 15.0 - 1.0  # braking for the ego's stand-in from the start
    assert v_blind[8, 0] == pytest.approx(15.0)  # free road for 2 s
    assert v_blind[16, 0] < v_blind[8, 0]  # then it brakes for the stand-in
    assert s_blind[8, 0] > s_held[8, 0]


def mid_change_decision(config: PlannerConfig, follower_ds_m: float) -> Decision:
    """Plan in lane 0, then 0.1 s later 2.6 m into a change to the left, with a car closing
    at 4 m/s ``follower_ds_m`` behind in the left lane (a 15 m/s road: room to speed up)."""
    road = Road((Lane(speed_limit_mps=15.0), Lane(speed_limit_mps=15.0)))
    left = road.lane_center_d_m(1)
    base = vehicle_config()
    planner = make_planner("cor_mcts", dataclasses.replace(base, gap=config.gap))
    before = Scene.build(EgoState(0.0, 0.0, 10.0), [Agent(2, follower_ds_m, left, 14.0)], road)
    planner.plan(before, now_s=0.0)
    during = Scene.build(
        EgoState(20.0, 2.6, 10.0, heading_rad=0.05),
        [Agent(2, 20.0 + follower_ds_m, left, 14.0)],
        road,
    )
    return planner.plan(during, now_s=0.1)


def test_mid_change_a_new_follower_that_may_not_brake_is_the_egos_to_keep_off() -> None:
    guarded = vehicle_config()  # the product: the guard on
    assert guarded.gap.rear_guard_s > 0.0
    vehicle = dataclasses.replace(guarded, gap=dataclasses.replace(guarded.gap, rear_guard_s=0.0))
    # 12 m behind: without the guard the change goes on; with it the ego goes back
    assert not mid_change_decision(vehicle, -12.0).maneuver.is_lane_change
    assert mid_change_decision(guarded, -12.0).maneuver is Maneuver.CHANGE_LANE_RIGHT
    # 17 m behind: the ego speeds up; holding its speed in front of the car is valued low
    decision = mid_change_decision(guarded, -17.0)
    values = {v.maneuver: v.mean_value for v in decision.values}
    assert decision.maneuver is Maneuver.KEEP_LANE_ACCELERATE
    assert values[Maneuver.KEEP_LANE_SAME_SPEED] < 0.5 * values[Maneuver.KEEP_LANE_ACCELERATE]
    unguarded = {v.maneuver: v.mean_value for v in mid_change_decision(vehicle, -17.0).values}
    assert (
        unguarded[Maneuver.KEEP_LANE_SAME_SPEED] > 0.8 * unguarded[Maneuver.KEEP_LANE_ACCELERATE]
    )


def test_in_a_zipper_merge_a_slow_follower_is_counted_on_to_let_the_ego_in() -> None:
    """The guard does not undo zipper merging: a follower no faster than the zipper speed
    lets the ego in (gap.zipper_max_speed_mps), a faster one is guarded."""
    model = StepModel(change_left_scene(-26.0), GUARDED)
    params, follower = model.tables.params[0], model.tables.agents[1]
    guard = GUARDED.gap.rear_guard_s + GUARDED.maneuver.lane_change_duration_s
    expected = round(guard / GUARDED.maneuver.sample_dt_s)
    args = (0, 0.0, LEFT_D_M, True)
    assert rear_guard_row(params, follower, FOLLOWER_MPS, *args, -1.0) == expected
    assert rear_guard_row(params, follower, 8.0, *args, 10.0) == 0  # yields: not guarded
    assert rear_guard_row(params, follower, FOLLOWER_MPS, *args, 10.0) == expected
