"""Zipper merging: who lets whom in (the one rule), the own world's drivers following it, and
the search counting on slow followers to let the ego in near a lane end (never the present)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cormcts_ros.planner import (
    Agent,
    EgoState,
    Lane,
    Maneuver,
    Outcome,
    PlannerConfig,
    Road,
    Scene,
    StepModel,
)
from cormcts_ros.planner.config import ConfigError, GapAcceptanceConfig
from cormcts_ros.planner.safety_gate import check_lane_change
from cormcts_ros.planner.step_model import EgoNodeState
from cormcts_ros.planner.zipper import can_open_gap, merge_targets, zipper_leaders
from cormcts_ros.worlds.scenario import VehicleSpec
from cormcts_ros.worlds.sim import Body, Traffic, WorldConfig

LANE_END_M = 100.0
ROAD = Road((Lane(), Lane(end_s_m=LANE_END_M)))  # lane 1 (left) ends, lane 0 goes on
ZIPPER_M = 50.0


def test_a_vehicle_merges_only_near_the_end_of_its_ending_lane() -> None:
    s = np.array([40.0, 60.0, 99.0, 101.0, 60.0])
    lanes = np.array([1, 1, 1, 1, 0])
    assert list(merge_targets(ROAD, s, lanes, ZIPPER_M)) == [-1, 0, 0, -1, -1]
    assert list(merge_targets(ROAD, s, lanes, 0.0)) == [-1] * 5  # off


def test_each_follower_lets_in_the_nearest_merging_vehicle_ahead() -> None:
    # two mergers in lane 1 (60, 70), three vehicles in lane 0 (55, 65, 80)
    s = np.array([60.0, 70.0, 55.0, 65.0, 80.0])
    lanes = np.array([1, 1, 0, 0, 0])
    targets = merge_targets(ROAD, s, lanes, ZIPPER_M)
    leaders = zipper_leaders(s, lanes, targets, np.ones(5, dtype=bool))
    assert list(leaders) == [-1, -1, 0, 1, -1]  # 55 lets in 60, 65 lets in 70; 80 is ahead
    # 65 cannot let anyone in: 55 is then the follower of both and lets in the nearer, 60
    leaders = zipper_leaders(s, lanes, targets, np.array([True, True, True, False, True]))
    assert list(leaders) == [-1, -1, 0, -1, -1]


def test_world_drivers_let_the_ego_in_braking_gently() -> None:
    """A vehicle at 8 m/s, 18.5 m behind an ego standing 20 m before its lane end, slows down
    for it, at no more than the bound; with zipper merging off it drives on. One already
    beside the ego cannot make room that way and drives on, so nobody waits for ever."""
    ego = Body(80.0, 3.5, 0.0, 4.5, 1.8, 1)

    def follower_accel(config: WorldConfig, s_m: float = 57.0) -> float:
        traffic = Traffic(ROAD, (VehicleSpec(1, s_m, 0, 8.0),), config, np.random.default_rng(0))
        traffic.step(0.0, 0.1, ego)
        return float(traffic.accel_mps2[0])

    on = WorldConfig(zipper_distance_m=ZIPPER_M)
    assert -on.zipper_yield_decel_mps2 - 1e-9 <= follower_accel(on) < -1.0
    assert follower_accel(dataclasses.replace(on, zipper_distance_m=0.0)) >= 0.0
    assert follower_accel(on, s_m=78.0) >= 0.0  # alongside


def test_a_follower_waits_for_a_merger_that_does_not_go_only_so_long() -> None:
    """Behind an ego that stands at the lane end and never merges, the follower stops and
    waits, then drives on past it after ``zipper_patience_s``; with endless patience it
    waits for ever (the deadlock the patience prevents)."""
    ego = Body(95.0, 3.5, 0.0, 4.5, 1.8, 1)
    dt_s = 0.1

    def follower_s_after(seconds: float, patience_s: float) -> float:
        config = WorldConfig(zipper_distance_m=ZIPPER_M, zipper_patience_s=patience_s)
        traffic = Traffic(ROAD, (VehicleSpec(1, 80.0, 0, 3.0),), config, np.random.default_rng(0))
        for k in range(round(seconds / dt_s)):
            traffic.step(k * dt_s, dt_s, ego)
        return float(traffic.s_m[0])

    assert follower_s_after(20.0, 1e9) < ego.s_m - 4.5  # still waiting behind it
    assert follower_s_after(20.0, 5.0) > ego.s_m + 4.5  # waited, then drove past


def test_a_follower_yields_only_when_it_can_make_room_braking_gently() -> None:
    assert can_open_gap(18.5, 8.0, 1.0, 2.0)  # 64 / (2 * 17.5) = 1.8 m/s^2
    assert not can_open_gap(10.0, 8.0, 1.0, 2.0)  # 3.6 m/s^2
    assert can_open_gap(2.0, 0.0, 1.0, 2.0)  # standing behind a standing merger
    assert not can_open_gap(0.5, 0.0, 1.0, 2.0)  # closer than the merger needs


def test_world_config_checks_the_zipper_fields() -> None:
    with pytest.raises(ConfigError, match="world.zipper_yield_decel_mps2"):
        WorldConfig(zipper_yield_decel_mps2=0.0)


# --- the search's side: a zipper merge in the forecast's future ---------------------------

ZIPPER_GAP = dataclasses.replace(GapAcceptanceConfig(), in_search=True, zipper_distance_m=ZIPPER_M)
ZIPPER_CONFIG = dataclasses.replace(PlannerConfig(), gap=ZIPPER_GAP)
FUTURE_SAMPLE = 20  # a node 5 s ahead (0.25 s samples)


def queue_step(
    ego_s_m: float, sample: int, config: PlannerConfig = ZIPPER_CONFIG, queue_mps: float = 0.0
) -> tuple[Outcome, bool]:
    """(outcome, feasible) of a lane change right, out of the ending lane 1 into a standing
    queue in lane 0, by an ego standing at ``ego_s_m`` at forecast row ``sample``: the
    follower's bumper is 1 m behind the ego's, the leader's 8 m ahead of its front."""
    length_m = 4.5
    agents = [
        Agent(1, ego_s_m - length_m - 1.0, 0.0, queue_mps, length_m=length_m),
        Agent(2, ego_s_m + length_m + 8.0, 0.0, queue_mps, length_m=length_m),
    ]
    scene = Scene.build(EgoState(ego_s_m, 3.5, 0.0), agents, ROAD)
    model = StepModel(scene, config)
    shift_m = queue_mps * sample * config.maneuver.sample_dt_s
    state = EgoNodeState(ego_s_m + shift_m, 3.5, 1, 0.0, 0.0, sample)
    samples = config.maneuver.samples_per_step
    feasible = Maneuver.CHANGE_LANE_RIGHT in model.feasible_maneuvers(state, samples)
    return model.step(state, Maneuver.CHANGE_LANE_RIGHT, samples).outcome, feasible


def test_the_search_counts_on_a_slow_follower_to_let_it_in_near_the_lane_end() -> None:
    assert queue_step(LANE_END_M - 10.0, FUTURE_SAMPLE) == (Outcome.RUNNING, True)


def test_the_present_is_observed_not_assumed() -> None:
    """At the root the follower has not let the ego in (yet): the 1 m gap is refused, as the
    supervisor's gate refuses it."""
    outcome, feasible = queue_step(LANE_END_M - 10.0, 0)
    assert feasible and outcome is Outcome.COLLISION
    scene = Scene.build(
        EgoState(LANE_END_M - 10.0, 3.5, 0.0),
        [Agent(1, LANE_END_M - 15.5, 0.0, 0.0), Agent(2, LANE_END_M + 2.5, 0.0, 0.0)],
        ROAD,
    )
    assert not check_lane_change(scene, Maneuver.CHANGE_LANE_RIGHT, ZIPPER_CONFIG).safe


def test_no_zipper_merge_far_from_the_end_or_when_off() -> None:
    outcome, feasible = queue_step(LANE_END_M - 2.0 * ZIPPER_M, FUTURE_SAMPLE)
    assert outcome is Outcome.COLLISION and not feasible  # refused, and no lane change standing
    off = dataclasses.replace(
        PlannerConfig(), gap=dataclasses.replace(ZIPPER_GAP, zipper_distance_m=0.0)
    )
    assert queue_step(LANE_END_M - 10.0, FUTURE_SAMPLE, off)[0] is Outcome.COLLISION


def test_fast_traffic_is_not_counted_on_to_let_the_ego_in() -> None:
    fast_mps = ZIPPER_GAP.zipper_max_speed_mps + 2.0
    assert queue_step(LANE_END_M - 10.0, FUTURE_SAMPLE, queue_mps=fast_mps)[0] is (
        Outcome.COLLISION
    )
    slow_mps = ZIPPER_GAP.zipper_max_speed_mps - 2.0
    assert queue_step(LANE_END_M - 10.0, FUTURE_SAMPLE, queue_mps=slow_mps)[0] is not (
        Outcome.COLLISION
    )


def test_in_a_zipper_merge_the_leader_is_checked_for_contact_not_comfort() -> None:
    """A standing leader 1 m ahead of the ego's front: closer than the gap model's 2 m, so the
    present refuses it, but the ego fits behind it, so a future zipper merge does not fail;
    a leader overlapping the ego's front is a collision either way."""

    def with_leader(front_gap_m: float, sample: int) -> Outcome:
        length_m = 4.5
        ego_s_m = LANE_END_M - 10.0
        agents = [Agent(2, ego_s_m + length_m + front_gap_m, 0.0, 0.0, length_m=length_m)]
        model = StepModel(Scene.build(EgoState(ego_s_m, 3.5, 0.0), agents, ROAD), ZIPPER_CONFIG)
        state = EgoNodeState(ego_s_m, 3.5, 1, 0.0, 0.0, sample)
        samples = ZIPPER_CONFIG.maneuver.samples_per_step
        return model.step(state, Maneuver.CHANGE_LANE_RIGHT, samples).outcome

    assert with_leader(1.0, 0) is Outcome.COLLISION
    assert with_leader(1.0, FUTURE_SAMPLE) is not Outcome.COLLISION
    assert with_leader(-1.0, FUTURE_SAMPLE) is Outcome.COLLISION
