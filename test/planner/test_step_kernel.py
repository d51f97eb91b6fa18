"""The step kernel's interaction with the agents on hand-computed cases."""

import math

import numpy as np
import pytest

from cormcts_ros.planner import Lane, Mission, PlannerConfig, Road
from cormcts_ros.planner.gap_acceptance import NO_YIELDING
from cormcts_ros.planner.step_kernel import interaction
from cormcts_ros.planner.step_tables import StepTables, agent_table, params_record

CONFIG = PlannerConfig()
PC = CONFIG.profit
HALF_LENGTHS_M, HALF_WIDTHS_M = 4.5, 1.8  # sums of the ego's and the agent's half sizes


def one_sample(
    agent_s_m: float,
    agent_v_mps: float,
    agent_d_m: float = 0.0,
    ego_d_end_m: float = 0.0,
    lane_change: bool = False,
    ego_v_mps: float = 10.0,
):
    """Ego at s = 0 with speed ``ego_v_mps`` for one sample, one agent (not moving in that
    sample)."""
    road = Road((Lane(), Lane()))
    params = params_record(CONFIG, road, Mission(), 0, 0)
    agents = agent_table(
        np.array([agent_d_m]),
        np.array([HALF_LENGTHS_M]),
        np.array([HALF_WIDTHS_M]),
        np.array([HALF_WIDTHS_M + PC.lateral_margin_m]),
    )
    tables = StepTables(params, None, None, None, None, agents, None)
    fs = np.array([[agent_s_m], [agent_s_m]])
    fv = np.array([[agent_v_mps], [agent_v_mps]])
    return interaction(
        tables,
        fs,
        fv,
        0,
        1,
        np.array([0.0]),
        np.array([ego_v_mps]),
        np.array([ego_d_end_m]),
        0.0,
        0.0,
        ego_v_mps,
        lane_change,
        NO_YIELDING,
    )


def test_overlap_with_a_vehicle_ahead_is_a_collision() -> None:
    assert one_sample(3.0, 5.0) == (0.0, math.inf, True)


def test_leader_ratio_is_the_smaller_of_headway_and_ttc() -> None:
    ratio, leader_speed, collided = one_sample(30.0, 5.0)
    gap = 30.0 - HALF_LENGTHS_M
    headway_ratio = gap / (PC.safety_min_gap_m + 10.0 * PC.safety_time_headway_s)
    ttc_ratio = gap / ((10.0 - 5.0) * PC.safety_ttc_ref_s)
    assert not collided and leader_speed == 5.0
    assert ratio == pytest.approx(min(headway_ratio, ttc_ratio))


def test_vehicles_outside_the_corridor_do_not_count() -> None:
    assert one_sample(30.0, 5.0, agent_d_m=3.5) == (math.inf, math.inf, False)


def test_a_follower_overlapping_in_the_own_lane_is_not_the_egos_collision() -> None:
    assert one_sample(-2.0, 12.0) == (math.inf, math.inf, False)


def test_a_cut_in_is_judged_by_the_braking_it_asks_of_the_new_follower() -> None:
    # follower 20 m behind in the target lane at 14 m/s, ego at 10 m/s moving into its lane
    ratio, _, collided = one_sample(-20.0, 14.0, agent_d_m=3.5, ego_d_end_m=3.5, lane_change=True)
    gap = 20.0 - HALF_LENGTHS_M
    headway_ratio = gap / (PC.safety_min_gap_m + 14.0 * PC.rear_time_headway_s)
    needed_mps2 = (14.0 - 10.0) ** 2 / (2.0 * (gap - PC.safety_min_gap_m))
    assert not collided
    assert ratio == pytest.approx(min(headway_ratio, PC.cut_in_safe_decel_mps2 / needed_mps2))
