"""The own world's non-reactive traffic (WorldConfig.traffic_reacts_to_ego False) and its
at-fault verdicts."""

from __future__ import annotations

import numpy as np

from cormcts_ros.planner import Maneuver
from cormcts_ros.worlds.scenario import VehicleSpec
from cormcts_ros.worlds.sim import (
    EpisodeOutcome,
    World,
    WorldConfig,
    constant_policy,
    run_episode,
)
from cormcts_ros.worlds.sim.traffic import NO_LANE_CHANGE
from support.sim_worlds import instance, road

REACTIVE = WorldConfig()
NON_REACTIVE = WorldConfig(traffic_reacts_to_ego=False)
M = Maneuver


def test_a_follower_that_does_not_react_drives_into_a_slowing_ego_not_its_fault() -> None:
    vehicles = [VehicleSpec(1, -30.0, 0, 12.0)]
    scenario = instance(road(), vehicles, ego_speed_mps=6.0, duration_s=20.0)
    policy = constant_policy(M.KEEP_LANE_DECELERATE)
    reactive = run_episode(scenario, policy, world_config=REACTIVE)
    assert reactive.outcome is not EpisodeOutcome.COLLISION
    assert reactive.contacts_not_at_fault == ()
    # the contact does not end the episode: the vehicle leaves and the ego drives on
    non_reactive = run_episode(scenario, policy, world_config=NON_REACTIVE)
    assert non_reactive.outcome is not EpisodeOutcome.COLLISION
    assert non_reactive.contacts_not_at_fault == ("rear_ended",)
    assert non_reactive.at_fault is None


def test_changing_lanes_in_front_of_a_faster_car_that_does_not_brake_is_the_egos_fault() -> None:
    vehicles = [VehicleSpec(1, -12.0, 1, 13.0)]
    scenario = instance(road(), vehicles, ego_speed_mps=7.0, duration_s=20.0)
    run = run_episode(scenario, constant_policy(M.CHANGE_LANE_LEFT), world_config=NON_REACTIVE)
    assert run.outcome is EpisodeOutcome.COLLISION
    assert run.at_fault is True
    assert run.collision_kind in ("ego_lane_change", "ego_cut_in")


def test_non_reactive_traffic_drives_as_if_the_ego_were_not_there() -> None:
    vehicles = [
        VehicleSpec(1, 20.0, 0, 8.0),
        VehicleSpec(2, -25.0, 0, 12.0),
        VehicleSpec(3, -45.0, 1, 11.0),
        VehicleSpec(4, 60.0, 1, 6.0),
    ]
    with_ego = World(instance(road(), vehicles, ego_speed_mps=9.0), NON_REACTIVE)
    far_ego = World(instance(road(), vehicles, ego_s_m=-5000.0, ego_speed_mps=9.0), REACTIVE)
    policy = constant_policy(M.CHANGE_LANE_LEFT)
    for _ in range(60):  # 6 s: the ego changes lanes between them
        for world in (with_ego, far_ego):
            world.command(policy.plan(world.scene()).maneuver)
            world.step()
    np.testing.assert_allclose(with_ego.traffic.s_m, far_ego.traffic.s_m)
    np.testing.assert_allclose(with_ego.traffic.d_m, far_ego.traffic.d_m)
    # and the reactive world with the ego among them differs: the traffic reacted
    among = World(instance(road(), vehicles, ego_speed_mps=9.0), REACTIVE)
    for _ in range(60):
        among.command(policy.plan(among.scene()).maneuver)
        among.step()
    assert not np.allclose(among.traffic.s_m, far_ego.traffic.s_m)


def test_the_world_reports_when_a_vehicle_last_changed_lanes() -> None:
    """For the at-fault rule: 0 while a vehicle changes lanes, the time since its change ended
    afterwards, inf if it never changed."""
    world = World(instance(road(), [VehicleSpec(1, -20.0, 0, 10.0)]), NON_REACTIVE)
    for _ in range(20):
        world.step()
    assert world.other_since_lane_change_s(0) == float("inf")
    world.traffic.lc_phase[0] = 0.5
    assert world.other_since_lane_change_s(0) == 0.0
    world.traffic.lc_phase[0] = NO_LANE_CHANGE
    world.traffic.last_change_end_s[0] = world.time_s - 1.5
    assert abs(world.other_since_lane_change_s(0) - 1.5) < 1e-9
