"""Episode-ending rules, checked with deliberately bad (and a few good) scripted policies."""

from __future__ import annotations

import math

import pytest

from cormcts_ros.planner import ExitRamp, Maneuver, Mission, Scene
from cormcts_ros.worlds.scenario import VehicleSpec, load_scenario
from cormcts_ros.worlds.sim import (
    ControllerConfig,
    EpisodeConfig,
    EpisodeOutcome,
    ScriptedPolicy,
    World,
    WorldConfig,
    constant_policy,
    run_episode,
)
from support.sim_worlds import instance, road

NO_AEB = WorldConfig(controller=ControllerConfig(aeb_enabled=False))
M = Maneuver


def first_then(first: Maneuver, then: Maneuver) -> ScriptedPolicy:
    return ScriptedPolicy(
        lambda scene, t: first if t < 0.1 else then, f"{first.name}_then_{then.name}"
    )


def max_d(run) -> float:
    return max(run.trace.d_m)


def test_scene_is_built_from_the_world_state_within_sensing_range() -> None:
    vehicles = [
        VehicleSpec(1, 30.0, 0, 5.0, role="lead"),
        VehicleSpec(2, 500.0, 1, 10.0),
        VehicleSpec(3, -50.0, 1, 10.0),
    ]
    world = World(instance(road(), vehicles, ego_speed_mps=6.0))
    scene = world.scene()
    assert isinstance(scene, Scene)
    assert sorted(scene.agents.ids.tolist()) == [1, 3]  # 500 m ahead is beyond sensing range
    assert scene.ego.speed_mps == 6.0 and scene.ego.s_m == 0.0
    assert scene.road is world.road and scene.mission is world.mission


def test_driving_into_the_lead_collides_without_aeb() -> None:
    run = run_episode(
        load_scenario("lane_end").nominal(),
        constant_policy(M.KEEP_LANE_ACCELERATE),
        world_config=NO_AEB,
    )
    assert run.outcome is EpisodeOutcome.COLLISION
    assert run.aeb_interventions == 0


def test_aeb_prevents_the_rear_end_collision_and_counts_interventions() -> None:
    run = run_episode(load_scenario("lane_end").nominal(), constant_policy(M.KEEP_LANE_ACCELERATE))
    assert run.outcome is not EpisodeOutcome.COLLISION
    assert run.aeb_interventions >= 1
    assert (
        min(run.trace.accel_mps2) < -ControllerConfig().max_accel_mps2
    )  # emergency braking was used


def test_lane_change_into_an_occupied_gap_collides_even_with_aeb() -> None:
    vehicles = [VehicleSpec(1, 1.0, 1, 8.0)]  # beside the ego in the left lane
    run = run_episode(
        instance(road(), vehicles, ego_speed_mps=8.0), constant_policy(M.CHANGE_LANE_LEFT)
    )
    assert run.outcome is EpisodeOutcome.COLLISION
    assert run.duration_s < 3.0


def test_changing_left_into_an_ending_lane_gets_stuck_with_aeb_and_off_road_without() -> None:
    scenario = load_scenario("lane_end").nominal()
    lane_end = scenario.road.lane_end_s_m(1)
    stuck = run_episode(scenario, first_then(M.CHANGE_LANE_LEFT, M.KEEP_LANE_ACCELERATE))
    assert stuck.outcome is EpisodeOutcome.STUCK
    assert stuck.trace.lane[-1] == 1 and stuck.trace.s_m[-1] + 2.25 <= lane_end
    assert stuck.aeb_interventions >= 1
    off = run_episode(
        scenario, first_then(M.CHANGE_LANE_LEFT, M.KEEP_LANE_ACCELERATE), world_config=NO_AEB
    )
    assert off.outcome is EpisodeOutcome.OFF_ROAD
    assert off.trace.s_m[-1] + 2.25 > lane_end


def test_always_changing_left_leaves_the_road() -> None:
    run = run_episode(load_scenario("open_road").nominal(), constant_policy(M.CHANGE_LANE_LEFT))
    assert run.outcome is EpisodeOutcome.OFF_ROAD
    assert run.lane_changes == 2  # lane 1, then off the left edge


def test_stopping_is_stuck_once_a_window_passes_with_too_little_progress() -> None:
    config = WorldConfig()
    run = run_episode(load_scenario("open_road").nominal(), constant_policy(M.STOP))
    assert run.outcome is EpisodeOutcome.STUCK
    times, stations = run.trace.time_s, run.trace.s_m
    end_s = stations[-1]
    window_start = next(i for i, t in enumerate(times) if t >= times[-1] - config.stuck_time_s)
    assert end_s - stations[window_start] < config.stuck_speed_mps * config.stuck_time_s
    assert run.duration_s >= config.stuck_time_s


def test_waiting_a_few_seconds_is_not_stuck_creeping_for_a_window_is() -> None:
    """Standing for less than the window, then driving on (a gap at a lane end) is fine;
    standing and creeping by turns, too slowly over the window, is stuck (the clock is not
    reset by the creeping)."""
    config = WorldConfig()
    wait_s = 0.6 * config.stuck_time_s

    def standing_then_driving(scene, t):
        return M.STOP if t < wait_s else M.KEEP_LANE_ACCELERATE

    run = run_episode(
        instance(road(), [], ego_speed_mps=0.0, goal_s_m=60.0, duration_s=40.0),
        ScriptedPolicy(standing_then_driving, "wait"),
    )
    assert run.outcome is EpisodeOutcome.GOAL_REACHED

    def creeping(scene, t):  # 1 s of accelerating in every 5 s
        return M.KEEP_LANE_ACCELERATE if t % 5.0 < 1.0 else M.STOP

    crept = run_episode(
        instance(road(), [], ego_speed_mps=0.0, duration_s=60.0),
        ScriptedPolicy(creeping, "creep"),
    )
    assert crept.outcome is EpisodeOutcome.STUCK
    assert max(crept.trace.speed_mps) > config.stuck_speed_mps  # it did move now and then


def test_overtaking_on_the_exit_scenario_misses_the_exit() -> None:
    scenario = load_scenario("exit").nominal()
    run = run_episode(scenario, first_then(M.CHANGE_LANE_LEFT, M.KEEP_LANE_ACCELERATE))
    assert run.outcome is EpisodeOutcome.MISSED_EXIT
    assert run.trace.s_m[-1] > scenario.mission.close_s_m


def test_keeping_the_lane_takes_the_exit_inside_its_window() -> None:
    scenario = load_scenario("exit").nominal()
    run = run_episode(scenario, constant_policy(M.KEEP_LANE_SAME_SPEED))
    assert run.outcome is EpisodeOutcome.EXIT_TAKEN and run.outcome.success
    assert scenario.mission.open_s_m <= run.trace.s_m[-1] <= scenario.mission.open_s_m + 1.0


def test_a_lane_change_back_that_is_too_late_misses_the_exit() -> None:
    ramp = ExitRamp(0, 50.0, 60.0)
    inst = instance(
        road(exits=(ramp,)), [], ego_lane=1, ego_speed_mps=10.0, mission=Mission.take_exit(ramp)
    )
    late = ScriptedPolicy(
        lambda scene, t: M.CHANGE_LANE_RIGHT if scene.ego.s_m > 40.0 else M.KEEP_LANE_SAME_SPEED
    )
    run = run_episode(inst, late)
    assert run.outcome is EpisodeOutcome.MISSED_EXIT  # 10 m at 10 m/s is 1 s: the change needs 3 s
    early = ScriptedPolicy(
        lambda scene, t: M.CHANGE_LANE_RIGHT if scene.ego.s_m > 15.0 else M.KEEP_LANE_SAME_SPEED
    )
    assert run_episode(inst, early).outcome is EpisodeOutcome.EXIT_TAKEN


def test_turn_lane_at_the_stop_line_is_a_turn_and_another_lane_a_missed_turn() -> None:
    scenario = load_scenario("intersection_left_turn").nominal()
    stop_line = scenario.road.intersection.stop_line_s_m
    stay = run_episode(scenario, constant_policy(M.KEEP_LANE_SAME_SPEED))
    assert stay.outcome is EpisodeOutcome.TURN_MADE
    assert stay.trace.s_m[-1] + 2.25 >= stop_line
    right = run_episode(scenario, first_then(M.CHANGE_LANE_RIGHT, M.KEEP_LANE_ACCELERATE))
    assert right.outcome is EpisodeOutcome.MISSED_TURN


def test_drive_on_succeeds_at_the_goal_and_times_out_otherwise() -> None:
    inst = instance(road(), [], ego_speed_mps=10.0, goal_s_m=100.0, duration_s=30.0)
    run = run_episode(inst, constant_policy(M.KEEP_LANE_SAME_SPEED))
    assert run.outcome is EpisodeOutcome.GOAL_REACHED and run.duration_s == pytest.approx(
        10.0, abs=0.11
    )
    slow = instance(road(), [], ego_speed_mps=2.0, goal_s_m=1000.0, duration_s=5.0)
    assert (
        run_episode(slow, constant_policy(M.KEEP_LANE_SAME_SPEED)).outcome
        is EpisodeOutcome.TIMEOUT
    )


def test_replanning_rate_sets_the_number_of_planner_calls() -> None:
    inst = instance(road(), [], ego_speed_mps=10.0, goal_s_m=1e9, duration_s=10.0)
    for rate_hz, expected in ((2.0, 20), (5.0, 50), (10.0, 100)):
        run = run_episode(
            inst, constant_policy(M.KEEP_LANE_SAME_SPEED), EpisodeConfig(replan_rate_hz=rate_hz)
        )
        assert len(run.plans) == expected
    with pytest.raises(ValueError):
        EpisodeConfig(replan_rate_hz=3.0).replan_every_steps(0.1)


def test_min_ttc_is_finite_only_when_closing_in() -> None:
    world = World(instance(road(), [VehicleSpec(1, 30.0, 0, 5.0)], ego_speed_mps=10.0))
    assert world.min_ttc_s() == pytest.approx((30.0 - 4.5) / 5.0)
    world = World(instance(road(), [VehicleSpec(1, 30.0, 0, 12.0)], ego_speed_mps=10.0))
    assert math.isinf(world.min_ttc_s())


def test_a_mobil_lane_change_is_sensed_with_its_lateral_speed_and_heading() -> None:
    """A car overtaking a slow lead moves left: the planner's agent reports that motion
    (d-dot = the change of d per step, heading = atan2(d-dot, speed)), and 0 in its lane."""
    vehicles = [VehicleSpec(1, 10.0, 0, 13.0), VehicleSpec(2, 40.0, 0, 5.0, role="lead")]
    world = World(instance(road(lanes=3), vehicles, ego_lane=2, ego_speed_mps=13.0))
    world.command(M.KEEP_LANE_SAME_SPEED)
    dt_s = world.config.dt_s
    previous = {a.agent_id: a for a in world.scene().agents.to_agents()}
    moving_left = keeping = 0
    for _ in range(int(15.0 / dt_s)):  # the slow lead stays within sensing range behind
        world.step()
        agents = {a.agent_id: a for a in world.scene().agents.to_agents()}
        car, lead = agents[1], agents[2]
        assert (lead.lateral_speed_mps, lead.heading_rad) == (0.0, 0.0)
        d_rate_mps = (car.d_m - previous[1].d_m) / dt_s
        assert car.lateral_speed_mps == pytest.approx(d_rate_mps, abs=1e-9)
        assert car.heading_rad == pytest.approx(
            math.atan2(car.lateral_speed_mps, car.speed_mps), abs=1e-12
        )
        if car.lateral_speed_mps > 0.1:
            moving_left += 1
            assert car.heading_rad > 0.0
        elif car.d_m == previous[1].d_m:  # on a lane centre, before and after the change
            keeping += 1
            assert (car.lateral_speed_mps, car.heading_rad) == (0.0, 0.0)
        previous = agents
    assert world.traffic.lane_changes == 1 and world.traffic.lane[0] == 1
    assert moving_left > 10 and keeping > 10
