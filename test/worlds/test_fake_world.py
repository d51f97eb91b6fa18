"""The fake perception's world: ego kinematics per maneuver, traffic, and outcome detection."""

from __future__ import annotations

import dataclasses

import pytest

from cormcts_ros.planner import Maneuver
from cormcts_ros.worlds.fake_world import FAILURE, RUNNING, SUCCESS, FakeWorld, FakeWorldConfig
from cormcts_ros.worlds.scenario import load_scenario


def _world(name: str = "lane_end", **config: object) -> FakeWorld:
    return FakeWorld(load_scenario(name).nominal(), FakeWorldConfig(**config))  # type: ignore[arg-type]


def _run(world: FakeWorld, seconds: float) -> None:
    for _ in range(int(round(seconds / world.config.dt_s))):
        world.step()


def test_lane_change_takes_the_configured_duration_and_happens_once_per_command() -> None:
    world = _world("open_road")
    world.command(Maneuver.CHANGE_LANE_LEFT)
    _run(world, 1.5)
    assert 0.0 < world.ego_d_m < world.road.lane_center_d_m(1)  # halfway
    _run(world, 1.6)
    assert world.ego_lane == 1 and world.ego_d_m == pytest.approx(world.road.lane_center_d_m(1))
    _run(world, 3.0)  # the same (old) command does not start a second lane change
    assert world.lane_changes == 1 and world.ego_lane == 1


def test_braking_during_a_lane_change_slows_the_ego_and_the_change_completes() -> None:
    world = _world("open_road")
    world.command(Maneuver.CHANGE_LANE_LEFT)
    _run(world, 1.0)
    v_mid = world.ego_speed_mps
    world.command(Maneuver.KEEP_LANE_DECELERATE)  # the planner brakes half-way
    _run(world, 1.0)
    assert world.ego_speed_mps < v_mid - 1.0
    _run(world, 1.5)
    assert world.ego_lane == 1 and world.lane_changes == 1


def test_lane_change_into_a_missing_lane_is_refused() -> None:
    world = _world("open_road")
    world.command(Maneuver.CHANGE_LANE_RIGHT)  # lane 0 is the rightmost
    _run(world, 1.0)
    assert world.refused_lane_changes == 1 and world.ego_lane == 0


@pytest.mark.parametrize(
    "maneuver, sign",
    [
        (Maneuver.KEEP_LANE_ACCELERATE, 1),
        (Maneuver.KEEP_LANE_DECELERATE, -1),
        (Maneuver.STOP, -1),
        (Maneuver.KEEP_LANE_SAME_SPEED, 0),
    ],
)
def test_keep_lane_maneuvers_set_the_acceleration(maneuver: Maneuver, sign: int) -> None:
    world = _world("open_road")
    v0 = world.ego_speed_mps
    world.command(maneuver)
    _run(world, 1.0)
    assert (
        (world.ego_speed_mps > v0 + 0.5)
        if sign > 0
        else (world.ego_speed_mps < v0 - 0.5)
        if sign < 0
        else world.ego_speed_mps == pytest.approx(v0)
    )


def test_staying_in_lane_passes_the_lane_end_not_stuck() -> None:
    world = _world("lane_end")
    _run(world, 200.0)
    assert world.outcome.status == SUCCESS
    assert (
        world.outcome.lane_ends_passed[0]["lane"] == 1
        and world.outcome.lane_ends_passed[0]["ego_lane"] == 0
    )
    assert "passed the lane end in lane 0, not stuck" in world.outcome.message


def test_staying_in_the_ending_lane_fails() -> None:
    world = _world("lane_end")
    world.command(Maneuver.CHANGE_LANE_LEFT)
    _run(world, 200.0)
    assert world.outcome.status == FAILURE and "end of lane 1" in world.outcome.message


def test_stopping_is_detected_as_stuck() -> None:
    world = _world("lane_end", stuck_time_s=3.0)
    world.command(Maneuver.STOP)
    _run(world, 10.0)
    assert world.outcome.status == FAILURE and "stuck" in world.outcome.message


def test_collision_is_detected() -> None:
    world = _world("open_road", traffic_model="constant_speed")
    world.command(Maneuver.KEEP_LANE_ACCELERATE)
    _run(world, 60.0)
    assert world.outcome.status == FAILURE and "collision with vehicle 1" in world.outcome.message


def test_exit_taken_when_staying_right() -> None:
    world = _world("exit")
    _run(world, 120.0)
    assert world.outcome.status == SUCCESS and "took the exit" in world.outcome.message


def test_world_holds_after_the_outcome_and_resets() -> None:
    world = _world("lane_end")
    _run(world, 200.0)
    frozen = (world.ego_s_m, world.time_s)
    _run(world, 1.0)
    assert (world.ego_s_m, world.time_s) == frozen
    world.reset()
    assert world.outcome.status == RUNNING and world.time_s == 0.0


def test_extra_vehicles_are_placed_without_overlap() -> None:
    world = _world("open_road", extra_vehicles=19)
    assert len(world.vehicles) == 20
    keys = [(world.road.lane_at_d(v.d_m), round(v.s_m)) for v in world.vehicles]
    assert len(set(keys)) == len(keys)
    assert dataclasses.replace(world.config, extra_vehicles=0).extra_vehicles == 0
