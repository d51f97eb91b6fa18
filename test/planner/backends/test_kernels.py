"""The numpy interaction kernel on hand-computed cases (the contract in kernels.py).

The compiled path (the fused step kernel) is checked against the numpy path in
test/planner/backends/test_step_kernel.py.
"""

import math

import numpy as np
import pytest

from cormcts_ros.planner.backends import kernels

MIN_GAP_M, HEADWAY_S, TTC_REF_S, REAR_HEADWAY_S, CUT_IN_DECEL_MPS2, LOOKAHEAD_M = 2.0, 1.0, 4.0, 0.5, 2.0, 150.0


def one_sample(agent_s_m: float, agent_v_mps: float, agent_d_m: float = 0.0, ego_d_end_m: float = 0.0,
               follower: bool = False, lane_change: bool = False, ego_v_mps: float = 10.0):
    """Ego at s = 0 with speed ``ego_v_mps`` for one sample, one agent (half lengths sum 4.5 m)."""
    arr = np.array
    return kernels.interaction_numpy(
        arr([0.0]), arr([ego_d_end_m]), arr([ego_v_mps]), arr([[agent_s_m]]), arr([[agent_v_mps]]), arr([agent_d_m]),
        arr([4.5]), arr([1.8]), arr([2.1]), arr([follower]), arr([agent_s_m]), arr([agent_v_mps]),
        0.0, 0.0, ego_v_mps, lane_change, MIN_GAP_M, HEADWAY_S, TTC_REF_S, REAR_HEADWAY_S, CUT_IN_DECEL_MPS2,
        LOOKAHEAD_M)


def test_overlap_with_a_vehicle_ahead_is_a_collision() -> None:
    assert one_sample(3.0, 5.0) == (0.0, math.inf, True)


def test_leader_ratio_is_the_smaller_of_headway_and_ttc() -> None:
    ratio, leader_speed, collided = one_sample(30.0, 5.0)
    gap = 30.0 - 4.5
    headway_ratio = gap / (MIN_GAP_M + 10.0 * HEADWAY_S)  # 2.125
    ttc_ratio = gap / ((10.0 - 5.0) * TTC_REF_S)  # 1.275
    assert not collided and leader_speed == 5.0
    assert ratio == pytest.approx(min(headway_ratio, ttc_ratio))


def test_vehicles_outside_the_corridor_do_not_count() -> None:
    assert one_sample(30.0, 5.0, agent_d_m=3.5) == (math.inf, math.inf, False)


def test_a_cut_in_is_judged_by_the_braking_it_asks_of_the_new_follower() -> None:
    # follower 20 m behind in the target lane at 14 m/s, ego at 10 m/s moving into its lane
    ratio, _, collided = one_sample(-20.0, 14.0, agent_d_m=3.5, ego_d_end_m=3.5, follower=True, lane_change=True)
    gap = 20.0 - 4.5
    headway_ratio = gap / (MIN_GAP_M + 14.0 * REAR_HEADWAY_S)
    needed_mps2 = (14.0 - 10.0) ** 2 / (2.0 * (gap - MIN_GAP_M))
    assert not collided
    assert ratio == pytest.approx(min(headway_ratio, CUT_IN_DECEL_MPS2 / needed_mps2))


def test_backend_is_reported() -> None:
    assert kernels.BACKEND in ("numba", "numpy")
