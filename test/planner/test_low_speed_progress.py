"""Progress from low speed: driving up to a queue far ahead, pulling out from a standstill
(docs/profit_model.md, "Speed"; docs/planner.md, "Rules")."""

import pytest

from cormcts_ros.planner import (
    Agent,
    EgoState,
    Lane,
    Maneuver,
    Outcome,
    PlannerConfig,
    Road,
    Scene,
    StepModel,
    make_planner,
)
from cormcts_ros.planner.profiles import SPEED_CLOSING_TIME_S, vehicle_config
from support.scenes import two_lane_road

SAMPLES = PlannerConfig().maneuver.samples_per_step
LIMIT_MPS = 25.0  # [m/s] a fast road, where a crawl is a small fraction of the limit
NODE_BOUND_S = 1.0  # [s] a deadline the node budget always meets first (repeatable under load)


def queue_far_ahead_scene(gap_m: float) -> Scene:
    """The ego crawling at 0.5 m/s on a one-lane road; a standing vehicle ``gap_m`` ahead."""
    road = Road((Lane(speed_limit_mps=LIMIT_MPS),))
    return Scene.build(EgoState(0.0, 0.0, 0.5), [Agent(1, gap_m, 0.0, 0.0)], road, None)


def speed_levels(scene: Scene, config: PlannerConfig) -> dict[Maneuver, float]:
    model = StepModel(scene, config)
    root = model.root_state()
    return {
        m: model.step(root, m, SAMPLES).levels.speed
        for m in (Maneuver.KEEP_LANE_ACCELERATE, Maneuver.KEEP_LANE_SAME_SPEED)
    }


def test_a_queue_far_ahead_leaves_the_distance_up_to_it_worth_driving():
    """140 m behind a standing queue, accelerating is progress for the vehicle profile (the
    free gap closed over the closing time), while the paper profile's cap (the leader's
    speed, 0) makes any speed worthless."""
    scene = queue_far_ahead_scene(140.0)
    vehicle = speed_levels(scene, vehicle_config())
    assert vehicle[Maneuver.KEEP_LANE_ACCELERATE] > 3.0 * vehicle[Maneuver.KEEP_LANE_SAME_SPEED]
    paper = speed_levels(scene, PlannerConfig())
    assert paper[Maneuver.KEEP_LANE_ACCELERATE] == 0.0
    assert paper[Maneuver.KEEP_LANE_SAME_SPEED] == 0.0
    assert (
        make_planner("cor_mcts", vehicle_config()).plan(scene, time_budget_s=NODE_BOUND_S).maneuver
        is Maneuver.KEEP_LANE_ACCELERATE
    )


def test_the_credited_speed_falls_as_the_ego_closes_in():
    """The cap is the leader's speed plus the free gap over the closing time, so it shrinks
    to the leader's speed at the needed gap: nothing is gained by closing in further."""
    config = vehicle_config()
    far = speed_levels(queue_far_ahead_scene(140.0), config)[Maneuver.KEEP_LANE_ACCELERATE]
    near = speed_levels(queue_far_ahead_scene(30.0), config)[Maneuver.KEEP_LANE_ACCELERATE]
    assert near < far
    assert SPEED_CLOSING_TIME_S > 0.0
    assert near * LIMIT_MPS <= 30.0 / SPEED_CLOSING_TIME_S + 1e-9


def stalled_ahead_scene(ego_speed_mps: float) -> Scene:
    """The ego in lane 0 at ``ego_speed_mps``, a stalled car 12 m ahead; lane 1 is free."""
    ego = EgoState(0.0, 0.0, ego_speed_mps)
    return Scene.build(ego, [Agent(1, 12.0, 0.0, 0.0)], two_lane_road(), None)


def test_the_vehicle_profile_pulls_out_from_behind_a_stalled_car_from_a_standstill():
    scene = stalled_ahead_scene(0.0)
    vehicle = StepModel(scene, vehicle_config())
    assert Maneuver.CHANGE_LANE_LEFT in vehicle.feasible_maneuvers(vehicle.root_state(), SAMPLES)
    result = vehicle.step(vehicle.root_state(), Maneuver.CHANGE_LANE_LEFT, SAMPLES)
    assert result.outcome is Outcome.RUNNING
    assert result.state.speed_mps > 0.0
    assert (
        make_planner("cor_mcts", vehicle_config()).plan(scene, time_budget_s=NODE_BOUND_S).maneuver
        is Maneuver.CHANGE_LANE_LEFT
    )


@pytest.mark.parametrize("speed_mps", [0.0, 1.0])
def test_the_paper_profile_starts_no_lane_change_below_its_floor(speed_mps):
    config = PlannerConfig()
    assert speed_mps < config.rules.min_lane_change_start_speed_mps
    paper = StepModel(stalled_ahead_scene(speed_mps), config)
    assert Maneuver.CHANGE_LANE_LEFT not in paper.feasible_maneuvers(paper.root_state(), SAMPLES)
