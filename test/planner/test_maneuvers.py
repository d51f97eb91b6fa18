"""Ego kinematics of the maneuvers on hand-computed cases."""

import math

import pytest

from cormcts_ros.planner.maneuvers import (
    ALL_MANEUVERS,
    Maneuver,
    bounded_motion_at,
    lateral_offset_m,
    lateral_peak_mps2,
)


def test_the_six_paper_actions():
    assert [m.name for m in ALL_MANEUVERS] == [
        "CHANGE_LANE_LEFT",
        "CHANGE_LANE_RIGHT",
        "KEEP_LANE_ACCELERATE",
        "KEEP_LANE_SAME_SPEED",
        "KEEP_LANE_DECELERATE",
        "STOP",
    ]
    assert (
        Maneuver.CHANGE_LANE_LEFT.lane_offset == 1 and Maneuver.CHANGE_LANE_RIGHT.lane_offset == -1
    )
    assert not Maneuver.STOP.is_lane_change


def test_accelerate_until_the_bound():
    motion = [bounded_motion_at(0.0, 5.0, 1.0, 7.0, t) for t in (1.0, 2.0, 3.0, 4.0)]
    assert [v for _, v, _ in motion] == pytest.approx([6.0, 7.0, 7.0, 7.0])
    assert [s for s, _, _ in motion] == pytest.approx([5.5, 12.0, 19.0, 26.0])
    assert [a for _, _, a in motion] == pytest.approx(
        [1.0, 0.0, 0.0, 0.0]
    )  # t = 2: the bound is reached


def test_brake_to_standstill_and_stay():
    motion = [bounded_motion_at(10.0, 3.0, -1.5, 0.0, t) for t in (1.0, 2.0, 3.0)]
    assert [v for _, v, _ in motion] == pytest.approx([1.5, 0.0, 0.0])
    assert [s for s, _, _ in motion] == pytest.approx([12.25, 13.0, 13.0])


def test_a_speed_at_its_bound_is_held():
    assert bounded_motion_at(0.0, 7.0, 1.0, 7.0, 2.0) == (14.0, 7.0, 0.0)
    assert bounded_motion_at(0.0, 0.0, -1.5, 0.0, 2.0) == (0.0, 0.0, 0.0)


def test_lateral_cosine_profile():
    d = [lateral_offset_m(0.0, 3.5, 3.0, t) for t in (0.75, 1.5, 3.0, 4.0)]
    assert (
        d[1] == pytest.approx(1.75) and d[2] == pytest.approx(3.5) and d[3] == pytest.approx(3.5)
    )
    assert d[0] == pytest.approx(3.5 * 0.5 * (1.0 - math.cos(math.pi * 0.25)))
    assert lateral_peak_mps2(0.0, 3.5, 3.0) == pytest.approx(0.5 * math.pi**2 * 3.5 / 9.0)
    assert lateral_peak_mps2(1.0, 1.0, 3.0) == 0.0 and lateral_offset_m(1.0, 1.0, 3.0, 1.0) == 1.0
