"""Tree reuse across cycles (core reuse.*): anchoring, matching, re-rooting, dropping."""

from __future__ import annotations

import dataclasses

import pytest

from cormcts_ros.planner import (
    Agent,
    Maneuver,
    ManeuverConfig,
    PlannerConfig,
    make_planner,
)
from cormcts_ros.planner.search.reuse import (
    continuation_maneuver,
    detach_subtree,
    recompute_closed,
)
from cormcts_ros.planner.search.tree import TreeNode
from cormcts_ros.planner.step_model import Outcome, StepModel
from support.reuse import CYCLE_S, STEP_S, planner, reuse_config, scene_as_predicted
from support.scenes import lead, nominal_scene, scene


def test_disabled_by_default_keeps_nothing() -> None:
    p = make_planner("cor_mcts", PlannerConfig())
    s = nominal_scene("lane_end")
    first, second = p.plan(s, now_s=0.0), p.plan(s, now_s=0.2)
    assert p.kept_tree is None and "tree_reuse" not in first.extra
    assert first.maneuver == second.maneuver and first.values == second.values


def test_a_matching_world_continues_the_step_and_grows_the_tree() -> None:
    p = planner()
    base = nominal_scene("lane_end")
    first = p.plan(base, now_s=0.0)
    assert first.extra["tree_reuse"] == "rebuilt" and p.kept_tree is not None
    kept = p.kept_tree.tree_nodes
    sizes = []
    for k in range(1, 4):
        d = p.plan(scene_as_predicted(p, base, k * CYCLE_S), now_s=k * CYCLE_S)
        assert d.extra["tree_reuse"] == "continued", d.extra
        assert d.maneuver == first.maneuver
        sizes.append(d.nodes)
    # each cycle adds node_budget - 1 evaluations to the same subtree
    assert sizes[0] == kept + 49 and sizes[1] == sizes[0] + 49 and sizes[2] == sizes[1] + 49


def test_at_the_step_boundary_the_kept_subtree_becomes_the_root() -> None:
    p = planner()
    base = nominal_scene("open_road")
    p.plan(base, now_s=0.0)
    now = 0.0
    while now + CYCLE_S < STEP_S - 1e-9:
        now += CYCLE_S
        p.plan(scene_as_predicted(p, base, now), now_s=now)
    pending = p.kept_tree.pending_root
    best = max(pending.children, key=p._score)
    d = p.plan(scene_as_predicted(p, base, STEP_S), now_s=STEP_S)
    assert d.extra["tree_reuse"] == "advanced"
    assert d.extra["reused_nodes"] > 500  # the decision rests on everything grown during the step
    assert d.maneuver in {c.maneuver for c in pending.children}
    assert p.kept_tree.start_time_s == pytest.approx(STEP_S)  # anchored in time, not at "now"
    assert sum(v.visits for v in d.values) >= best.visits


@pytest.mark.parametrize(
    "disturb, reason",
    [
        ({"ego_shift_m": 3.0}, "ego left its predicted motion"),
        ({"drop_agent": 1}, "agent 1 vanished"),
        ({"extra_agent": Agent(99, 40.0, 3.5, 5.0)}, "agent 99 appeared"),
    ],
)
def test_a_world_that_differs_from_the_prediction_rebuilds(disturb: dict, reason: str) -> None:
    p = planner()
    base = scene([lead()])
    p.plan(base, now_s=0.0)
    d = p.plan(scene_as_predicted(p, base, CYCLE_S, **disturb), now_s=CYCLE_S)
    assert d.extra["tree_reuse"] == "rebuilt"
    assert d.extra["tree_reuse_reason"] == reason
    assert d.nodes == 50  # a fresh tree


def test_an_unclear_choice_is_not_committed_to() -> None:
    p = planner(commit_share=1.0)  # no 50-node tree puts every root visit on one child
    base = nominal_scene("lane_end")
    assert p.plan(base, now_s=0.0).extra["tree_reuse"] == "rebuilt" and p.kept_tree is None
    assert (
        p.plan(base, now_s=CYCLE_S)
        .extra["tree_reuse_reason"]
        .startswith("choice not clear enough")
    )


def test_time_jumps_and_missing_stamps_rebuild() -> None:
    p = planner()
    base = scene([lead()])
    p.plan(base, now_s=10.0)
    assert p.plan(base, now_s=9.0).extra["tree_reuse_reason"] == "time went backwards"
    p.plan(base, now_s=0.0)
    assert p.plan(base, now_s=STEP_S + 1.0).extra["tree_reuse_reason"] == "step boundary missed"
    p.plan(base, now_s=0.0)
    assert p.plan(base).extra["tree_reuse_reason"] == "no time stamp"


def test_a_different_executed_maneuver_drops_the_tree() -> None:
    p = planner()
    base = scene([lead()])
    first = p.plan(base, now_s=0.0)
    p.note_executed(first.maneuver)
    assert p.kept_tree is not None
    other = Maneuver.STOP if first.maneuver is not Maneuver.STOP else Maneuver.KEEP_LANE_SAME_SPEED
    p.note_executed(other)
    assert p.kept_tree is None
    d = p.plan(base, now_s=CYCLE_S)
    assert (
        d.extra["tree_reuse"] == "rebuilt"
        and "executed instead of" in d.extra["tree_reuse_reason"]
    )


def test_same_inputs_give_the_same_decisions() -> None:
    base = nominal_scene("exit")

    def run() -> list[tuple]:
        p = planner()
        out = [p.plan(base, now_s=0.0)]
        for k in range(1, 30):
            out.append(p.plan(scene_as_predicted(p, base, k * CYCLE_S), now_s=k * CYCLE_S))
        return [(d.maneuver, d.nodes, d.extra["tree_reuse"], d.values) for d in out]

    assert run() == run()


def test_a_finished_lane_change_continues_in_its_new_lane() -> None:
    base = nominal_scene("open_road")  # free left lane: the change accelerates toward the limit
    model = StepModel(base, PlannerConfig())
    start = model.root_state()
    late = ManeuverConfig().lane_change_duration_s + 0.1
    assert (
        continuation_maneuver(model, start, Maneuver.CHANGE_LANE_LEFT, 0.5)
        is Maneuver.CHANGE_LANE_LEFT
    )
    assert (
        continuation_maneuver(model, start, Maneuver.CHANGE_LANE_LEFT, late)
        is Maneuver.KEEP_LANE_ACCELERATE
    )
    at_limit = dataclasses.replace(start, speed_mps=base.road.speed_limit_mps(1))
    assert (
        continuation_maneuver(model, at_limit, Maneuver.CHANGE_LANE_LEFT, late)
        is Maneuver.KEEP_LANE_SAME_SPEED
    )
    assert continuation_maneuver(model, start, Maneuver.STOP, late) is Maneuver.STOP


def test_a_step_that_ends_standing_is_not_committed_to() -> None:
    config = reuse_config()
    config = dataclasses.replace(
        config, reuse=dataclasses.replace(config.reuse, min_commit_speed_mps=100.0)
    )
    p = make_planner("cor_mcts", config)
    p.plan(nominal_scene("open_road"), now_s=0.0)
    assert p.kept_tree is None
    assert (
        p.plan(nominal_scene("open_road"), now_s=CYCLE_S)
        .extra["tree_reuse_reason"]
        .startswith("the chosen step ends standing")
    )


def _node(
    parent: TreeNode | None, maneuver: Maneuver | None, outcome: Outcome = Outcome.RUNNING
) -> TreeNode:
    root = nominal_scene("open_road")
    state = StepModel(root, PlannerConfig()).root_state()
    node = TreeNode(maneuver, parent, state, 0.5, None, outcome)
    if parent is not None:
        parent.children.append(node)
    return node


def test_detaching_rolls_the_horizon_and_reopens_only_depth_leaves() -> None:
    max_depth = 3
    root = _node(None, None)
    chosen = _node(root, Maneuver.KEEP_LANE_SAME_SPEED)
    depth_leaf = _node(_node(chosen, Maneuver.KEEP_LANE_ACCELERATE), Maneuver.KEEP_LANE_ACCELERATE)
    dead_end = _node(chosen, Maneuver.STOP)
    done = _node(chosen, Maneuver.CHANGE_LANE_LEFT, Outcome.MISSION_DONE)
    for n in (chosen, depth_leaf.parent, dead_end, depth_leaf, done):
        n.untried = []
    dead_end.failed = [Maneuver.KEEP_LANE_SAME_SPEED]
    assert depth_leaf.depth == max_depth

    nodes = detach_subtree(chosen, lambda n: not n.outcome.terminal and n.depth < max_depth)
    recompute_closed(nodes)
    assert chosen.parent is None and chosen.depth == 0 and depth_leaf.depth == max_depth - 1
    assert depth_leaf.untried is None and not depth_leaf.closed  # one more level fits now
    assert dead_end.untried == [] and dead_end.closed  # still a dead end
    assert done.untried == [] and done.closed  # terminal stays terminal
    assert not chosen.closed  # it has an open descendant
