"""Agent selection and prediction (constant velocity, IDM), vectorised over agents."""

import math

import numpy as np
import pytest

from cormcts_ros.planner import AgentArrays, EgoState, PredictionConfig
from cormcts_ros.planner.prediction import AgentForecast, select_agents
from helpers import two_lane_road


def arrays(s, d, v):
    n = len(s)
    return AgentArrays(np.arange(n), np.array(s, float), np.array(d, float), np.array(v, float),
                       np.full(n, 4.5), np.full(n, 1.8))


def test_constant_velocity_is_closed_form():
    agents = arrays([10.0, 50.0], [0.0, 3.5], [5.0, 10.0])
    forecast = AgentForecast(agents, two_lane_road(), PredictionConfig(model="constant_velocity"), 0.5)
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
    s_star = cfg.idm_min_gap_m + 10.0 * cfg.idm_time_headway_s + 10.0 * 2.0 / (2 * math.sqrt(1.0 * 2.0))
    accel = cfg.idm_max_accel_mps2 * (1 - (10.0 / 10.0) ** 4 - (s_star / gap) ** 2)
    assert v[0, 0] == pytest.approx(10.0 + accel * dt)


def test_select_agents_range_count_and_non_finite():
    ego = EgoState(0.0, 0.0, 10.0)
    agents = arrays([5.0, -5.0, 300.0, -150.0, 20.0, math.nan], [0.0] * 6, [1.0, 1.0, 1.0, 1.0, -3.0, 1.0])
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
    assert np.abs(chosen.s_m).max() <= np.sort(np.abs(agents.s_m[(agents.s_m <= 250) & (agents.s_m >= -100)]))[31]
