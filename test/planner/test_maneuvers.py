"""Ego kinematics of the maneuvers on hand-computed cases."""

import math

import numpy as np
import pytest

from cormcts_ros.planner.maneuvers import (
    ALL_MANEUVERS,
    Maneuver,
    bounded_motion,
    bounded_position_m,
    lateral_profile,
)


def test_the_six_paper_actions():
    assert [m.name for m in ALL_MANEUVERS] == [
        "CHANGE_LANE_LEFT", "CHANGE_LANE_RIGHT", "KEEP_LANE_ACCELERATE", "KEEP_LANE_SAME_SPEED",
        "KEEP_LANE_DECELERATE", "STOP"]
    assert Maneuver.CHANGE_LANE_LEFT.lane_offset == 1 and Maneuver.CHANGE_LANE_RIGHT.lane_offset == -1
    assert not Maneuver.STOP.is_lane_change


def test_accelerate_until_the_bound():
    t = np.array([1.0, 2.0, 3.0, 4.0])
    s, v, a = bounded_motion(0.0, 5.0, 1.0, 7.0, t)
    assert v == pytest.approx([6.0, 7.0, 7.0, 7.0])
    assert s == pytest.approx([5.5, 12.0, 19.0, 26.0])
    assert a == pytest.approx([1.0, 0.0, 0.0, 0.0])  # t = 2 is the instant the bound is reached
    assert bounded_position_m(0.0, 5.0, 1.0, 7.0, 3.0) == pytest.approx(19.0)


def test_brake_to_standstill_and_stay():
    t = np.array([1.0, 2.0, 3.0])
    s, v, _ = bounded_motion(10.0, 3.0, -1.5, 0.0, t)
    assert v == pytest.approx([1.5, 0.0, 0.0])
    assert s == pytest.approx([12.25, 13.0, 13.0])


def test_lateral_cosine_profile():
    t = np.array([0.75, 1.5, 3.0, 4.0])
    d, peak = lateral_profile(0.0, 3.5, 3.0, t)
    assert d[1] == pytest.approx(1.75) and d[2] == pytest.approx(3.5) and d[3] == pytest.approx(3.5)
    assert d[0] == pytest.approx(3.5 * 0.5 * (1.0 - math.cos(math.pi * 0.25)))
    assert peak == pytest.approx(0.5 * math.pi ** 2 * 3.5 / 9.0)
    assert lateral_profile(1.0, 1.0, 3.0, t)[1] == 0.0
