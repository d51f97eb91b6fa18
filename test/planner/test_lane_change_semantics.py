"""The lane the keep-lane maneuvers keep during a lane change in progress, and the speed a
lane change adapts to (docs/planner.md, "Maneuvers")."""

import pytest

from cormcts_ros.planner import (
    Agent,
    EgoState,
    Maneuver,
    Outcome,
    PlannerConfig,
    Scene,
    StepModel,
    make_planner,
)
from cormcts_ros.planner.config import config_from_dict
from cormcts_ros.planner.step_model import LANE_CHANGE_HEADING_RAD, reference_lane
from support.scenes import KPH, two_lane_road

SAMPLES = PlannerConfig().maneuver.samples_per_step
MOVING_LEFT_RAD = 0.1  # [rad] clearly a lateral move to the left
LANE_WIDTH_M = 3.5


@pytest.mark.parametrize(
    "d_m, heading_rad, expected",
    [
        (0.0, 0.0, 0),  # centred, no lateral move
        (1.0, 0.0, 0),  # off centre without a lateral move: the nearest lane
        (0.3, MOVING_LEFT_RAD, 1),  # just left lane 0's centre, moving left: entering lane 1
        (2.2, MOVING_LEFT_RAD, 1),  # past the boundary, moving left: lane 1
        (3.45, MOVING_LEFT_RAD, 1),  # finishing the change (short of lane 1's centre): lane 1
        (2.2, -MOVING_LEFT_RAD, 0),  # moving right from lane 1 (or aborting): lane 0
        (0.3, -MOVING_LEFT_RAD, 0),  # moving right toward lane 0's centre: lane 0
        (0.3, 0.5 * LANE_CHANGE_HEADING_RAD, 0),  # below the heading threshold: no move
    ],
)
def test_reference_lane_is_the_lane_being_entered(d_m, heading_rad, expected):
    assert reference_lane(two_lane_road(), d_m, heading_rad) == expected


def test_no_lane_beyond_the_road_edge_is_entered():
    assert reference_lane(two_lane_road(), 3.8, MOVING_LEFT_RAD) == 1


def mid_change_scene(agents=()) -> Scene:
    """The ego a third of the way from lane 0 into lane 1, moving left."""
    ego = EgoState(0.0, LANE_WIDTH_M / 3.0, 30 * KPH, heading_rad=MOVING_LEFT_RAD)
    return Scene.build(ego, list(agents), two_lane_road(), None)


def test_keep_lane_during_a_change_continues_it_and_the_opposite_change_aborts_it():
    ev = StepModel(mid_change_scene(), PlannerConfig())
    root = ev.root_state()
    assert root.lane == 1
    assert ev.abort_maneuver is Maneuver.CHANGE_LANE_RIGHT
    keep = ev.step(root, Maneuver.KEEP_LANE_SAME_SPEED, SAMPLES)
    abort = ev.step(root, Maneuver.CHANGE_LANE_RIGHT, SAMPLES)
    assert keep.state.lane == 1 and keep.state.d_m == pytest.approx(LANE_WIDTH_M)
    assert abort.state.lane == 0 and abort.state.d_m == pytest.approx(0.0)
    assert Maneuver.CHANGE_LANE_LEFT not in ev.feasible_maneuvers(root, SAMPLES)  # no lane 2


def test_no_abort_is_defined_without_a_lateral_move():
    ego = EgoState(0.0, 1.0, 30 * KPH)  # off centre, heading 0: no lane change in progress
    ev = StepModel(Scene.build(ego, [], two_lane_road(), None), PlannerConfig())
    assert ev.abort_maneuver is None and ev.root_state().lane == 0
    assert Maneuver.CHANGE_LANE_LEFT in ev.feasible_maneuvers(ev.root_state(), SAMPLES)


def test_a_change_in_progress_is_aborted_only_when_continuing_it_is_unsafe():
    """Free lane 1: the change continues (no abort offered). A standing vehicle 8 m ahead in
    lane 1: every way of continuing runs into it, so the abort is offered and chosen."""
    free = StepModel(mid_change_scene(), PlannerConfig())
    assert Maneuver.CHANGE_LANE_RIGHT not in free.feasible_maneuvers(free.root_state(), SAMPLES)
    blocker = Agent(7, 8.0, LANE_WIDTH_M, 0.0)
    blocked = StepModel(mid_change_scene([blocker]), PlannerConfig())
    assert Maneuver.CHANGE_LANE_RIGHT in blocked.feasible_maneuvers(blocked.root_state(), SAMPLES)
    decision = make_planner("cor_mcts", PlannerConfig()).plan(mid_change_scene([blocker]))
    assert decision.maneuver is Maneuver.CHANGE_LANE_RIGHT


def test_a_change_in_progress_is_never_aborted_at_abort_level_zero_while_a_way_on_is_free():
    config = config_from_dict(PlannerConfig, {"rules": {"abort_below_safety_level": 0.0}})
    free = StepModel(mid_change_scene(), config)
    assert Maneuver.CHANGE_LANE_RIGHT not in free.feasible_maneuvers(free.root_state(), SAMPLES)


def slow_mid_change_scene(speed_mps: float, agents=()) -> Scene:
    """The ego a third of the way from lane 0 into lane 1, moving left at ``speed_mps``."""
    ego = EgoState(0.0, LANE_WIDTH_M / 3.0, speed_mps, heading_rad=MOVING_LEFT_RAD)
    return Scene.build(ego, list(agents), two_lane_road(), None)


BRAKING = {Maneuver.KEEP_LANE_DECELERATE, Maneuver.STOP}


def test_a_change_in_progress_is_not_braked_to_a_standstill_between_the_lanes():
    """Slower than min_lane_change_speed_mps half-way into lane 1 with lane 1 free: braking
    would leave the ego standing across both lanes (a car moves sideways only while it
    moves), so only accelerating and keeping the speed are offered; faster than that,
    braking is offered as before."""
    config = PlannerConfig()
    slow = 0.5 * config.rules.min_lane_change_speed_mps
    ev = StepModel(slow_mid_change_scene(slow), config)
    feasible = set(ev.feasible_maneuvers(ev.root_state(), SAMPLES))
    assert not feasible & BRAKING
    assert {Maneuver.KEEP_LANE_ACCELERATE, Maneuver.KEEP_LANE_SAME_SPEED} <= feasible
    assert (
        make_planner("cor_mcts", config).plan(slow_mid_change_scene(slow)).maneuver not in BRAKING
    )
    fast = StepModel(slow_mid_change_scene(2.0 * config.rules.min_lane_change_speed_mps), config)
    assert BRAKING <= set(fast.feasible_maneuvers(fast.root_state(), SAMPLES))


def test_braking_between_the_lanes_stays_possible_when_going_on_is_unsafe():
    """A standing vehicle 8 m ahead in lane 1: neither accelerating nor keeping the speed
    continues safely, so braking is offered (and the abort too)."""
    config = PlannerConfig()
    blocker = Agent(7, 8.0, LANE_WIDTH_M, 0.0)
    ev = StepModel(
        slow_mid_change_scene(0.5 * config.rules.min_lane_change_speed_mps, [blocker]), config
    )
    assert BRAKING <= set(ev.feasible_maneuvers(ev.root_state(), SAMPLES))


def test_braking_below_the_lane_change_speed_is_unrestricted_without_a_change_in_progress():
    config = PlannerConfig()
    ego = EgoState(0.0, 0.0, 0.5 * config.rules.min_lane_change_speed_mps)
    ev = StepModel(Scene.build(ego, [], two_lane_road(), None), config)
    assert BRAKING <= set(ev.feasible_maneuvers(ev.root_state(), SAMPLES))


def merge_scene(leader_speed_mps: float | None) -> Scene:
    """The ego at 8 m/s in lane 1; lane 0 has a vehicle 20 m ahead (or nothing)."""
    agents = [] if leader_speed_mps is None else [Agent(3, 20.0, 0.0, leader_speed_mps)]
    ego = EgoState(0.0, LANE_WIDTH_M, 8.0)
    return Scene.build(ego, agents, two_lane_road(left_end_m=200.0), None)


def test_a_lane_change_into_a_slower_lane_merges_behind_its_vehicle():
    ev = StepModel(merge_scene(leader_speed_mps=5.0), PlannerConfig())
    result = ev.step(ev.root_state(), Maneuver.CHANGE_LANE_RIGHT, SAMPLES)
    assert (
        result.outcome is Outcome.RUNNING
    )  # accelerating at +1 m/s^2 it would run into the vehicle
    assert result.state.speed_mps == pytest.approx(5.0)
    assert result.levels.safety > 0.5


def test_a_lane_change_into_a_free_lane_accelerates_toward_the_limit():
    config = PlannerConfig()
    ev = StepModel(merge_scene(leader_speed_mps=None), config)
    result = ev.step(ev.root_state(), Maneuver.CHANGE_LANE_RIGHT, SAMPLES)
    expected_mps = min(
        8.0 + config.maneuver.lane_change_accel_mps2 * config.maneuver.step_duration_s, 50 * KPH
    )
    assert result.state.speed_mps == pytest.approx(expected_mps)


def test_a_lane_change_into_a_faster_lane_accelerates_only_up_to_its_speed():
    ev = StepModel(merge_scene(leader_speed_mps=10.0), PlannerConfig())
    result = ev.step(ev.root_state(), Maneuver.CHANGE_LANE_RIGHT, SAMPLES)
    assert result.state.speed_mps == pytest.approx(10.0)
