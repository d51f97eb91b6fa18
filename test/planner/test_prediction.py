"""Agent selection and prediction (constant velocity, IDM), vectorised over agents."""

import dataclasses
import math

import numpy as np
import pytest

from cormcts_ros.planner import (
    Agent,
    AgentArrays,
    EgoState,
    Lane,
    PlannerConfig,
    PredictionConfig,
    Road,
    Scene,
    make_planner,
)
from cormcts_ros.planner.config import config_from_dict
from cormcts_ros.planner.prediction import (
    AgentForecast,
    CutInTracker,
    cutting_in,
    predict_merges,
    select_agents,
    with_cut_in_copies,
)
from support.scenes import two_lane_road


def arrays(s, d, v):
    n = len(s)
    return AgentArrays(
        np.arange(n),
        np.array(s, float),
        np.array(d, float),
        np.array(v, float),
        np.full(n, 4.5),
        np.full(n, 1.8),
    )


def test_constant_velocity_is_closed_form():
    agents = arrays([10.0, 50.0], [0.0, 3.5], [5.0, 10.0])
    forecast = AgentForecast(
        agents, two_lane_road(), PredictionConfig(model="constant_velocity"), 0.5
    )
    s, v = forecast.window(1, 4)
    assert s[:, 0] == pytest.approx([12.5, 15.0, 17.5, 20.0])
    assert s[:, 1] == pytest.approx([55.0, 60.0, 65.0, 70.0])
    assert np.all(v == [[5.0, 10.0]] * 4)


def test_idm_follower_brakes_behind_a_slow_leader_and_free_agent_keeps_speed():
    # follower at 15 m/s, 20 m behind a 5 m/s leader in lane 0; a free agent in lane 1
    agents = arrays([0.0, 20.0, 0.0], [0.0, 0.0, 3.5], [15.0, 5.0, 12.0])
    cfg = PredictionConfig(model="idm")
    forecast = AgentForecast(agents, two_lane_road(), cfg, 0.25)
    s, v = forecast.window(1, 20)
    assert v[-1, 0] < 8.0  # has braked hard toward the leader's speed
    assert np.all(np.diff(s[:, 0]) >= 0.0)  # never reverses
    assert v[:, 1] == pytest.approx(np.full(20, 5.0))  # the leader is free at its desired speed
    assert v[:, 2] == pytest.approx(np.full(20, 12.0))
    gap = s[:, 1] - s[:, 0] - 4.5
    assert gap.min() > 0.0  # no collision in the prediction


def test_idm_first_step_matches_the_formula():
    agents = arrays([0.0, 30.0], [0.0, 0.0], [10.0, 8.0])
    cfg = PredictionConfig(model="idm")
    dt = 0.1
    forecast = AgentForecast(agents, two_lane_road(), cfg, dt)
    _, v = forecast.window(1, 1)
    gap = 30.0 - 4.5
    s_star = (
        cfg.idm_min_gap_m + 10.0 * cfg.idm_time_headway_s + 10.0 * 2.0 / (2 * math.sqrt(1.0 * 2.0))
    )
    accel = cfg.idm_max_accel_mps2 * (1 - (10.0 / 10.0) ** 4 - (s_star / gap) ** 2)
    assert v[0, 0] == pytest.approx(10.0 + accel * dt)


def test_select_agents_range_count_and_non_finite():
    ego = EgoState(0.0, 0.0, 10.0)
    agents = arrays(
        [5.0, -5.0, 300.0, -150.0, 20.0, math.nan], [0.0] * 6, [1.0, 1.0, 1.0, 1.0, -3.0, 1.0]
    )
    cfg = PredictionConfig(max_agents=2, range_ahead_m=250.0, range_behind_m=100.0)
    chosen = select_agents(agents, ego, cfg)
    assert sorted(chosen.ids.tolist()) == [0, 1]  # the two nearest finite agents within range
    assert np.all(chosen.speed_mps >= 0.0)
    everyone = select_agents(agents, ego, PredictionConfig(max_agents=10))
    assert sorted(everyone.ids.tolist()) == [0, 1, 4]
    assert everyone.speed_mps[everyone.ids == 4][0] == 0.0  # reversing clamped to standing


def test_select_agents_is_linear_time_and_bounded():
    ego = EgoState(0.0, 0.0, 10.0)
    n = 1000
    rng = np.random.default_rng(0)
    agents = arrays(rng.uniform(-200, 400, n), rng.choice([0.0, 3.5], n), rng.uniform(0, 15, n))
    chosen = select_agents(agents, ego, PredictionConfig(max_agents=32))
    assert len(chosen) == 32
    assert (
        np.abs(chosen.s_m).max()
        <= np.sort(np.abs(agents.s_m[(agents.s_m <= 250) & (agents.s_m >= -100)]))[31]
    )


CUT_IN = PredictionConfig(cut_in_lateral_speed_mps=0.4)


def lateral_agents(d_m, lateral_mps, heading_rad=None, speed_mps=10.0) -> AgentArrays:
    n = len(d_m)
    return AgentArrays(
        np.arange(1, n + 1),
        30.0 + 10.0 * np.arange(n),
        np.array(d_m, dtype=float),
        np.full(n, speed_mps),
        np.full(n, 4.5),
        np.full(n, 1.8),
        np.zeros(n) if heading_rad is None else np.array(heading_rad, dtype=float),
        np.array(lateral_mps, dtype=float),
    )


def test_cut_ins_are_read_from_lateral_motion_not_from_lane_position() -> None:
    """Lane 1 agents: moving toward lane 0 (the ego's) at 0.8 m/s; moving away; 1 m off
    centre toward the ego but not moving sideways (lane-position noise); moving toward it by
    heading only (no lateral speed measured); creeping at 0.2 m/s. Only the first and the
    fourth cut in."""
    road = two_lane_road()
    agents = lateral_agents(
        [3.5, 3.5, 2.5, 3.5, 3.5], [-0.8, 0.8, 0.0, 0.0, -0.2], [0, 0, 0, -0.06, 0]
    )
    assert list(cutting_in(agents, road, 0, CUT_IN)) == [True, False, False, True, False]
    assert not cutting_in(agents, road, 0, PredictionConfig()).any()  # off: the paper's reading
    out = with_cut_in_copies(agents, road, 0, cutting_in(agents, road, 0, CUT_IN))
    assert len(out) == 7 and list(out.ids[5:]) == [1, 4] and (out.d_m[5:] == 0.0).all()
    assert (out.s_m[5:] == agents.s_m[[0, 3]]).all() and (out.d_m[:5] == agents.d_m).all()
    # far from the ego's lane and slow sideways: not due within the horizon
    slow_far = lateral_agents([3.5 + 0.6], [-0.45])
    assert not cutting_in(slow_far, road, 0, dataclasses.replace(CUT_IN, cut_in_horizon_s=1.0))[0]
    # the ego in lane 1: a lane 0 agent moving left cuts in
    assert cutting_in(lateral_agents([0.0], [0.8]), road, 1, CUT_IN)[0]


def test_no_cut_in_where_the_ego_lane_has_ended() -> None:
    road = two_lane_road(left_end_m=45.0)
    agents = lateral_agents([0.0, 0.0, 0.0], [0.8, 0.8, 0.8])  # at s = 30, 40, 50 m
    assert list(cutting_in(agents, road, 1, CUT_IN)) == [True, True, False]


def test_a_cut_in_counts_once_it_persists() -> None:
    tracker = CutInTracker(persistence_s=0.3)
    ids, seen = np.array([7, 8]), np.array([True, False])
    assert not tracker.confirm(ids, seen, 10.0).any()  # first sighting
    assert not tracker.confirm(ids, seen, 10.2).any()
    assert list(tracker.confirm(ids, seen, 10.3)) == [True, False]  # seen for 0.3 s
    assert not tracker.confirm(ids, np.array([False, False]), 10.4).any()  # a break
    assert not tracker.confirm(ids, seen, 10.5).any()  # starts again
    assert list(tracker.confirm(ids, seen, 10.8)) == [True, False]
    assert list(CutInTracker(0.3).confirm(ids, seen, None)) == [True, False]  # no clock


def test_planner_brakes_for_a_vehicle_cutting_in_ahead():
    """The ego at 12 m/s in lane 0; a vehicle standing 30 m ahead half-way out of lane 1
    toward lane 0 (d = 2.3 m, its body still outside the ego's corridor), moving in at 0.6 m/s.
    Without the cut-in copies the planner keeps its speed; with them it brakes; the same
    vehicle not moving sideways (lane-position noise) does not make it brake."""
    road = two_lane_road()
    ego = EgoState(0.0, 0.0, 12.0)
    moving_in = Agent(9, 30.0, 2.3, 0.0, lateral_speed_mps=-0.6)
    scene = Scene.build(ego, [moving_in], road, None)
    braking = {"KEEP_LANE_DECELERATE", "STOP"}
    aware_config = config_from_dict(
        PlannerConfig,
        {"prediction": {"cut_in_lateral_speed_mps": 0.4, "cut_in_persistence_s": 0.0}},
    )
    assert make_planner("cor_mcts", PlannerConfig()).plan(scene).maneuver.name not in braking
    assert make_planner("cor_mcts", aware_config).plan(scene).maneuver.name in braking
    still = Scene.build(ego, [Agent(9, 30.0, 2.3, 0.0)], road, None)
    assert make_planner("cor_mcts", aware_config).plan(still).maneuver.name not in braking


def merge_road() -> Road:
    """An acceleration lane (lane 0) that ends at 100 m beside a continuing lane 1."""
    return Road((Lane(speed_limit_mps=30.0, end_s_m=100.0), Lane(speed_limit_mps=30.0)))


MERGING = dataclasses.replace(
    PlannerConfig(), prediction=PredictionConfig(merge_from_ending_lanes=True)
)


def merges_of(scene: Scene) -> object:
    config = MERGING
    return predict_merges(
        scene.agents,
        scene.road,
        scene.ego,
        config.vehicle.length_m,
        config.vehicle.width_m,
        config.profit.lateral_margin_m,
        config.gap,
        config.maneuver.sample_dt_s,
        60,
    )


def test_a_vehicle_on_an_ending_lane_is_predicted_to_merge_into_the_gap_it_would_take() -> None:
    road = merge_road()
    ego = EgoState(0.0, road.lane_center_d_m(1), 25.0)
    # beside the ego's front: no gap now; it merges at the lane end at the latest
    blocked = merges_of(Scene.build(ego, [Agent(1, 10.0, 0.0, 25.0)], road))
    assert list(blocked.index) == [0] and blocked.target_d_m[0] == road.lane_center_d_m(1)
    end_sample = math.ceil((100.0 - 5.0 - 2.25 - 10.0) / 25.0 / 0.25)
    assert end_sample <= blocked.from_sample[0] <= end_sample + 1
    # far ahead of the ego with a free lane beside it: it merges at once
    free = merges_of(Scene.build(ego, [Agent(1, 80.0, 0.0, 25.0)], road))
    assert list(free.index) == [0] and free.from_sample[0] == 0
    # a vehicle in the continuing lane, and one past the end, do not merge
    none = merges_of(
        Scene.build(ego, [Agent(1, 50.0, 3.5, 25.0), Agent(2, 120.0, 0.0, 9.0)], road)
    )
    assert none.index.size == 0


def test_the_planner_makes_room_for_a_predicted_merge() -> None:
    """Without the prediction the merger keeps its ending lane and the ego drives on beside
    it; with it the ego yields (the merger comes in 5.5 m ahead at the lane end)."""
    road = merge_road()
    scene = Scene.build(
        EgoState(0.0, road.lane_center_d_m(1), 25.0), [Agent(1, 10.0, 0.0, 25.0)], road
    )
    plain = make_planner("cor_mcts", PlannerConfig()).plan(scene).maneuver.name
    aware = make_planner("cor_mcts", MERGING).plan(scene).maneuver.name
    braking = {"KEEP_LANE_DECELERATE", "STOP"}
    assert plain not in braking and aware in braking, (plain, aware)
