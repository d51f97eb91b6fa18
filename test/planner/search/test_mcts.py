"""COR-MCTS: UCB and backup arithmetic, expansion bias, budgets, determinism, pruning."""

import dataclasses
import math
from collections import Counter

import numpy as np
import pytest

from cormcts_ros.planner import (
    EgoNodeState,
    Maneuver,
    Outcome,
    PlannerConfig,
    make_planner,
    step_model,
)
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS, KEEP_LANE_MANEUVERS
from cormcts_ros.planner.search.tree import (
    TreeNode,
    ValueBounds,
    backpropagate,
    backpropagate_horizon_return,
    backpropagate_max_return,
    backpropagate_mixed_return,
    discounted_weight,
    draw_maneuver,
    select_child,
    ucb,
)
from support.scenes import lead, nominal_scene, scene

STATE = EgoNodeState(0.0, 0.0, 0, 5.0, 0.0, 0)


def node(parent=None, value=0.0, maneuver=Maneuver.KEEP_LANE_SAME_SPEED, outcome=Outcome.RUNNING):
    n = TreeNode(maneuver if parent is not None else None, parent, STATE, value, None, outcome)
    if parent is not None:
        parent.children.append(n)
    return n


def config(**search):
    cfg = PlannerConfig()
    return dataclasses.replace(cfg, search=dataclasses.replace(cfg.search, **search))


def test_ucb_formula():
    parent = node()
    child = node(parent)
    child.accumulated, child.visits = 3.0, 4
    assert ucb(child, 10, math.sqrt(2)) == pytest.approx(
        0.75 + math.sqrt(2) * math.sqrt(math.log(10) / 4)
    )
    child.visits = 0
    assert ucb(child, 10, math.sqrt(2)) == math.inf


def test_select_child_prefers_unvisited_then_ucb_and_skips_closed():
    parent = node()
    a, b, c = node(parent), node(parent), node(parent)
    parent.visits = 10
    a.accumulated, a.visits = 4.0, 5  # mean 0.8
    b.accumulated, b.visits = 1.0, 5  # mean 0.2
    c.visits = 0
    assert select_child(parent, math.sqrt(2), None) is c
    c.closed = True
    assert select_child(parent, math.sqrt(2), None) is a
    a.closed = True
    assert select_child(parent, math.sqrt(2), None) is b
    b.closed = True
    assert select_child(parent, math.sqrt(2), None) is None


def test_normalised_ucb_uses_the_tree_value_range():
    bounds = ValueBounds()
    parent = node()
    a, b = node(parent), node(parent)
    parent.visits = 20
    a.accumulated, a.visits = 5.2, 10  # 0.52
    b.accumulated, b.visits = 5.0, 10  # 0.50
    bounds.update_path(a)
    bounds.update_path(b)
    assert bounds.normalize(0.52) == pytest.approx(1.0) and bounds.normalize(
        0.50
    ) == pytest.approx(0.0)
    assert select_child(parent, 0.1, bounds) is a


def test_paper_backpropagation_discounts_by_distance_from_the_leaf():
    root = node()
    a = node(root)
    b = node(a)
    backpropagate(b, 0.5, 0.9)
    assert (b.accumulated, a.accumulated, root.accumulated) == pytest.approx((0.5, 0.45, 0.405))
    assert (b.visits, a.visits, root.visits) == (1, 1, 1)
    backpropagate(a, 0.8, 0.9)
    assert (
        a.accumulated == pytest.approx(1.25)
        and a.visits == 2
        and root.accumulated == pytest.approx(1.125)
    )


def test_horizon_return_backup_arithmetic():
    root = node()
    a = node(root, value=0.8)
    b = node(a, value=0.5)
    backpropagate_horizon_return(b, 0.9, horizon_depth=3)
    leaf_raw = 0.5 + 0.9 * 0.5 * discounted_weight(
        1, 0.9
    )  # leaf value held for the remaining level
    assert b.accumulated == pytest.approx(leaf_raw / discounted_weight(2, 0.9))
    assert a.accumulated == pytest.approx((0.8 + 0.9 * leaf_raw) / discounted_weight(3, 0.9))
    assert root.visits == 1 and root.accumulated == 0.0
    failed = node(a, value=0.0, outcome=Outcome.COLLISION)
    backpropagate_horizon_return(failed, 0.9, horizon_depth=3)
    assert failed.accumulated == 0.0


def test_max_return_backup_keeps_the_best_child():
    root = node()
    a = node(root, value=0.8)
    good, bad = node(a, value=0.9), node(a, value=0.1)
    backpropagate_max_return(good, 0.9, horizon_depth=2)
    backpropagate_max_return(bad, 0.9, horizon_depth=2)
    assert a.visits == 2
    assert a.mean == pytest.approx((0.8 + 0.9 * 0.9) / discounted_weight(2, 0.9))


def _two_children_tree():
    root = node()
    a = node(root, value=0.8)
    return root, a, node(a, value=0.9), node(a, value=0.1)


@pytest.mark.parametrize("max_weight", [0.0, 0.3, 1.0])
def test_mixed_return_backup_blends_the_mean_and_the_best_path(max_weight: float) -> None:
    """w = 0 is the horizon-return mean, w = 1 the max-return best path, in between the blend."""
    trees = {}
    for name, backup in (
        ("mean", backpropagate_horizon_return),
        ("best", backpropagate_max_return),
        ("mixed", None),
    ):
        root, a, good, bad = _two_children_tree()
        for leaf in (good, bad):
            if backup is None:
                backpropagate_mixed_return(leaf, 0.9, 2, max_weight)
            else:
                backup(leaf, 0.9, horizon_depth=2)
        trees[name] = a
    mean, best, mixed = trees["mean"].mean, trees["best"].mean, trees["mixed"].mean
    assert best > mean
    assert mixed == pytest.approx((1 - max_weight) * mean + max_weight * best)
    assert trees["mixed"].visits == 2


def test_discounted_weight():
    assert discounted_weight(3, 0.9) == pytest.approx(1 + 0.9 + 0.81)
    assert discounted_weight(0, 0.9) == 0.0
    assert discounted_weight(4, 1.0) == 4.0


def test_expansion_favours_keep_lane_after_a_lane_change():
    rng = np.random.default_rng(1)
    after_change, uniform = Counter(), Counter()
    for _ in range(6000):
        after_change[draw_maneuver(list(ALL_MANEUVERS), True, 2.0, rng)] += 1
        uniform[draw_maneuver(list(ALL_MANEUVERS), False, 2.0, rng)] += 1
    keep_share_after = sum(after_change[m] for m in KEEP_LANE_MANEUVERS) / 6000
    keep_share_uniform = sum(uniform[m] for m in KEEP_LANE_MANEUVERS) / 6000
    assert keep_share_after == pytest.approx(6 / 9, abs=0.03)  # 3 x weight 2 against 3 x weight 1
    assert keep_share_uniform == pytest.approx(0.5, abs=0.03)
    untried = [Maneuver.STOP, Maneuver.CHANGE_LANE_LEFT]
    drawn = draw_maneuver(untried, False, 2.0, rng)
    assert drawn not in untried and len(untried) == 1  # drawn without replacement


@pytest.mark.parametrize("budget", [2, 7, 50, 123])
def test_node_budget_is_respected_exactly(budget):
    decision = make_planner("cor_mcts", config(node_budget=budget)).plan(scene([lead()]))
    assert decision.nodes == budget and decision.stop_reason == "node_budget"


class StepClock:
    """A clock that advances 1 ms per simulated step, so time is counted in expansions."""

    def __init__(self):
        self.now_s = 0.0

    def __call__(self):
        return self.now_s


def test_deadline_overshoots_by_at_most_one_expansion(monkeypatch):
    clock = StepClock()
    real_step = step_model.StepModel.step

    def timed_step(self, *args, **kwargs):
        clock.now_s += 1e-3
        return real_step(self, *args, **kwargs)

    monkeypatch.setattr(step_model.StepModel, "step", timed_step)
    planner = make_planner(
        "cor_mcts", config(node_budget=10_000, time_budget_s=0.0105), clock=clock
    )
    decision = planner.plan(scene([lead()]))
    assert decision.stop_reason == "deadline"
    assert 0.0105 <= decision.elapsed_s <= 0.0105 + 1e-3 + 1e-12
    assert decision.nodes == 1 + 11


def test_time_budget_argument_overrides_config(monkeypatch):
    clock = StepClock()
    real_step = step_model.StepModel.step
    monkeypatch.setattr(
        step_model.StepModel,
        "step",
        lambda self, *a, **k: (
            setattr(clock, "now_s", clock.now_s + 1e-3),
            real_step(self, *a, **k),
        )[1],
    )
    decision = make_planner("cor_mcts", config(node_budget=10_000), clock=clock).plan(
        scene([lead()]), 0.0035
    )
    assert decision.nodes == 1 + 4


def test_same_seed_same_decision_and_values():
    sc = nominal_scene("lane_end")
    first = make_planner("cor_mcts", config(seed=7)).plan(sc)
    second = make_planner("cor_mcts", config(seed=7)).plan(sc)
    assert first.maneuver == second.maneuver
    assert first.values == second.values
    assert first.best_sequence == second.best_sequence


def test_decision_reports_all_six_maneuvers_and_marks_infeasible_ones():
    decision = make_planner("cor_mcts", config()).plan(scene([lead()]))
    assert [v.maneuver for v in decision.values] == list(ALL_MANEUVERS)
    right = decision.value_of(Maneuver.CHANGE_LANE_RIGHT)
    assert not right.feasible and right.visits == 0  # no lane to the right
    assert 0 < sum(v.visits for v in decision.values) <= decision.iterations
    assert decision.best_sequence[0] == decision.maneuver and decision.depth >= len(
        decision.best_sequence
    )
    assert decision.horizon_s == pytest.approx(5.0 * len(decision.best_sequence))
    assert decision.reason


def test_decision_is_the_child_with_the_largest_accumulated_value():
    decision = make_planner("cor_mcts", config(backup="paper")).plan(scene([lead()]))
    best = max((v for v in decision.values if v.visits), key=lambda v: v.accumulated_value)
    assert decision.maneuver == best.maneuver
    by_mean = make_planner("cor_mcts", config(backup="paper", decision_rule="max_mean")).plan(
        scene([lead()])
    )
    best_mean = max((v for v in by_mean.values if v.visits), key=lambda v: v.mean_value)
    assert by_mean.maneuver == best_mean.maneuver


def test_without_pruning_infeasible_maneuvers_are_tried_and_terminal_leaves_revisited():
    sc = scene([lead()])
    pruned = make_planner("cor_mcts", config()).plan(sc)
    unpruned = make_planner("cor_mcts_no_pruning", config()).plan(sc)
    assert pruned.value_of(Maneuver.CHANGE_LANE_RIGHT).visits == 0
    assert unpruned.value_of(Maneuver.CHANGE_LANE_RIGHT).visits > 0  # drove off the road, v = 0
    assert unpruned.value_of(Maneuver.CHANGE_LANE_RIGHT).immediate_value == 0.0
    assert (
        unpruned.iterations > unpruned.nodes
    )  # "stuck in the tree": re-visits of terminal leaves
    assert pruned.iterations == pruned.nodes - 1


def test_tree_is_exhausted_when_nothing_is_left_to_expand():
    decision = make_planner("cor_mcts", config(max_depth=1, node_budget=1000)).plan(
        scene([lead()])
    )
    assert decision.stop_reason == "exhausted"
    assert decision.nodes <= 1 + len(ALL_MANEUVERS)


def test_all_paper_planners_share_the_interface():
    sc = nominal_scene("exit")
    for name in ("cor_mcts", "cor_mcts_no_pruning", "cor_mp"):
        decision = make_planner(name, config()).plan(sc)
        assert decision.planner == name
        assert len(decision.values) == 6 and decision.elapsed_s >= 0.0


@pytest.mark.parametrize("name", ["cor_mcts", "cor_mcts_no_pruning", "cor_mp"])
def test_non_finite_ego_gives_the_fallback_without_searching(name):
    from cormcts_ros.planner import EgoState, Scene
    from support.scenes import two_lane_road

    sc = Scene.build(EgoState(float("nan"), 0.0, 5.0), [], two_lane_road())
    decision = make_planner(name, config()).plan(sc)
    assert decision.fallback and decision.stop_reason == "invalid_input"
    assert decision.maneuver is Maneuver.STOP and decision.nodes == 0
    assert not any(v.feasible for v in decision.values)
