"""The CommonRoad world: replay and reactive traffic, agents with heading and lateral speed,
and the round trip of the shipped scenarios (converted to CommonRoad) against the own world."""

from __future__ import annotations

import math

import numpy as np
import pytest
from commonroad.geometry.shape import Rectangle

from cormcts_ros.planner import make_planner
from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.worlds.commonroad.convert import write_scenario_files
from cormcts_ros.worlds.commonroad.episode import run_commonroad_episode
from cormcts_ros.worlds.commonroad.episode_setup import problem_episode, recorded_episode
from cormcts_ros.worlds.commonroad.files import write_commonroad
from cormcts_ros.worlds.commonroad.traffic import TrafficMode
from cormcts_ros.worlds.commonroad.world import CommonRoadWorld
from cormcts_ros.worlds.outcome import EpisodeOutcome
from cormcts_ros.worlds.policies import constant_policy
from cormcts_ros.worlds.scenario import SCENARIO_NAMES, load_scenario
from cormcts_ros.worlds.sim import WorldConfig, run_episode
from support.commonroad_networks import (
    WIDTH_M,
    band,
    beside,
    constant_speed_vehicle,
    link,
    network,
    problem,
    scenario_with,
    straight,
    vehicle,
)

DT_S = 0.1  # [s]
STEPS = 300  # 30 s of recording


def _road():
    right = [band(1, straight(0, 0, 200)), band(2, straight(200, 0, 300))]
    left = [band(3, straight(0, WIDTH_M, 200)), band(4, straight(200, WIDTH_M, 300))]
    link(*right)
    link(*left)
    beside(right[0], left[0])
    beside(right[1], left[1])
    return network(*right, *left)


def _file(tmp_path, obstacles, speed_mps=10.0, name="crafted.xml"):
    goal = Rectangle(10.0, 2 * WIDTH_M, np.array([450.0, 0.5 * WIDTH_M]))
    scenario, problems = scenario_with(
        _road(), obstacles, [problem(900, 20.0, 0.0, 0.0, speed_mps, goal, STEPS)], DT_S
    )
    return write_commonroad(tmp_path / name, scenario, problems)


def test_agents_carry_heading_and_lateral_speed(tmp_path):
    """A recorded lane change (1 m/s sideways at 10 m/s) reaches the planner's scene."""
    steps = np.arange(STEPS + 1)
    xy = np.column_stack((60.0 + 10.0 * DT_S * steps, np.minimum(0.1 * steps, WIDTH_M)))
    yaw = np.where(xy[:, 1] < WIDTH_M, math.atan2(1.0, 10.0), 0.0)
    speed = np.hypot(10.0, np.where(xy[:, 1] < WIDTH_M, 1.0, 0.0))
    path = _file(tmp_path, [vehicle(500, xy, yaw, speed)])
    world = CommonRoadWorld(problem_episode(path), mode=TrafficMode.REPLAY)
    for _ in range(10):
        world.step()
    agents = world.scene().agents
    assert list(agents.ids) == [500]
    assert agents.lateral_speed_mps[0] == pytest.approx(1.0, abs=0.02)
    assert agents.heading_rad[0] == pytest.approx(math.atan2(1.0, 10.0), abs=0.01)
    assert agents.speed_mps[0] == pytest.approx(10.0, abs=0.05)
    assert agents.d_m[0] == pytest.approx(1.0, abs=0.02)


def _stopped_ego_with_follower(tmp_path, mode):
    """The ego stands still at x = 20; a recorded vehicle comes from behind at 10 m/s."""
    path = _file(tmp_path, [constant_speed_vehicle(500, -30.0, 0.0, 10.0, STEPS, DT_S)], 0.0)
    return run_commonroad_episode(problem_episode(path), constant_policy(Maneuver.STOP), mode)


def test_replay_follower_runs_into_a_steady_ego_not_at_fault(tmp_path):
    run = _stopped_ego_with_follower(tmp_path, TrafficMode.REPLAY)
    assert run.run.outcome is EpisodeOutcome.COLLISION
    assert run.scores["collision_with"] == 500
    assert run.scores["collision_kind"] == "rear_ended"
    assert run.scores["at_fault"] is False
    assert run.scores["dc_collision"] is True  # the drivability checker agrees
    assert run.scores["dc_collision_step"] == run.log.ego[-1].time_step
    assert run.reactive_ids == ()


def test_reactive_follower_brakes_behind_the_ego(tmp_path):
    run = _stopped_ego_with_follower(tmp_path, TrafficMode.REACTIVE)
    assert run.run.outcome is not EpisodeOutcome.COLLISION
    assert run.scores["dc_collision"] is False
    assert run.reactive_ids == (500,)
    follower = [step[500] for step in run.log.vehicles if 500 in step]
    gap = 20.0 - follower[-1][0] - 4.5
    assert gap > 1.0  # stopped behind the ego, IDM's standstill gap


def _lane_change_beside_the_ego(tmp_path, mode):
    """A recorded vehicle beside the ego (0.5 m ahead) in the left lane, both at 10 m/s,
    changes into the ego's lane between t = 1 s and 4 s (recorded without the ego)."""
    steps = np.arange(STEPS + 1)
    t = DT_S * steps
    y = WIDTH_M * (1.0 - np.clip((t - 1.0) / 3.0, 0.0, 1.0))
    xy = np.column_stack((20.5 + 10.0 * t, y))
    lateral = np.where((t > 1.0) & (t < 4.0), -WIDTH_M / 3.0, 0.0)
    recorded = vehicle(500, xy, np.arctan2(lateral, 10.0), np.hypot(10.0, lateral))
    path = _file(tmp_path, [recorded], 10.0)
    return run_commonroad_episode(
        problem_episode(path), constant_policy(Maneuver.KEEP_LANE_SAME_SPEED), mode
    )


def test_replayed_lane_change_cuts_into_the_ego(tmp_path):
    run = _lane_change_beside_the_ego(tmp_path, TrafficMode.REPLAY)
    assert run.run.outcome is EpisodeOutcome.COLLISION
    assert run.scores["collision_with"] == 500 and run.scores["at_fault"] is False


def test_reactive_lane_change_waits_for_the_ego_beside_it(tmp_path):
    """Reactive: the coming lane change makes the ego its leader; it brakes along its path and
    changes lanes behind the ego."""
    run = _lane_change_beside_the_ego(tmp_path, TrafficMode.REACTIVE)
    assert run.scores["dc_collision"] is False
    assert run.run.outcome is not EpisodeOutcome.COLLISION
    assert run.reactive_ids == (500,)
    ego_x = [pose.x_m for pose in run.log.ego]
    after = [(ego_x[i], step[500]) for i, step in enumerate(run.log.vehicles) if 500 in step]
    x_ego, (x_other, y_other, *_rest) = after[-1]
    assert y_other < 0.5 * WIDTH_M and x_other < x_ego  # in the ego's lane, behind it


def test_ego_running_into_a_recorded_vehicle_is_at_fault(tmp_path):
    standing = constant_speed_vehicle(500, 60.0, 0.0, 0.0, STEPS, DT_S)
    path = _file(tmp_path, [standing], 10.0)
    world_config = None
    from dataclasses import replace

    from cormcts_ros.worlds.sim.config import ControllerConfig, WorldConfig

    world_config = WorldConfig(controller=replace(ControllerConfig(), aeb_enabled=False))
    run = run_commonroad_episode(
        problem_episode(path),
        constant_policy(Maneuver.KEEP_LANE_SAME_SPEED),
        TrafficMode.REPLAY,
        world_config=world_config,
    )
    assert run.run.outcome is EpisodeOutcome.COLLISION
    assert (run.scores["collision_kind"], run.scores["at_fault"]) == ("ego_rear_end", True)
    assert run.scores["dc_collision"] is True


def test_replay_keeps_recorded_positions_whatever_the_ego_does(tmp_path):
    recorded = constant_speed_vehicle(500, 40.0, 0.0, 5.0, STEPS, DT_S)
    path = _file(tmp_path, [recorded], 12.0)
    run = run_commonroad_episode(
        problem_episode(path), constant_policy(Maneuver.KEEP_LANE_SAME_SPEED), TrafficMode.REPLAY
    )
    xs = [step[500][0] for step in run.log.vehicles if 500 in step]
    assert xs == pytest.approx(list(40.0 + 5.0 * DT_S * np.arange(len(xs))), abs=1e-3)


def test_ego_from_a_recorded_vehicle_removes_it_and_inherits_its_goal(tmp_path):
    path = _file(
        tmp_path,
        [
            constant_speed_vehicle(500, 0.0, 0.0, 10.0, 200, DT_S),
            constant_speed_vehicle(501, 50.0, WIDTH_M, 8.0, 200, DT_S),
        ],
    )
    episode = recorded_episode(path, 500)
    assert [v.vehicle_id for v in episode.vehicles] == [501]
    assert episode.recorded_progress_m == pytest.approx(200.0, abs=0.1)
    assert episode.instance.goal_s_m == pytest.approx(200.0, abs=0.1)
    assert episode.ego_speed_mps == pytest.approx(10.0)
    run = run_commonroad_episode(episode, constant_policy(Maneuver.KEEP_LANE_SAME_SPEED))
    assert run.run.outcome is EpisodeOutcome.GOAL_REACHED
    assert run.scores["cr_goal_reached"] is None  # no planning problem


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    out = tmp_path_factory.mktemp("converted")
    return {name: write_scenario_files(name, out)[0] for name in SCENARIO_NAMES}


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_round_trip_nominal_outcome_equals_the_own_world(converted, name):
    own = run_episode(load_scenario(name).nominal(), make_planner("cor_mcts"))
    run = run_commonroad_episode(
        problem_episode(converted[name]), make_planner("cor_mcts"), TrafficMode.REACTIVE
    )
    assert run.run.outcome is own.outcome
    assert own.outcome.success
    assert run.run.duration_s == pytest.approx(own.duration_s, abs=1.0)
    assert run.scores["cr_goal_reached"] is True


def _ending_left_lane_road():
    """Two lanes; the left one ends at x = 200, the right one goes on to x = 500."""
    right = [band(1, straight(0, 0, 200)), band(2, straight(200, 0, 500))]
    left = band(3, straight(0, WIDTH_M, 200))
    link(*right)
    beside(right[0], left)
    return network(*right, left)


def _ego_waiting_at_a_lane_end(tmp_path, zipper_distance_m):
    """The ego stands in the ending left lane 15 m before its end; a recorded vehicle at
    8 m/s comes along the right lane from 30 m behind. Returns its station after 8 s and the
    ego's."""
    goal = Rectangle(10.0, 2 * WIDTH_M, np.array([450.0, 0.5 * WIDTH_M]))
    recorded = constant_speed_vehicle(500, 150.0, 0.0, 8.0, STEPS, DT_S)
    scenario, problems = scenario_with(
        _ending_left_lane_road(),
        [recorded],
        [problem(900, 180.0, WIDTH_M, 0.0, 0.0, goal, STEPS)],
        DT_S,
    )
    path = write_commonroad(tmp_path / f"zipper{zipper_distance_m:.0f}.xml", scenario, problems)
    config = WorldConfig(zipper_distance_m=zipper_distance_m)
    world = CommonRoadWorld(problem_episode(path), config, TrafficMode.REACTIVE)
    world.command(Maneuver.STOP)
    for _ in range(80):  # 8 s
        world.step()
    k = world.traffic.index_of(500)
    return float(world.traffic.s_m[k]), world.ego.s_m


def test_reactive_traffic_lets_a_merging_ego_in_with_zipper_merging_on(tmp_path):
    x_other, x_ego = _ego_waiting_at_a_lane_end(tmp_path, 50.0)
    assert x_other < x_ego - 4.5  # it stopped behind the ego, leaving it room
    x_other, x_ego = _ego_waiting_at_a_lane_end(tmp_path, 0.0)
    assert x_other > x_ego + 20.0  # off: it drives on as recorded
