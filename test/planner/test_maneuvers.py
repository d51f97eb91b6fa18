"""Ego kinematics of the maneuvers on hand-computed cases."""

import math

import pytest

from cormcts_ros.planner.maneuvers import (
    ALL_MANEUVERS,
    COSINE_PROFILE,
    MINIMUM_JERK_PROFILE,
    Maneuver,
    bounded_motion_at,
    lateral_offset_m,
    lateral_peak_mps2,
    lateral_progress,
    phase_at_progress,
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
    d = [lateral_offset_m(0.0, 3.5, 3.0, t, COSINE_PROFILE) for t in (0.75, 1.5, 3.0, 4.0)]
    assert (
        d[1] == pytest.approx(1.75) and d[2] == pytest.approx(3.5) and d[3] == pytest.approx(3.5)
    )
    assert d[0] == pytest.approx(3.5 * 0.5 * (1.0 - math.cos(math.pi * 0.25)))
    assert lateral_peak_mps2(0.0, 3.5, 3.0, COSINE_PROFILE) == pytest.approx(
        0.5 * math.pi**2 * 3.5 / 9.0
    )
    assert lateral_peak_mps2(1.0, 1.0, 3.0, COSINE_PROFILE) == 0.0
    assert lateral_offset_m(1.0, 1.0, 3.0, 1.0, COSINE_PROFILE) == 1.0


def test_lateral_minimum_jerk_profile():
    """10 u^3 - 15 u^4 + 6 u^5: half-way at half time, slower off the mark than the cosine,
    peak lateral acceleration 10 / sqrt(3) W / T^2."""
    assert lateral_progress(0.5, MINIMUM_JERK_PROFILE) == pytest.approx(0.5)
    assert lateral_progress(0.25, MINIMUM_JERK_PROFILE) == pytest.approx(
        10 * 0.25**3 - 15 * 0.25**4 + 6 * 0.25**5
    )
    assert lateral_progress(0.25, MINIMUM_JERK_PROFILE) < lateral_progress(0.25, COSINE_PROFILE)
    assert lateral_progress(1.5, MINIMUM_JERK_PROFILE) == 1.0
    assert lateral_peak_mps2(0.0, 3.5, 2.0, MINIMUM_JERK_PROFILE) == pytest.approx(
        10.0 / math.sqrt(3.0) * 3.5 / 4.0
    )
    # the peak is the profile's: the numerical second derivative does not exceed it
    h = 1e-4
    second = max(
        abs(
            lateral_offset_m(0.0, 3.5, 2.0, t + h, MINIMUM_JERK_PROFILE)
            - 2 * lateral_offset_m(0.0, 3.5, 2.0, t, MINIMUM_JERK_PROFILE)
            + lateral_offset_m(0.0, 3.5, 2.0, t - h, MINIMUM_JERK_PROFILE)
        )
        / h**2
        for t in [k * 0.01 for k in range(1, 200)]
    )
    assert second == pytest.approx(
        lateral_peak_mps2(0.0, 3.5, 2.0, MINIMUM_JERK_PROFILE), rel=1e-3
    )


@pytest.mark.parametrize("profile", [COSINE_PROFILE, MINIMUM_JERK_PROFILE])
@pytest.mark.parametrize("progress", [0.0, 0.1, 0.243, 0.5, 0.757, 1.0])
def test_phase_at_progress_inverts_the_profile(profile: int, progress: float) -> None:
    assert lateral_progress(phase_at_progress(progress, profile), profile) == pytest.approx(
        progress, abs=1e-12
    )
