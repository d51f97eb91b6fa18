"""Agent selection and prediction (constant velocity, IDM), vectorised over agents."""

import math

import numpy as np
import pytest

from cormcts_ros.planner import (
    Agent,
    AgentArrays,
    EgoState,
    PlannerConfig,
    PredictionConfig,
    Scene,
    make_planner,
)
from cormcts_ros.planner.config import config_from_dict
from cormcts_ros.planner.prediction import AgentForecast, select_agents, with_cut_in_copies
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


def test_cut_in_copies_put_a_vehicle_moving_into_the_ego_lane_into_it():
    """Lane 1 agents: one 0.6 m off centre toward lane 0 (cutting in), one 0.6 m off
    centre away from it, one centred; a lane 0 agent off centre. Only the first is copied
    into lane 0 (the ego's), with its id, s and speed; the originals stay."""
    road = two_lane_road()
    agents = AgentArrays(
        np.array([1, 2, 3, 4]),
        np.array([30.0, 40.0, 50.0, 60.0]),
        np.array([3.5 - 0.6, 3.5 + 0.6, 3.5, 0.6]),
        np.array([1.0, 2.0, 3.0, 4.0]),
        np.full(4, 4.5),
        np.full(4, 1.8),
    )
    out = with_cut_in_copies(agents, road, ego_lane=0, offset_m=0.5)
    assert len(out) == 5
    assert (out.ids[:4] == agents.ids).all() and (out.d_m[:4] == agents.d_m).all()
    assert out.ids[4] == 1 and out.s_m[4] == 30.0 and out.speed_mps[4] == 1.0 and out.d_m[4] == 0.0
    assert with_cut_in_copies(agents, road, ego_lane=0, offset_m=0.0) is agents  # off
    assert len(with_cut_in_copies(agents, road, ego_lane=0, offset_m=0.7)) == 4  # below the offset
    # the ego in lane 1: the lane 0 agent 0.6 m toward lane 1 is the one cutting in
    into_left = with_cut_in_copies(agents, road, ego_lane=1, offset_m=0.5)
    assert len(into_left) == 5 and into_left.ids[4] == 4 and into_left.d_m[4] == 3.5


def test_no_cut_in_copy_where_the_ego_lane_has_ended():
    road = two_lane_road(left_end_m=45.0)
    agents = AgentArrays(
        np.array([1, 2]),
        np.array([30.0, 60.0]),
        np.array([0.6, 0.6]),
        np.array([5.0, 5.0]),
        np.full(2, 4.5),
        np.full(2, 1.8),
    )
    out = with_cut_in_copies(agents, road, ego_lane=1, offset_m=0.5)
    assert list(out.ids) == [1, 2, 1]  # the agent at s = 60 m is past the end of lane 1


def test_planner_brakes_for_a_vehicle_cutting_in_ahead():
    """The ego at 12 m/s in lane 0; a vehicle standing 30 m ahead half-way out of lane 1
    toward lane 0 (d = 2.3 m, its body still outside the ego's corridor). Without the
    cut-in copies the planner keeps its speed; with them it brakes."""
    road = two_lane_road()
    ego = EgoState(0.0, 0.0, 12.0)
    scene = Scene.build(ego, [Agent(9, 30.0, 2.3, 0.0)], road, None)
    braking = {"KEEP_LANE_DECELERATE", "STOP"}
    aware_config = config_from_dict(PlannerConfig, {"prediction": {"cut_in_offset_m": 0.5}})
    assert make_planner("cor_mcts", PlannerConfig()).plan(scene).maneuver.name not in braking
    assert make_planner("cor_mcts", aware_config).plan(scene).maneuver.name in braking
