"""The one lane-change gap model: its formulas, the search (gap.in_search) and the safety gate
judging alike, faster followers, vehicles alongside, the committed model of a running change."""

from __future__ import annotations

import dataclasses
import math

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
from cormcts_ros.planner.config import ConfigError, GapAcceptanceConfig
from cormcts_ros.planner.decision import Decision, ManeuverValue
from cormcts_ros.planner.gap_acceptance import needed_gap_m
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS
from cormcts_ros.planner.profiles import vehicle_config
from cormcts_ros.planner.safety_gate import check_lane_change, committed_gap_config
from cormcts_ros.planner.supervisor import TacticalSupervisor

GAP = GapAcceptanceConfig()
SEARCHING = dataclasses.replace(PlannerConfig(), gap=dataclasses.replace(GAP, in_search=True))
HIGHWAY_MPS = 25.0
LIMIT_MPS = 120.0 / 3.6
ROAD = Road((Lane(speed_limit_mps=LIMIT_MPS), Lane(speed_limit_mps=LIMIT_MPS)))
LEFT_D_M = ROAD.lane_center_d_m(1)


def highway_scene(agents, ego_speed_mps: float = HIGHWAY_MPS) -> Scene:
    """The ego in the right lane of a two-lane road; ``agents`` as (id, s, d, speed)."""
    return Scene.build(
        EgoState(0.0, 0.0, ego_speed_mps),
        [Agent(i, s, d, v) for i, s, d, v in agents],
        ROAD,
    )


def slow_leader() -> tuple:
    return (1, 40.0, 0.0, 15.0)  # a slow car ahead in the ego's lane: changing left pays


def lane_change_step(scene: Scene, config: PlannerConfig = SEARCHING) -> Outcome:
    model = StepModel(scene, config)
    return model.step(
        model.root_state(), Maneuver.CHANGE_LANE_LEFT, config.maneuver.samples_per_step
    ).outcome


def test_needed_gaps_follow_the_formulas() -> None:
    # follower 30 m/s behind an ego at 25: 2 + 30*0.8 + 5*1.0 + 25/(2*2)
    assert needed_gap_m(30.0, 25.0, 1.0, 2.0, 0.8, 2.0) == pytest.approx(37.25)
    # a slower follower only needs the time gap
    assert needed_gap_m(20.0, 25.0, 1.0, 2.0, 0.8, 2.0) == pytest.approx(18.0)
    # ego 25 m/s behind a leader at 20: 2 + 25*0.8 + 5*0.3 + 25/(2*3)
    assert needed_gap_m(25.0, 20.0, 0.3, 3.0, 0.8, 2.0) == pytest.approx(
        2.0 + 20.0 + 1.5 + 25.0 / 6.0
    )
    assert math.isinf(needed_gap_m(1e200, 0.0, 1.0, 2.0, 0.8, 2.0))  # refused, not NaN


def test_gap_config_is_validated_by_name() -> None:
    with pytest.raises(ConfigError, match="gap.follower_decel_mps2"):
        GapAcceptanceConfig(follower_decel_mps2=0.0)
    with pytest.raises(ConfigError, match="gap.time_gap_s"):
        GapAcceptanceConfig(time_gap_s=-1.0)


def test_a_faster_follower_close_behind_gets_no_lane_change() -> None:
    """+7 m/s, 10 m behind in the target lane: the planner must not count on it braking."""
    scene = highway_scene([slow_leader(), (2, -10.0, LEFT_D_M, HIGHWAY_MPS + 7.0)])
    gate = check_lane_change(scene, Maneuver.CHANGE_LANE_LEFT, SEARCHING)
    assert not gate.safe and "follower 2" in gate.reason
    assert lane_change_step(scene) is Outcome.COLLISION
    decision = make_planner("cor_mcts", SEARCHING).plan(scene)
    assert not decision.maneuver.is_lane_change
    # the same scene with the follower far enough back: the change is taken
    free = highway_scene([slow_leader(), (2, -80.0, LEFT_D_M, HIGHWAY_MPS + 7.0)])
    assert check_lane_change(free, Maneuver.CHANGE_LANE_LEFT, SEARCHING).safe
    assert make_planner("cor_mcts", SEARCHING).plan(free).maneuver is Maneuver.CHANGE_LANE_LEFT


@pytest.mark.parametrize("ds_m", [-3.0, 0.1, 0.7, 3.0])
def test_a_car_alongside_gets_no_lane_change(ds_m: float) -> None:
    scene = highway_scene([slow_leader(), (2, ds_m, LEFT_D_M, HIGHWAY_MPS - 3.0)])
    assert not check_lane_change(scene, Maneuver.CHANGE_LANE_LEFT, SEARCHING).safe
    assert lane_change_step(scene) is Outcome.COLLISION
    assert not make_planner("cor_mcts", SEARCHING).plan(scene).maneuver.is_lane_change


def test_a_car_straddling_into_the_target_lane_counts_as_in_it() -> None:
    """A vehicle whose centre is in the lane beyond but whose box reaches the target lane."""
    three = Road(ROAD.lanes + (ROAD.lanes[1],))
    straddling_d_m = three.lane_center_d_m(2) - 1.6  # 1.9 m from the target lane's centre
    scene = Scene.build(
        EgoState(0.0, 0.0, HIGHWAY_MPS), [Agent(2, 1.0, straddling_d_m, HIGHWAY_MPS)], three
    )
    assert not check_lane_change(scene, Maneuver.CHANGE_LANE_LEFT, SEARCHING).safe


GAP_CASES = [  # (target-lane vehicle s [m], its speed [m/s]) around an ego at 25 m/s
    (s_m, speed_mps)
    for s_m in (-120.0, -60.0, -35.0, -20.0, -8.0, 0.0, 8.0, 20.0, 35.0, 60.0, 120.0)
    for speed_mps in (10.0, 20.0, 25.0, 30.0, 35.0)
]


@pytest.mark.parametrize(("s_m", "speed_mps"), GAP_CASES)
def test_gate_and_search_agree_on_gap_cases(s_m: float, speed_mps: float) -> None:
    scene = highway_scene([(2, s_m, LEFT_D_M, speed_mps)])
    gate_safe = check_lane_change(scene, Maneuver.CHANGE_LANE_LEFT, SEARCHING).safe
    assert gate_safe is not lane_change_step(scene).failure


def test_the_gap_cases_include_both_verdicts() -> None:
    verdicts = {
        check_lane_change(
            highway_scene([(2, s, LEFT_D_M, v)]), Maneuver.CHANGE_LANE_LEFT, SEARCHING
        ).safe
        for s, v in GAP_CASES
    }
    assert verdicts == {True, False}


def test_without_the_rule_the_search_keeps_the_papers_semantics() -> None:
    """gap.in_search off (the paper profile): a follower overlapping behind is its problem."""
    scene = highway_scene([(2, -10.0, LEFT_D_M, HIGHWAY_MPS + 7.0)])
    assert lane_change_step(scene, PlannerConfig()) is not Outcome.COLLISION


def decision_of(chosen: Maneuver) -> Decision:
    values = tuple(  # the chosen maneuver wins clearly (beyond the lane-change margin)
        ManeuverValue(m, True, 0.5, 0.6 if m is chosen else 0.5, 2.5, 5) for m in ALL_MANEUVERS
    )
    return Decision(chosen, values, "test", 50, 3, 49, 0.001, (chosen,), "node_budget", 5.0)


def test_a_running_change_is_aborted_only_when_the_committed_model_fails() -> None:
    supervisor = TacticalSupervisor(planner_config=SEARCHING)
    start = supervisor.step(highway_scene([]), decision_of(Maneuver.CHANGE_LANE_LEFT), 0.0)
    assert start.maneuver is Maneuver.CHANGE_LANE_LEFT and supervisor.lane_change_active
    # a follower appears 25 m behind at +2 m/s: too close for a new change (needs 2 + 21.6 +
    # 2 + 1), but it can still brake for the ego (committed: 2 + 1): the change goes on
    follower = (2, -25.0 - 4.5, LEFT_D_M, HIGHWAY_MPS + 2.0)
    mid = highway_scene([follower])
    mid = dataclasses.replace(mid, ego=dataclasses.replace(mid.ego, d_m=0.5, heading_rad=0.05))
    assert not check_lane_change(mid, Maneuver.CHANGE_LANE_LEFT, SEARCHING).safe
    assert check_lane_change(
        mid, Maneuver.CHANGE_LANE_LEFT, SEARCHING, gap=committed_gap_config(GAP)
    ).safe
    assert supervisor.step(mid, decision_of(Maneuver.KEEP_LANE_SAME_SPEED), 0.1).rule == "commit"
    # a vehicle alongside in the target lane: aborted
    alongside = dataclasses.replace(highway_scene([(3, 1.0, LEFT_D_M, HIGHWAY_MPS)]), ego=mid.ego)
    assert supervisor.step(alongside, decision_of(Maneuver.KEEP_LANE_SAME_SPEED), 0.2).rule == (
        "abort"
    )


def lane_change_outcome(scene: Scene, duration_s: float, profile: str) -> Outcome:
    maneuver = dataclasses.replace(
        PlannerConfig().maneuver, lane_change_duration_s=duration_s, lane_change_profile=profile
    )
    return lane_change_step(scene, dataclasses.replace(PlannerConfig(), maneuver=maneuver))


def test_the_sweep_is_checked_at_the_executors_timing() -> None:
    """A faster car 1 m ahead in the target lane pulls away at 5 m/s. The 3 s cosine change
    reaches its lane when it is well ahead; a 1 s change (the executor's, configured) reaches
    it while the car is still beside the ego: a collision, found without the gap model."""
    scene = highway_scene([(2, 1.0, LEFT_D_M, 20.0)], ego_speed_mps=15.0)
    assert lane_change_outcome(scene, 3.0, "cosine") is Outcome.RUNNING
    assert lane_change_outcome(scene, 1.0, "cosine") is Outcome.COLLISION
    assert lane_change_outcome(scene, 1.0, "minimum_jerk") is Outcome.COLLISION


def test_the_executors_profile_sets_when_the_body_enters_the_target_lane() -> None:
    from cormcts_ros.planner.step_model import lane_change_indices

    def indices(duration_s: float, profile: str) -> tuple[int, int]:
        maneuver = dataclasses.replace(
            PlannerConfig().maneuver,
            lane_change_duration_s=duration_s,
            lane_change_profile=profile,
        )
        return lane_change_indices(ROAD, dataclasses.replace(PlannerConfig(), maneuver=maneuver))

    cosine, jerk, fast = (
        indices(3.0, "cosine"),
        indices(3.0, "minimum_jerk"),
        indices(1.0, "cosine"),
    )
    assert jerk[0] > cosine[0] and jerk[1] < cosine[1]  # enters later, has left sooner
    assert fast[0] < cosine[0] and fast[1] < cosine[1]
    with pytest.raises(ConfigError, match="maneuver.lane_change_profile"):
        dataclasses.replace(PlannerConfig().maneuver, lane_change_profile="linear")


def test_a_driver_who_stopped_to_let_the_ego_in_leaves_a_gap_the_vehicle_profile_takes() -> None:
    """Standing traffic keeps its own jam gap (2 m, IDM's s0) or a little less: the vehicle
    profile's 1 m standstill gap accepts a follower that stopped 1.9 m behind a standing ego,
    the core's 2 m refuses it and the ego would stand beside the gap it was given."""
    bumper_gap_m = 1.9
    centre_distance_m = bumper_gap_m + 4.5  # both 4.5 m long
    scene = highway_scene([(2, -centre_distance_m, LEFT_D_M, 0.0)], ego_speed_mps=0.0)
    vehicle = vehicle_config()
    assert vehicle.gap.min_gap_m < bumper_gap_m < GAP.min_gap_m
    assert check_lane_change(scene, Maneuver.CHANGE_LANE_LEFT, vehicle).safe
    assert not check_lane_change(scene, Maneuver.CHANGE_LANE_LEFT, SEARCHING).safe


def test_a_car_crossing_into_the_egos_lane_close_behind_gets_no_lane_change_toward_it() -> None:
    """1 m behind, 1.4 m off the ego lane's centre toward the target lane and moving in: its
    body is 0.5 m into the target lane, so it is a new follower there too (not only a car
    in the lane the ego leaves), and far too close for one."""
    crossing = (2, -5.5, 1.4, HIGHWAY_MPS + 3.0)
    scene = highway_scene([slow_leader(), crossing])
    gate = check_lane_change(scene, Maneuver.CHANGE_LANE_LEFT, SEARCHING)
    assert not gate.safe and "follower 2" in gate.reason
    assert lane_change_step(scene) is Outcome.COLLISION
    # ordinary lane-position noise (0.8 m off centre) keeps a car in its own lane
    noisy = highway_scene([slow_leader(), (2, -5.5, 0.8, HIGHWAY_MPS + 3.0)])
    assert check_lane_change(noisy, Maneuver.CHANGE_LANE_LEFT, SEARCHING).safe
    assert lane_change_step(noisy) is not Outcome.COLLISION
