"""The ego's low-level controller: bounds, speed targets, lane-change profile, AEB."""

from __future__ import annotations

import math

import numpy as np

from cormcts_ros.planner import ALL_MANEUVERS, Maneuver
from cormcts_ros.worlds.sim import ControllerConfig, EgoController, PathObstacle
from support.sim_worlds import LIMIT_MPS, road

DT = 0.1


def make(speed_mps: float = 8.0, **overrides) -> EgoController:
    return EgoController(road(lanes=3), ControllerConfig(**overrides), 0.0, 3.5, speed_mps)


def drive(ego: EgoController, maneuver: Maneuver, seconds: float, obstacle=None) -> list[float]:
    ego.command(maneuver)
    accels = []
    for _ in range(int(round(seconds / DT))):
        ego.step(DT, obstacle(ego) if callable(obstacle) else obstacle)
        accels.append(ego.accel_mps2)
    return accels


def test_acceleration_and_jerk_stay_bounded_under_random_maneuver_switches() -> None:
    config = ControllerConfig()
    ego = EgoController(road(lanes=3), config, 0.0, 3.5, 8.0)
    rng = np.random.default_rng(7)
    accels, speeds = [ego.accel_mps2], [ego.speed_mps]
    for _ in range(300):  # 60 s at 5 Hz
        ego.command(ALL_MANEUVERS[int(rng.integers(len(ALL_MANEUVERS)))])
        for _ in range(2):
            ego.step(DT, None)
            accels.append(ego.accel_mps2)
            speeds.append(ego.speed_mps)
    a = np.array(accels)
    assert np.max(np.abs(a)) <= config.max_accel_mps2 + 1e-9
    assert np.max(np.abs(np.diff(a))) / DT <= config.max_jerk_mps3 + 1e-6
    assert min(speeds) >= 0.0
    assert np.max(np.abs(a)) > 1.0  # the test did exercise the controller


def test_speed_targets_per_maneuver() -> None:
    ego = make(8.0)
    drive(ego, Maneuver.KEEP_LANE_ACCELERATE, 20.0)
    assert (
        abs(ego.speed_mps - LIMIT_MPS) < 0.05 and ego.speed_mps <= LIMIT_MPS + 0.05
    )  # no overshoot
    ego = make(8.0)
    drive(ego, Maneuver.KEEP_LANE_SAME_SPEED, 10.0)
    assert abs(ego.speed_mps - 8.0) < 1e-9
    ego = make(8.0)
    accels = drive(ego, Maneuver.KEEP_LANE_DECELERATE, 3.0)
    assert abs(min(accels) + ControllerConfig().decel_mps2) < 1e-9
    ego = make(8.0)
    drive(ego, Maneuver.STOP, 8.0)
    assert ego.speed_mps == 0.0 and abs(ego.accel_mps2) < 1e-9
    s_stopped = ego.s_m
    drive(ego, Maneuver.STOP, 2.0)
    assert ego.s_m == s_stopped  # stays stopped


def test_lane_change_follows_a_cosine_profile_over_its_duration() -> None:
    ego = make(8.0)
    assert ego.command(Maneuver.CHANGE_LANE_LEFT)
    assert not ego.command(Maneuver.CHANGE_LANE_LEFT)  # one decision starts at most one change
    d = [ego.d_m]
    for _ in range(40):
        ego.step(DT, None)
        d.append(ego.d_m)
    steps = int(round(ControllerConfig().lane_change_duration_s / DT))
    assert abs(d[steps] - 7.0) < 1e-9 and d[-1] == 7.0 and ego.lane == 2
    assert abs(d[steps // 2] - 5.25) < 1e-6  # half way at half time
    assert all(b >= a for a, b in zip(d, d[1:]))
    assert ego.lane_changes_started == 1 and not ego.changing_lane


def test_lane_change_follows_the_configured_minimum_jerk_profile() -> None:
    """The executor's profile is the planner's (maneuvers.lateral_progress): 1 s, minimum jerk."""
    ego = make(8.0, lane_change_duration_s=1.0, lane_change_profile="minimum_jerk")
    assert ego.command(Maneuver.CHANGE_LANE_LEFT)
    d = [ego.d_m]
    for _ in range(12):
        ego.step(DT, None)
        d.append(ego.d_m)
    steps = int(round(1.0 / DT))
    assert abs(d[steps] - 7.0) < 1e-9 and ego.lane == 2 and not ego.changing_lane
    u = 0.2  # after two 0.1 s steps of a 1 s change
    assert abs(d[2] - (3.5 + 3.5 * (10 * u**3 - 15 * u**4 + 6 * u**5))) < 1e-9
    assert d[2] < 3.5 + 3.5 * 0.5 * (1 - math.cos(math.pi * u))  # slower off the mark


def test_lane_change_needs_forward_speed() -> None:
    ego = make(0.0)
    ego.command(Maneuver.CHANGE_LANE_RIGHT)
    ego.command(Maneuver.STOP)  # keeps standing; the change stays pending
    for _ in range(50):
        ego.step(DT, None)
    assert ego.d_m == 3.5 and ego.changing_lane  # standing: no lateral progress


def test_controller_executes_a_change_off_the_road_without_protection() -> None:
    ego = make(8.0)
    drive(ego, Maneuver.CHANGE_LANE_LEFT, 3.0)
    drive(ego, Maneuver.CHANGE_LANE_LEFT, 3.0)
    assert ego.lane == 3 and ego.d_m > 10.0  # beyond the left edge: the world calls it off road


def test_aeb_brakes_for_a_standing_obstacle_and_counts_one_intervention() -> None:
    obstacle_s = 40.0

    def obstacle(e: EgoController) -> PathObstacle:
        return PathObstacle(obstacle_s - e.s_m - 4.5, 0.0)

    ego = make(13.0)
    accels = drive(ego, Maneuver.KEEP_LANE_ACCELERATE, 15.0, obstacle)
    assert ego.speed_mps < 0.5
    assert ego.s_m + 2.25 < obstacle_s - 2.25  # stopped before touching it
    assert ego.aeb_interventions == 1
    assert (
        min(accels) < -ControllerConfig().max_accel_mps2
    )  # emergency braking, beyond the normal bound


def test_aeb_disabled_drives_into_the_obstacle() -> None:
    ego = make(13.0, aeb_enabled=False)
    drive(ego, Maneuver.KEEP_LANE_ACCELERATE, 5.0, lambda e: PathObstacle(40.0 - e.s_m - 4.5, 0.0))
    assert ego.s_m > 40.0 and ego.aeb_interventions == 0


def test_heading_follows_the_lateral_motion() -> None:
    ego = make(8.0)
    ego.command(Maneuver.CHANGE_LANE_LEFT)
    for _ in range(15):
        ego.step(DT, None)
    assert 0.0 < ego.heading_rad < math.radians(20.0)


def test_opposite_lane_change_aborts_back_to_the_origin_lane() -> None:
    ego = make(8.0)  # in lane 1 (d = 3.5) of three
    ego.command(Maneuver.CHANGE_LANE_LEFT)
    for _ in range(10):  # 1 s of a 3 s change: part way toward lane 2
        ego.step(DT, None)
    d_abort = ego.d_m
    assert 3.5 < d_abort < 5.25
    assert not ego.command(Maneuver.CHANGE_LANE_LEFT)  # same direction: continues, no new change
    assert ego.lane == 2 and ego.lane_change_aborts == 0
    assert not ego.command(
        Maneuver.CHANGE_LANE_RIGHT
    )  # opposite direction: abort, not a new change
    assert ego.lane == 1 and ego.lane_change_aborts == 1 and ego.changing_lane
    d = [ego.d_m]
    while ego.changing_lane and len(d) < 100:
        ego.command(Maneuver.CHANGE_LANE_LEFT)  # ignored while returning: the abort is final
        ego.step(DT, None)
        d.append(ego.d_m)
    assert all(
        b <= a + 1e-12 for a, b in zip(d, d[1:])
    )  # straight back, never toward lane 2 again
    assert max(d) <= d_abort + 1e-12 and d[-1] == 3.5
    assert ego.lane_changes_started == 1 and ego.lane_change_aborts == 1


def test_abort_takes_the_fraction_of_the_duration_that_keeps_lateral_acceleration() -> None:
    ego = make(8.0)
    ego.command(Maneuver.CHANGE_LANE_LEFT)
    for _ in range(15):  # half way in time = half way laterally (cosine)
        ego.step(DT, None)
    ego.command(Maneuver.CHANGE_LANE_RIGHT)
    expected_s = ControllerConfig().lane_change_duration_s * math.sqrt(0.5)
    steps = 0
    while ego.changing_lane and steps < 100:
        ego.step(DT, None)
        steps += 1
    assert abs(steps * DT - expected_s) <= DT + 1e-9 and ego.d_m == 3.5


def test_abort_before_any_lateral_motion_cancels_the_change() -> None:
    ego = make(8.0)
    ego.command(Maneuver.CHANGE_LANE_RIGHT)
    ego.command(Maneuver.CHANGE_LANE_LEFT)
    assert (
        not ego.changing_lane and ego.lane == 1 and ego.d_m == 3.5 and ego.lane_change_aborts == 1
    )
