"""The compiled tree search (backends.compiled_tree) grows exactly the tree the Python loop grows.

With the numba backend, fresh COR-MCTS plans run the whole search as one numba call when
the loop implements the configuration (pruning, horizon-, max- or mixed-return backup,
normalised UCB); the Python loop (``CorMctsPlanner._search``, ``compiled_loop=False``,
with the same compiled steps) is the reference. Both are run on the same inputs with a
node budget that stops first, and everything a plan produces is compared: the decision
(maneuver, nodes, iterations, depth, stop reason, best sequence, explanation), the values
of all six maneuvers, every field of every node of the tree, the value bounds and the
state of the expansion RNG afterwards; with tree reuse on, a whole sequence of cycles.
"""

from __future__ import annotations

import dataclasses
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cormcts_ros.planner import Decision, PlannerConfig, Scene, make_planner
from cormcts_ros.planner.backends import kernels_for
from cormcts_ros.planner.search import array_tree
from cormcts_ros.planner.search.mcts import CorMctsPlanner
from cormcts_ros.planner.search.tree import TreeNode, tree_to_dict
from cormcts_ros.tools.bench import random_scenes
from cormcts_ros.worlds.scenario import SCENARIO_NAMES
from support.scenes import nominal_scene
from support.strategies import scenes

VALUE_TOLERANCE = 1e-9  # the loops share their arithmetic; this only makes a failure readable
TIME_BUDGET_S = 1.0  # [s] generous: the node budget stops both loops
REFERENCE_CLOCK_SLOWDOWN = 10.0  # [-] the Python reference loop's clock runs this much slower
NODE_BUDGETS = (50, 400, 2000)
COMPILED_BACKUPS = ("horizon_return", "max_return", "mixed_return")

needs_compiled = pytest.mark.skipif(
    kernels_for("auto").search_loop is None,
    reason="no compiled tree here (numba missing or disabled, or no CLOCK_MONOTONIC)",
)


def config_for(node_budget: int, seed: int, **search) -> PlannerConfig:
    base = PlannerConfig()
    return dataclasses.replace(
        base,
        search=dataclasses.replace(
            base.search, node_budget=node_budget, time_budget_s=TIME_BUDGET_S, seed=seed, **search
        ),
    )


def python_clock() -> float:
    """The real clock behind another callable: the planner then reads it in the Python loop."""
    return time.perf_counter()


def slowed_clock() -> float:
    """The real clock at a tenth of its rate (the deadline of the Python reference loop)."""
    return time.perf_counter() / REFERENCE_CLOCK_SLOWDOWN


def both_plans(config: PlannerConfig, scene: Scene) -> tuple[tuple[Decision, CorMctsPlanner], ...]:
    """(decision, planner) of the compiled loop and of the Python loop."""
    compiled = CorMctsPlanner(config)
    # the Python loop runs 2000 nodes in ~0.8 s unloaded: on a slowed clock the node budget,
    # not the deadline, stops it on a loaded machine too
    reference = CorMctsPlanner(config, slowed_clock, compiled_loop=False)
    assert compiled.uses_compiled_loop and not reference.uses_compiled_loop
    return (compiled.plan(scene), compiled), (reference.plan(scene), reference)


# every field of a node but its links (those are compared as the tree's shape)
NODE_FIELDS = tuple(name for name in TreeNode.__slots__ if name not in ("parent", "children"))


def assert_same_nodes(fast: TreeNode, ref: TreeNode) -> None:
    """Every field of every node equal, to the last bit, in the same child order."""
    stack = [(fast, ref)]
    while stack:
        a, b = stack.pop()
        for name in NODE_FIELDS:
            assert getattr(a, name) == getattr(b, name), (name, getattr(a, name), getattr(b, name))
        assert len(a.children) == len(b.children)
        assert all(child.parent is a for child in a.children)
        stack.extend(zip(a.children, b.children))


def assert_same_plan(config: PlannerConfig, scene: Scene) -> Decision:
    (fast, fast_planner), (ref, ref_planner) = both_plans(config, scene)
    assert ref.stop_reason in ("node_budget", "exhausted", "iteration_cap", "invalid_input"), (
        ref.stop_reason
    )
    for field in (
        "maneuver",
        "nodes",
        "iterations",
        "depth",
        "stop_reason",
        "best_sequence",
        "horizon_s",
        "fallback",
        "reason",
    ):
        assert getattr(fast, field) == getattr(ref, field), (
            field,
            getattr(fast, field),
            getattr(ref, field),
        )
    for a, b in zip(fast.values, ref.values):
        assert (a.maneuver, a.feasible, a.visits, a.terminal) == (
            b.maneuver,
            b.feasible,
            b.visits,
            b.terminal,
        )
        for name in ("immediate_value", "mean_value", "accumulated_value"):
            assert abs(getattr(a, name) - getattr(b, name)) <= VALUE_TOLERANCE, (a, b)
    assert (fast_planner.last_root is None) == (ref_planner.last_root is None)
    if ref_planner.last_root is not None:
        assert tree_to_dict(fast_planner.last_root) == tree_to_dict(ref_planner.last_root)
        assert_same_nodes(fast_planner.last_root, ref_planner.last_root)
    assert fast_planner._rng.bit_generator.state == ref_planner._rng.bit_generator.state
    assert (fast_planner._bounds.low, fast_planner._bounds.high) == (
        ref_planner._bounds.low,
        ref_planner._bounds.high,
    )
    return fast


@needs_compiled
@pytest.mark.parametrize("node_budget", NODE_BUDGETS)
@pytest.mark.parametrize("vehicles", (10, 30))
def test_bench_scenes_give_the_same_plan(node_budget: int, vehicles: int) -> None:
    scenes = random_scenes(40 if node_budget < 2000 else 8, vehicles, 0)
    for k, scene in enumerate(scenes):
        assert_same_plan(config_for(node_budget, seed=k % 3), scene)


@needs_compiled
@pytest.mark.parametrize("backup", COMPILED_BACKUPS)
@pytest.mark.parametrize("name", SCENARIO_NAMES)
@pytest.mark.parametrize("node_budget", NODE_BUDGETS)
def test_nominal_scenarios_give_the_same_plan(name: str, node_budget: int, backup: str) -> None:
    for seed in range(4):
        assert_same_plan(config_for(node_budget, seed, backup=backup), nominal_scene(name))


@needs_compiled
@pytest.mark.parametrize(
    "backup, extra",
    [("max_return", {}), ("mixed_return", {}), ("mixed_return", {"mixed_max_weight": 0.2})],
)
@pytest.mark.parametrize("node_budget", NODE_BUDGETS)
def test_bench_scenes_give_the_same_plan_with_the_other_backups(
    node_budget: int, backup: str, extra: dict
) -> None:
    for k, scene in enumerate(random_scenes(20 if node_budget < 2000 else 4, 30, 1)):
        assert_same_plan(config_for(node_budget, seed=k % 3, backup=backup, **extra), scene)


@needs_compiled
def test_other_supported_settings_give_the_same_plan() -> None:
    """Settings the compiled loop reads as parameters (or that act outside it)."""
    constant_velocity = config_for(400, 3)
    constant_velocity = dataclasses.replace(
        constant_velocity,
        prediction=dataclasses.replace(constant_velocity.prediction, model="constant_velocity"),
        profit=dataclasses.replace(constant_velocity.profit, objective_counts_blockers=False),
    )
    for scene in random_scenes(6, 10, 3) + [nominal_scene(n) for n in SCENARIO_NAMES]:
        assert_same_plan(config_for(400, 1, keep_lane_bias=1.3, max_depth=4), scene)
        assert_same_plan(
            config_for(400, 2, decision_rule="max_mean", exploration_c=0.7, discount=1.0), scene
        )
        assert_same_plan(constant_velocity, scene)


@needs_compiled
@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    database=None,
)
@given(
    data=st.data(),
    seed=st.integers(0, 2**31 - 1),
    node_budget=st.sampled_from((50, 400)),
    backup=st.sampled_from(COMPILED_BACKUPS),
)
def test_any_scene_gives_the_same_plan(data, seed: int, node_budget: int, backup: str) -> None:
    assert_same_plan(config_for(node_budget, seed, backup=backup), data.draw(scenes()))


@needs_compiled
def test_other_configurations_and_injected_clocks_use_the_python_loop() -> None:
    config = PlannerConfig()
    assert CorMctsPlanner(config).uses_compiled_loop
    assert not CorMctsPlanner(
        config, clock=python_clock
    ).uses_compiled_loop  # the loop reads the real clock
    python_backend = dataclasses.replace(
        config, search=dataclasses.replace(config.search, backend="python")
    )
    assert not CorMctsPlanner(python_backend).uses_compiled_loop
    for search in ({"pruning": False}, {"backup": "paper"}, {"normalize_ucb": False}):
        changed = dataclasses.replace(config, search=dataclasses.replace(config.search, **search))
        assert (
            not array_tree.implements(changed) and not CorMctsPlanner(changed).uses_compiled_loop
        ), search


@needs_compiled
def test_the_compiled_loop_stops_at_the_deadline() -> None:
    config = config_for(1_000_000, 0)
    decision = make_planner("cor_mcts", config).plan(nominal_scene("open_road"), 0.01)
    assert decision.stop_reason == "deadline"
    assert 1 < decision.nodes < 1_000_000


@needs_compiled
@pytest.mark.parametrize("name", ("exit", "open_road"))
def test_tree_reuse_continues_a_compiled_tree_exactly_as_a_python_tree(name: str) -> None:
    """With reuse on, fresh plans are compiled and continued / advanced cycles grow the
    kept tree in Python: over a whole step and across its boundary, the same decisions."""
    from support.reuse import CYCLE_S, reuse_config, scene_as_predicted

    base = nominal_scene(name)

    def run(compiled_loop: bool) -> tuple[list[tuple], CorMctsPlanner]:
        p = CorMctsPlanner(reuse_config(), compiled_loop=compiled_loop)
        out = [p.plan(base, now_s=0.0)]
        for k in range(1, 30):
            out.append(p.plan(scene_as_predicted(p, base, k * CYCLE_S), now_s=k * CYCLE_S))
        return [
            (
                d.maneuver,
                d.nodes,
                d.depth,
                d.iterations,
                d.best_sequence,
                d.reason,
                d.extra,
                d.values,
            )
            for d in out
        ], p

    (fast, fast_planner), (ref, ref_planner) = run(True), run(False)
    assert {d[6]["tree_reuse"] for d in fast} >= {"rebuilt", "continued", "advanced"}
    assert fast == ref
    assert_same_nodes(fast_planner.last_root, ref_planner.last_root)


@needs_compiled
def test_the_compiled_loop_reads_the_clock_of_time_perf_counter() -> None:
    """The deadline is computed on time.perf_counter and checked inside the loop: same clock."""
    from cormcts_ros.planner.backends.compiled_tree import perf_counter_s

    for _ in range(100):
        before = time.perf_counter()
        inside = perf_counter_s()
        after = time.perf_counter()
        assert before <= inside <= after


@needs_compiled
@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_lane_changes_in_progress_give_the_same_plan(name: str) -> None:
    """An ego between lanes, moving left, right or not (the reference lane, merge speeds
    and the abort rule all come into play)."""
    base = nominal_scene(name)
    for d_m in (0.4, 1.2, 1.75, 2.4, 3.1):
        for heading_rad in (-0.05, 0.0, 0.05):
            for speed_mps in (3.0, base.ego.speed_mps, 14.0):
                ego = dataclasses.replace(
                    base.ego, d_m=d_m, heading_rad=heading_rad, speed_mps=speed_mps
                )
                scene = Scene.build(ego, base.agents.to_agents(), base.road, base.mission)
                assert_same_plan(config_for(400, int(10 * d_m)), scene)
