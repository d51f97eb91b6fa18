"""One simulated step: outcomes (collision, off road, mission) and feasibility rules."""

import pytest

from cormcts_ros.planner import (
    Agent,
    EgoState,
    ExitRamp,
    Intersection,
    Lane,
    Maneuver,
    Mission,
    Outcome,
    PlannerConfig,
    Road,
    Scene,
    StepModel,
)
from support.scenes import KPH, lead, scene, two_lane_road

SAMPLES = PlannerConfig().maneuver.samples_per_step


def step(sc, maneuver):
    ev = StepModel(sc, PlannerConfig())
    return ev, ev.step(ev.root_state(), maneuver, SAMPLES)


def test_keeping_speed_behind_a_same_speed_leader_is_safe():
    _, result = step(scene([lead()]), Maneuver.KEEP_LANE_SAME_SPEED)
    assert result.outcome is Outcome.RUNNING
    assert result.levels.safety == 1.0
    assert result.levels.speed == pytest.approx(0.4)  # 20 of 50 km/h
    assert 0.0 < result.value < 1.0


def test_driving_into_a_standing_vehicle_is_a_collision_with_zero_value():
    _, result = step(
        scene([lead(s_m=15.0, speed_mps=0.0)], ego_speed_mps=10.0), Maneuver.KEEP_LANE_SAME_SPEED
    )
    assert result.outcome is Outcome.COLLISION
    assert result.value == 0.0


def test_closing_in_costs_safety_before_a_collision():
    _, result = step(
        scene([lead(s_m=60.0, speed_mps=5.0)], ego_speed_mps=12.0), Maneuver.KEEP_LANE_SAME_SPEED
    )
    assert result.outcome is Outcome.RUNNING
    assert result.levels.safety < 1.0


def test_lane_change_next_to_a_vehicle_collides():
    beside = Agent(2, 2.0, 3.5, 20 * KPH)
    _, result = step(scene([beside]), Maneuver.CHANGE_LANE_LEFT)
    assert result.outcome is Outcome.COLLISION


def test_driving_past_a_lane_end_is_off_road():
    sc = scene(road=two_lane_road(left_end_m=40.0), ego_lane=1, ego_speed_mps=10.0)
    _, result = step(sc, Maneuver.KEEP_LANE_SAME_SPEED)
    assert result.outcome is Outcome.OFF_ROAD and result.value == 0.0


def test_lane_change_off_the_road_edge_is_off_road():
    _, result = step(scene(), Maneuver.CHANGE_LANE_RIGHT)
    assert result.outcome is Outcome.OFF_ROAD


def test_leaving_an_ending_lane_too_late_is_off_road():
    # at 10 m/s the body leaves the left lane 2.25 s into the change, at s = 22 m (front 24.25 m)
    sc = scene(road=two_lane_road(left_end_m=20.0), ego_lane=1, ego_speed_mps=10.0)
    _, late = step(sc, Maneuver.CHANGE_LANE_RIGHT)
    assert late.outcome is Outcome.OFF_ROAD
    sc = scene(road=two_lane_road(left_end_m=40.0), ego_lane=1, ego_speed_mps=10.0)
    _, in_time = step(sc, Maneuver.CHANGE_LANE_RIGHT)
    assert in_time.outcome is Outcome.RUNNING


def test_exit_mission_done_in_the_exit_lane_and_failed_when_passed_in_another():
    ramp = ExitRamp(0, 20.0, 40.0)
    road = Road((Lane(), Lane()), exits=(ramp,))
    _, done = step(
        scene(road=road, ego_speed_mps=10.0, mission=Mission.take_exit(ramp)),
        Maneuver.KEEP_LANE_SAME_SPEED,
    )
    assert done.outcome is Outcome.MISSION_DONE and done.value > 0.0
    _, missed = step(
        scene(road=road, ego_lane=1, ego_speed_mps=10.0, mission=Mission.take_exit(ramp)),
        Maneuver.KEEP_LANE_SAME_SPEED,
    )
    assert missed.outcome is Outcome.MISSION_FAILED and missed.value == 0.0


def test_left_turn_lane_ends_at_the_stop_line_without_being_off_road():
    inter = Intersection(stop_line_s_m=40.0, left_turn_lane=1)
    road = Road((Lane(), Lane(end_s_m=40.0)), intersection=inter)
    sc = scene(road=road, ego_lane=1, ego_speed_mps=10.0, mission=Mission.turn_left(inter))
    _, result = step(sc, Maneuver.KEEP_LANE_SAME_SPEED)
    assert result.outcome is Outcome.MISSION_DONE
    sc = scene(road=road, ego_lane=0, ego_speed_mps=10.0, mission=Mission.turn_left(inter))
    _, wrong = step(sc, Maneuver.KEEP_LANE_SAME_SPEED)
    assert wrong.outcome is Outcome.MISSION_FAILED


def test_objective_drops_when_the_lane_end_approaches():
    far = step(
        scene(road=two_lane_road(left_end_m=400.0), ego_lane=1, ego_speed_mps=10.0),
        Maneuver.KEEP_LANE_SAME_SPEED,
    )[1]
    mid = step(
        scene(road=two_lane_road(left_end_m=110.0), ego_lane=1, ego_speed_mps=10.0),
        Maneuver.KEEP_LANE_SAME_SPEED,
    )[1]
    near = step(
        scene(road=two_lane_road(left_end_m=75.0), ego_lane=1, ego_speed_mps=10.0),
        Maneuver.KEEP_LANE_SAME_SPEED,
    )[1]
    assert far.levels.objective == 1.0
    # 50 m travelled: 110 - 50 - 2.25 = 57.75 m left, 10 m/s * 3 s + 10 m = 40 m needed, 20 m
    # margin
    assert mid.levels.objective == pytest.approx((57.75 - 40.0) / 20.0)
    assert near.levels.objective == 0.0


def test_a_blocking_vehicle_in_the_target_lane_raises_the_distance_needed():
    road = two_lane_road(left_end_m=120.0)
    alone = step(scene(road=road, ego_lane=1, ego_speed_mps=10.0), Maneuver.KEEP_LANE_SAME_SPEED)[
        1
    ]
    beside = Agent(2, 0.0, 0.0, 10.0)  # drives right beside the ego in the lane it must return to
    blocked = step(
        scene([beside], road=road, ego_lane=1, ego_speed_mps=10.0), Maneuver.KEEP_LANE_SAME_SPEED
    )[1]
    assert alone.levels.objective == 1.0
    assert (
        blocked.levels.objective == 0.0
    )  # it must first yield: ~30 m more than the 67.75 m left allow


@pytest.mark.parametrize(
    "sc, maneuver, feasible",
    [
        (scene(), Maneuver.CHANGE_LANE_RIGHT, False),  # no lane to the right
        (scene(), Maneuver.CHANGE_LANE_LEFT, True),
        (
            scene(road=two_lane_road(left_end_m=30.0)),
            Maneuver.CHANGE_LANE_LEFT,
            False,
        ),  # ends inside the step
        (
            scene(ego_speed_mps=50 * KPH),
            Maneuver.KEEP_LANE_ACCELERATE,
            False,
        ),  # already at the limit
        (scene(ego_speed_mps=0.0), Maneuver.STOP, False),  # stop when stopped
        (scene(ego_speed_mps=0.0), Maneuver.KEEP_LANE_DECELERATE, False),
        (scene(ego_speed_mps=0.0), Maneuver.KEEP_LANE_SAME_SPEED, True),
        (
            scene(road=two_lane_road(left_end_m=30.0), ego_lane=1, ego_speed_mps=10.0),
            Maneuver.KEEP_LANE_SAME_SPEED,
            False,
        ),
        (
            scene(road=two_lane_road(left_end_m=30.0), ego_lane=1, ego_speed_mps=10.0),
            Maneuver.STOP,
            True,
        ),
    ],
)
def test_feasibility_rules(sc, maneuver, feasible):
    ev = StepModel(sc, PlannerConfig())
    assert ev.feasible(ev.root_state(), maneuver, SAMPLES) is feasible


def test_empty_scene_and_root_lane():
    road = two_lane_road()
    sc = Scene.build(EgoState(0.0, 3.2, 5.0), [], road)
    ev = StepModel(sc, PlannerConfig())
    assert ev.root_state().lane == 1
    assert ev.step(ev.root_state(), Maneuver.KEEP_LANE_SAME_SPEED, SAMPLES).levels.safety == 1.0
    assert ev.preferred_lane(0.0) == 0  # keep right when there is no mission
