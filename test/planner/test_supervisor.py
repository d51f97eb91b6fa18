"""Safety gate (the gap model on the scene), lane-change commitment / abort, hold, hysteresis,
stuck recovery."""

import json

import pytest

from cormcts_ros.planner import (
    Agent,
    EgoState,
    Lane,
    Maneuver,
    Mission,
    MissionKind,
    PlannerConfig,
    Road,
    Scene,
    make_planner,
)
from cormcts_ros.planner.decision import Decision, ManeuverValue
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS
from cormcts_ros.planner.safety_gate import check_lane_change
from cormcts_ros.planner.search.tree import tree_to_dict
from cormcts_ros.planner.supervisor import SupervisorConfig, TacticalSupervisor
from support.scenes import lead, nominal_scene, scene, two_lane_road

CORE = PlannerConfig()


def test_gate_checks_leader_and_follower_in_the_target_lane():
    left = two_lane_road().lane_center_d_m(1)
    ok = scene([Agent(2, 80.0, left, 10.0), Agent(3, -60.0, left, 5.0)], ego_speed_mps=8.0)
    assert check_lane_change(ok, Maneuver.CHANGE_LANE_LEFT, CORE).safe
    close_follower = scene([Agent(3, -8.0, left, 12.0)], ego_speed_mps=8.0)
    result = check_lane_change(close_follower, Maneuver.CHANGE_LANE_LEFT, CORE)
    assert not result.safe and "follower 3" in result.reason
    assert result.follower_gap_m == pytest.approx(8.0 - 4.5)
    close_leader = scene([Agent(2, 10.0, left, 2.0)], ego_speed_mps=8.0)
    assert "leader 2" in check_lane_change(close_leader, Maneuver.CHANGE_LANE_LEFT, CORE).reason
    assert not check_lane_change(scene(), Maneuver.CHANGE_LANE_RIGHT, CORE).safe  # no such lane


def fake_decision(chosen, means=None, feasible=None):
    """A decision for ``chosen``; a chosen lane change wins by 0.1 U/m unless ``means`` say."""
    means = dict(means or {})
    if chosen.is_lane_change:
        means.setdefault(chosen, 0.6)
    feasible = (
        feasible if feasible is not None else set(ALL_MANEUVERS) - {Maneuver.CHANGE_LANE_RIGHT}
    )
    values = tuple(
        ManeuverValue(
            m,
            m in feasible,
            means.get(m, 0.5),
            means.get(m, 0.5),
            means.get(m, 0.5) * 5,
            5 if m in feasible else 0,
        )
        for m in ALL_MANEUVERS
    )
    return Decision(chosen, values, "test", 50, 3, 49, 0.001, (chosen,), "node_budget", 5.0)


def ego_scene(d_m, agents=(), speed=8.0):
    return Scene.build(EgoState(0.0, d_m, speed), list(agents), two_lane_road())


def test_unsafe_lane_change_is_replaced_by_the_best_safe_maneuver():
    sup = TacticalSupervisor()
    left = two_lane_road().lane_center_d_m(1)
    sc = ego_scene(0.0, [Agent(3, -6.0, left, 12.0)])
    means = {
        Maneuver.CHANGE_LANE_LEFT: 0.8,
        Maneuver.KEEP_LANE_SAME_SPEED: 0.6,
        Maneuver.KEEP_LANE_DECELERATE: 0.55,
    }
    out = sup.step(sc, fake_decision(Maneuver.CHANGE_LANE_LEFT, means), 0.0)
    assert out.maneuver is Maneuver.KEEP_LANE_SAME_SPEED and out.rule == "gate"
    assert "follower 3" in out.reason and not out.gate.safe


def test_lane_change_is_committed_then_held_back():
    sup = TacticalSupervisor(SupervisorConfig(lane_change_hold_s=3.0, return_hold_s=0.0))
    means = {Maneuver.CHANGE_LANE_LEFT: 0.8}
    out = sup.step(ego_scene(0.0), fake_decision(Maneuver.CHANGE_LANE_LEFT, means), 0.0)
    assert out.maneuver is Maneuver.CHANGE_LANE_LEFT and out.rule == "planner"
    # mid-change the planner picks a keep-lane maneuver: it passes (it continues the change)
    out = sup.step(ego_scene(1.0), fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 1.0)
    assert (
        out.maneuver is Maneuver.KEEP_LANE_SAME_SPEED
        and out.rule == "commit"
        and out.lane_change_active
    )
    # ... and its opposite change becomes its best keep-lane maneuver: no flip back
    means = {Maneuver.CHANGE_LANE_RIGHT: 0.9, Maneuver.KEEP_LANE_DECELERATE: 0.7}
    out = sup.step(
        ego_scene(1.2), fake_decision(Maneuver.CHANGE_LANE_RIGHT, means, set(ALL_MANEUVERS)), 1.2
    )
    assert (
        out.maneuver is Maneuver.KEEP_LANE_DECELERATE
        and out.rule == "commit"
        and out.lane_change_active
    )
    # arrived in the left lane at t = 3 s: done; a new change at t = 4 s is held back
    sup.step(ego_scene(3.5), fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 3.0)
    assert not sup.lane_change_active
    out = sup.step(
        ego_scene(3.5), fake_decision(Maneuver.CHANGE_LANE_RIGHT, feasible=set(ALL_MANEUVERS)), 4.0
    )
    assert out.maneuver is not Maneuver.CHANGE_LANE_RIGHT and out.rule == "hold"
    out = sup.step(
        ego_scene(3.5), fake_decision(Maneuver.CHANGE_LANE_RIGHT, feasible=set(ALL_MANEUVERS)), 6.5
    )
    assert out.maneuver is Maneuver.CHANGE_LANE_RIGHT


def test_running_lane_change_is_aborted_when_the_gap_closes_before_the_boundary():
    sup = TacticalSupervisor()
    sup.step(
        ego_scene(0.0),
        fake_decision(Maneuver.CHANGE_LANE_LEFT, {Maneuver.CHANGE_LANE_LEFT: 0.8}),
        0.0,
    )
    left = two_lane_road().lane_center_d_m(1)
    fast_follower = Agent(9, -5.0, left, 15.0)
    out = sup.step(ego_scene(0.8, [fast_follower]), fake_decision(Maneuver.CHANGE_LANE_LEFT), 0.5)
    assert (
        out.maneuver is Maneuver.CHANGE_LANE_RIGHT
        and out.rule == "abort"
        and "follower 9" in out.reason
    )
    out = sup.step(ego_scene(0.5, [fast_follower]), fake_decision(Maneuver.CHANGE_LANE_LEFT), 1.0)
    assert out.maneuver is Maneuver.CHANGE_LANE_RIGHT  # keeps returning until back in its lane
    out = sup.step(
        ego_scene(0.05, [fast_follower]), fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 1.5
    )
    assert not sup.lane_change_active


def test_braking_during_a_committed_lane_change_is_passed_on():
    """The planner brakes half-way through a change: the supervisor must not replace the
    braking by the lane change (which executors run at the lane change's acceleration)."""
    sup = TacticalSupervisor()
    sup.step(
        ego_scene(0.0),
        fake_decision(Maneuver.CHANGE_LANE_LEFT, {Maneuver.CHANGE_LANE_LEFT: 0.8}),
        0.0,
    )
    for maneuver in (Maneuver.KEEP_LANE_DECELERATE, Maneuver.STOP):
        out = sup.step(ego_scene(1.5), fake_decision(maneuver), 1.0)
        assert out.maneuver is maneuver and out.lane_change_active


def test_an_abort_the_executor_did_not_carry_out_ends_in_the_target_lane():
    """Aborted, but the ego arrives in the target lane (an executor that completes every
    started change): the change is over and no new change back is commanded (hold)."""
    sup = TacticalSupervisor()
    left = two_lane_road().lane_center_d_m(1)
    sup.step(
        ego_scene(0.0),
        fake_decision(Maneuver.CHANGE_LANE_LEFT, {Maneuver.CHANGE_LANE_LEFT: 0.8}),
        0.0,
    )
    fast_follower = Agent(9, -8.0, left, 16.0)
    out = sup.step(
        ego_scene(0.5, [fast_follower]), fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 0.5
    )
    assert out.rule == "abort"
    out = sup.step(ego_scene(left), fake_decision(Maneuver.STOP, feasible=set(ALL_MANEUVERS)), 3.0)
    assert not sup.lane_change_active and out.maneuver is Maneuver.STOP


def test_past_the_boundary_a_lane_change_is_completed_not_aborted():
    sup = TacticalSupervisor()
    sup.step(
        ego_scene(0.0),
        fake_decision(Maneuver.CHANGE_LANE_LEFT, {Maneuver.CHANGE_LANE_LEFT: 0.8}),
        0.0,
    )
    left = two_lane_road().lane_center_d_m(1)
    out = sup.step(
        ego_scene(2.5, [Agent(9, -5.0, left, 15.0)]), fake_decision(Maneuver.CHANGE_LANE_LEFT), 1.5
    )
    assert out.maneuver is Maneuver.CHANGE_LANE_LEFT and out.rule == "commit"


def test_hysteresis_keeps_the_previous_maneuver_on_small_differences():
    sup = TacticalSupervisor(SupervisorConfig(hysteresis=0.02))
    sup.step(ego_scene(0.0), fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 0.0)
    slight = {Maneuver.KEEP_LANE_ACCELERATE: 0.51, Maneuver.KEEP_LANE_SAME_SPEED: 0.5}
    out = sup.step(ego_scene(0.0), fake_decision(Maneuver.KEEP_LANE_ACCELERATE, slight), 0.1)
    assert out.maneuver is Maneuver.KEEP_LANE_SAME_SPEED and out.rule == "hysteresis"
    clear = {Maneuver.KEEP_LANE_ACCELERATE: 0.6, Maneuver.KEEP_LANE_SAME_SPEED: 0.5}
    out = sup.step(ego_scene(0.0), fake_decision(Maneuver.KEEP_LANE_ACCELERATE, clear), 0.2)
    assert out.maneuver is Maneuver.KEEP_LANE_ACCELERATE and out.rule == "planner"


def test_hysteresis_never_holds_back_harder_braking():
    """Regression (closed loop, lane_end seed 3570508861): SAME_SPEED held over a slightly
    better DECELERATE delayed the braking and the ego ran into the vehicle ahead."""
    sup = TacticalSupervisor(SupervisorConfig(hysteresis=0.02))
    sup.step(ego_scene(0.0), fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 0.0)
    slight = {Maneuver.KEEP_LANE_DECELERATE: 0.51, Maneuver.KEEP_LANE_SAME_SPEED: 0.5}
    out = sup.step(ego_scene(0.0), fake_decision(Maneuver.KEEP_LANE_DECELERATE, slight), 0.1)
    assert out.maneuver is Maneuver.KEEP_LANE_DECELERATE and out.rule == "planner"
    # the other way round (easing off the brake) is still held on small differences
    easing = {Maneuver.KEEP_LANE_DECELERATE: 0.5, Maneuver.KEEP_LANE_SAME_SPEED: 0.51}
    out = sup.step(ego_scene(0.0), fake_decision(Maneuver.KEEP_LANE_SAME_SPEED, easing), 0.2)
    assert out.maneuver is Maneuver.KEEP_LANE_DECELERATE and out.rule == "hysteresis"


def test_hysteresis_never_keeps_a_standing_ego_standing():
    """Regression (closed loop, forced_merge_queue episode 2): standing beside a queue, the
    planner's "drive off" and "stand" alternated on near-equal values and the held "stand"
    kept the ego standing until the episode was stuck."""
    sup = TacticalSupervisor(SupervisorConfig(hysteresis=0.02))
    standing = ego_scene(0.0, speed=0.0)
    sup.step(standing, fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 0.0)
    slight = {Maneuver.KEEP_LANE_ACCELERATE: 0.51, Maneuver.KEEP_LANE_SAME_SPEED: 0.5}
    out = sup.step(standing, fake_decision(Maneuver.KEEP_LANE_ACCELERATE, slight), 0.1)
    assert out.maneuver is Maneuver.KEEP_LANE_ACCELERATE and out.rule == "planner"
    # moving, the same values are held
    sup.step(ego_scene(0.0), fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 0.2)
    out = sup.step(ego_scene(0.0), fake_decision(Maneuver.KEEP_LANE_ACCELERATE, slight), 0.3)
    assert out.rule == "hysteresis"


def test_stuck_at_a_lane_end_recovers_into_a_safe_gap():
    road = Road((Lane(), Lane(end_s_m=15.0)))
    sup = TacticalSupervisor(SupervisorConfig(stuck_time_s=5.0))
    stopped = Scene.build(EgoState(0.0, road.lane_center_d_m(1), 0.0), [], road)
    out = sup.step(
        stopped, fake_decision(Maneuver.KEEP_LANE_SAME_SPEED, feasible=set(ALL_MANEUVERS)), 0.0
    )
    assert out.maneuver is Maneuver.KEEP_LANE_SAME_SPEED and not out.stuck
    out = sup.step(
        stopped, fake_decision(Maneuver.KEEP_LANE_SAME_SPEED, feasible=set(ALL_MANEUVERS)), 5.5
    )
    assert out.stuck and out.rule == "recovery" and out.maneuver is Maneuver.CHANGE_LANE_RIGHT
    blocked = Scene.build(
        EgoState(0.0, road.lane_center_d_m(1), 0.0), [Agent(4, 1.0, 0.0, 0.0)], road
    )
    sup2 = TacticalSupervisor(SupervisorConfig(stuck_time_s=0.0))
    out = sup2.step(
        blocked, fake_decision(Maneuver.KEEP_LANE_SAME_SPEED, feasible=set(ALL_MANEUVERS)), 0.0
    )
    assert out.stuck and out.maneuver is Maneuver.KEEP_LANE_SAME_SPEED  # no safe gap: wait


def test_no_lane_change_close_to_the_stop_line():
    sc = nominal_scene("intersection_left_turn")
    near = Scene.build(EgoState(90.0, sc.ego.d_m, 5.0), [], sc.road, sc.mission)
    decision = make_planner("cor_mcts").plan(near)
    assert not decision.value_of(Maneuver.CHANGE_LANE_RIGHT).feasible


def test_tree_dump_is_plain_data():
    planner = make_planner("cor_mcts", PlannerConfig())
    decision = planner.plan(scene([lead()]))
    tree = tree_to_dict(planner.last_root)
    text = json.dumps(tree)  # JSON-serialisable
    assert tree["maneuver"] == "ROOT" and tree["m"] > 0
    assert {c["maneuver"] for c in tree["children"]} == {
        v.maneuver.name for v in decision.values if v.visits
    }
    assert 1 < text.count('"maneuver"') <= decision.nodes  # pruned nodes are not in the tree
    shallow = tree_to_dict(planner.last_root, max_depth=1)
    assert all("children" not in c for c in shallow["children"])


def test_a_lane_change_continued_onto_a_road_without_its_origin_lane_does_not_raise() -> None:
    """Regression (hypothesis): the origin lane's centre was looked up on a road without it."""
    sup = TacticalSupervisor()
    left = ego_scene(3.5)
    started = sup.step(
        left, fake_decision(Maneuver.CHANGE_LANE_RIGHT, feasible=set(ALL_MANEUVERS)), 0.0
    )
    assert started.maneuver is Maneuver.CHANGE_LANE_RIGHT and sup.lane_change_active
    one_lane = Scene.build(EgoState(5.0, 1.0, 8.0), [], Road((Lane(3.5, 50 / 3.6),)))
    out = sup.step(one_lane, fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 0.2)  # must not raise
    assert isinstance(out.maneuver, Maneuver)


def test_a_lane_change_must_win_by_the_margin() -> None:
    """Near-equal values (the planner's estimates differ by their noise) do not make the ego
    weave: the best keep-lane maneuver is kept; a clear gain passes."""
    near = fake_decision(
        Maneuver.CHANGE_LANE_LEFT,
        means={Maneuver.CHANGE_LANE_LEFT: 0.51, Maneuver.KEEP_LANE_SAME_SPEED: 0.5},
    )
    out = TacticalSupervisor().step(ego_scene(0.0), near, 0.0)
    assert out.rule == "margin" and not out.maneuver.is_lane_change
    assert out.maneuver is Maneuver.KEEP_LANE_ACCELERATE or out.maneuver is (
        Maneuver.KEEP_LANE_SAME_SPEED
    )
    clear = fake_decision(Maneuver.CHANGE_LANE_LEFT, means={Maneuver.CHANGE_LANE_LEFT: 0.6})
    assert TacticalSupervisor().step(ego_scene(0.0), clear, 0.0).maneuver is (
        Maneuver.CHANGE_LANE_LEFT
    )
    off = TacticalSupervisor(SupervisorConfig(lane_change_margin=0.0))
    assert off.step(ego_scene(0.0), near, 0.0).maneuver is Maneuver.CHANGE_LANE_LEFT


def changed_left_at_zero(config: SupervisorConfig, road: Road | None = None) -> TacticalSupervisor:
    """A supervisor that commanded a change to the left at t = 0, done at t = 3 s."""
    road = road or two_lane_road()
    sup = TacticalSupervisor(config)
    means = {Maneuver.CHANGE_LANE_LEFT: 0.8}
    at = Scene.build(EgoState(0.0, 0.0, 8.0), [], road)
    assert sup.step(at, fake_decision(Maneuver.CHANGE_LANE_LEFT, means), 0.0).rule == "planner"
    done = Scene.build(EgoState(24.0, road.lane_center_d_m(1), 8.0), [], road)
    sup.step(done, fake_decision(Maneuver.KEEP_LANE_SAME_SPEED), 3.0)
    assert not sup.lane_change_active
    return sup


def back_right(sup: TacticalSupervisor, now_s: float, road: Road | None = None, mission=None):
    road = road or two_lane_road()
    left = Scene.build(EgoState(8.0 * now_s, road.lane_center_d_m(1), 8.0), [], road, mission)
    decision = fake_decision(Maneuver.CHANGE_LANE_RIGHT, feasible=set(ALL_MANEUVERS))
    return sup.step(left, decision, now_s)


def test_no_change_back_within_the_return_hold_of_the_last_start() -> None:
    """A -> B -> A within 10 s counts as a reversal: the return waits for return_hold_s."""
    config = SupervisorConfig(lane_change_hold_s=3.0, return_hold_s=10.5)
    sup = changed_left_at_zero(config)
    out = back_right(sup, 6.5)
    assert not out.maneuver.is_lane_change and out.rule == "return_hold"
    assert "4.0 s" in out.reason
    assert back_right(sup, 10.6).maneuver is Maneuver.CHANGE_LANE_RIGHT
    # off: the post-change hold alone
    off = changed_left_at_zero(SupervisorConfig(lane_change_hold_s=3.0, return_hold_s=0.0))
    assert back_right(off, 6.5).maneuver is Maneuver.CHANGE_LANE_RIGHT


def test_the_return_hold_yields_to_a_lane_end_and_to_a_closing_mission_window() -> None:
    config = SupervisorConfig(lane_change_hold_s=3.0, return_hold_s=10.5)
    ending = two_lane_road(left_end_m=120.0)  # 52 m + 4 s x 8 m/s + 50 m reach past it
    sup = changed_left_at_zero(config, ending)
    assert back_right(sup, 6.5, ending).maneuver is Maneuver.CHANGE_LANE_RIGHT
    exit_lane_0 = Mission(MissionKind.TAKE_EXIT, 0, 100.0, 130.0)
    sup = changed_left_at_zero(config)
    assert back_right(sup, 6.5, mission=exit_lane_0).maneuver is Maneuver.CHANGE_LANE_RIGHT
    far_exit = Mission(MissionKind.TAKE_EXIT, 0, 400.0, 460.0)
    sup = changed_left_at_zero(config)
    assert back_right(sup, 6.5, mission=far_exit).rule == "return_hold"


def test_the_holds_end_when_the_clock_goes_back() -> None:
    """A time jump back (a replayed log, a simulator reset) must not hold lane changes for
    the length of the jump."""
    sup = changed_left_at_zero(SupervisorConfig(lane_change_hold_s=3.0, return_hold_s=10.5))
    assert back_right(sup, -30.0).maneuver is Maneuver.CHANGE_LANE_RIGHT
