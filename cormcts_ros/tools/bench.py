"""Planner core benchmark: ``python -m cormcts_ros.bench [--json]``.

Prints, measured side by side in one run on the same randomised scenes (10 surrounding
vehicles by default): planning time (median / p95 / p99 / max) of COR-MP, COR-MCTS with
and without pruning at the paper's budget (50 nodes, 1 s); the time of one node
evaluation (predict the ego for one maneuver, check it against the predicted agents,
score it with COR-MP), from the root and (second figure) at the states a 50-node tree
visits; nodes reached at a 100 ms deadline; the tree's own overhead, (50-node plan time)
/ (evaluations x one evaluation), with either evaluation figure; and how the cost grows
with nodes and vehicles; and the road projection of 50 agents (position and velocity) on
a curved 600 m reference line, with and without rebuilding the window around the ego
(``--projection`` prints that figure alone). Figures are wall-clock on whatever machine
runs it: compare ratios.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import statistics
import sys
import time
from typing import Sequence

import numpy as np

from cormcts_ros.planner import (
    BACKEND_NAMES,
    Agent,
    EgoNodeState,
    EgoState,
    Maneuver,
    PlannerConfig,
    Scene,
    StepModel,
    make_planner,
    warm_up,
)
from cormcts_ros.planner.decision import DEADLINE_STOP
from cormcts_ros.planner.reference_line import ReferenceLineFrame
from cormcts_ros.planner.road_geometry import Placement, s_curve_line
from cormcts_ros.planner.search.tree import TreeNode
from cormcts_ros.worlds.scenario import SCENARIO_NAMES, load_scenario

DEFAULT_VEHICLES = 10
DEFAULT_SCENES = 40
SPAWN_AHEAD_M = 300.0  # [m] vehicles are placed between SPAWN_BEHIND_M and this around the ego
SPAWN_BEHIND_M = -80.0  # [m]
MIN_SPACING_M = 20.0  # [m] between vehicles of one lane, and from the ego
PROJECTION_AGENTS = 50  # [-] agents projected per cycle in the projection figure
PROJECTION_LINE_M = 600.0  # [m] length of the curved reference line
PROJECTION_RADIUS_M = 300.0  # [m] radius of its S-curve
PROJECTION_WINDOW_M = (-100.0, 250.0)  # [m] window around the ego: behind, ahead
PROJECTION_REPEATS = 2000  # [-] timed cycles


def random_scenes(count: int, vehicles: int, seed: int) -> list[Scene]:
    """Scenes on the shipped scenario roads with ``vehicles`` randomly placed agents."""
    rng = np.random.default_rng(seed)
    nominals = [load_scenario(name).nominal() for name in SCENARIO_NAMES]
    scenes = []
    for index in range(count):
        inst = nominals[index % len(nominals)]
        road = inst.road
        agents: list[Agent] = []
        attempts = 0
        while len(agents) < vehicles and attempts < 1000 * max(1, vehicles):
            attempts += 1
            lane = int(rng.integers(0, road.lane_count))
            s = float(rng.uniform(SPAWN_BEHIND_M, SPAWN_AHEAD_M))
            if not road.lane_exists(lane, s) or abs(s) < MIN_SPACING_M:
                continue
            d = road.lane_center_d_m(lane)
            if any(abs(a.d_m - d) < 0.1 and abs(a.s_m - s) < MIN_SPACING_M for a in agents):
                continue
            speed = float(rng.uniform(0.6, 1.0)) * road.speed_limit_mps(lane)
            agents.append(Agent(len(agents) + 1, s, d, speed))
        ego = EgoState(
            0.0,
            road.lane_center_d_m(inst.ego_lane),
            float(rng.uniform(0.4, 0.9)) * road.speed_limit_mps(inst.ego_lane),
        )
        scenes.append(Scene.build(ego, agents, road, inst.mission))
    return scenes


def percentile(values: Sequence[float], q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q))


def plan_times_ms(
    planner_name: str, config: PlannerConfig, scenes: Sequence[Scene], repeats: int
) -> list[float]:
    planner = make_planner(planner_name, config)
    times = []
    for _ in range(repeats):
        for scene in scenes:
            times.append(planner.plan(scene).elapsed_s * 1e3)
    return times


def evaluation_time_us(
    config: PlannerConfig, scenes: Sequence[Scene], per_scene: int = 300
) -> float:
    """Mean time of one node evaluation (StepModel.step), over all maneuvers and scenes."""
    samples = config.maneuver.samples_per_step
    total_s, count = 0.0, 0
    for scene in scenes:
        model = StepModel(scene, config)
        root = model.root_state()
        model.forecast.ensure(samples)
        maneuvers = [m for m in Maneuver if model.feasible(root, m, samples)] or [Maneuver.STOP]
        start = time.perf_counter()
        for k in range(per_scene):
            model.step(root, maneuvers[k % len(maneuvers)], samples)
        total_s += time.perf_counter() - start
        count += per_scene
    return total_s / count * 1e6


def tree_steps(root: TreeNode) -> list[tuple[EgoNodeState, Maneuver]]:
    """(parent state, maneuver) of every node of a tree below ``root``, depth first."""
    steps: list[tuple[EgoNodeState, Maneuver]] = []
    stack = [root]
    while stack:
        node = stack.pop()
        for child in node.children:
            assert child.maneuver is not None
            steps.append((node.state, child.maneuver))
        stack.extend(reversed(node.children))
    return steps


def evaluation_in_tree_us(
    config: PlannerConfig, scenes: Sequence[Scene], repeats: int = 3
) -> float:
    """Mean time of one node evaluation at the states a 50-node COR-MCTS tree visits.

    ``evaluation_time_us`` steps from the root only, with the forecast already extended;
    inside a tree the steps start deeper (later samples, other lanes) and extend the
    forecast as they go. This replays the steps that built each tree (pruned failures
    are not kept in the tree and are left out) on a fresh model, forecast included.
    """
    samples = config.maneuver.samples_per_step
    planner = make_planner("cor_mcts", config)
    total_s, count = 0.0, 0
    for scene in scenes:
        planner.plan(scene)
        assert planner.last_root is not None
        steps = tree_steps(planner.last_root)
        for _ in range(repeats):
            model = StepModel(scene, config)
            start = time.perf_counter()
            for state, maneuver in steps:
                model.step(state, maneuver, samples)
            total_s += time.perf_counter() - start
            count += len(steps)
    return total_s / max(count, 1) * 1e6


def with_search(config: PlannerConfig, **changes) -> PlannerConfig:
    return dataclasses.replace(config, search=dataclasses.replace(config.search, **changes))


def run(
    vehicles: int, scenes_count: int, repeats: int, seed: int, backend: str = "auto"
) -> dict[str, float]:
    config = with_search(PlannerConfig(), backend=backend)
    kernels = warm_up(backend)
    scenes = random_scenes(scenes_count, vehicles, seed)
    plan_times_ms("cor_mcts", config, scenes[:4], 1)  # warm-up (imports, caches)
    results: dict[str, float] = {
        "vehicles": float(vehicles),
        "scenes": float(len(scenes)),
        "numba_kernels": 1.0 if kernels.name == "numba" else 0.0,
        "compiled_tree": 1.0 if make_planner("cor_mcts", config).uses_compiled_loop else 0.0,
    }
    for name, key in (
        ("cor_mp", "cor_mp"),
        ("cor_mcts", "cor_mcts_pruning"),
        ("cor_mcts_no_pruning", "cor_mcts_no_pruning"),
    ):
        times = plan_times_ms(name, config, scenes, repeats)
        results[f"{key}_median_ms"] = statistics.median(times)
        results[f"{key}_p95_ms"] = percentile(times, 95)
        results[f"{key}_p99_ms"] = percentile(times, 99)
        results[f"{key}_max_ms"] = max(times)
    evaluation_us = evaluation_time_us(config, scenes)
    results["evaluation_us"] = evaluation_us
    evaluations = config.search.node_budget - 1
    results["tree_overhead_ratio"] = (
        results["cor_mcts_pruning_median_ms"] * 1e3 / (evaluations * evaluation_us)
    )
    in_tree_us = evaluation_in_tree_us(config, scenes)
    results["evaluation_in_tree_us"] = in_tree_us
    results["tree_overhead_ratio_in_tree"] = (
        results["cor_mcts_pruning_median_ms"] * 1e3 / (evaluations * in_tree_us)
    )
    deep = with_search(config, node_budget=1_000_000, time_budget_s=0.1)
    planner = make_planner("cor_mcts", deep)
    deep_plans = [planner.plan(scene) for scene in scenes[: max(4, len(scenes) // 2)]]
    reached = [d.nodes for d in deep_plans if d.stop_reason == DEADLINE_STOP] or [0]
    results["nodes_at_100ms"] = float(statistics.median(reached))
    results["nodes_at_100ms_min"] = float(min(reached))
    results["exhausted_before_100ms"] = float(
        sum(d.stop_reason == "exhausted" for d in deep_plans)
    )
    results["deep_plans"] = float(len(deep_plans))
    results.update(scaling(config, seed))
    results.update(projection_figures(seed=seed))
    return results


def scaling(config: PlannerConfig, seed: int) -> dict[str, float]:
    """Median plan time against node budget (10 vehicles) and against vehicles (200 nodes)."""
    out: dict[str, float] = {}
    scenes = random_scenes(8, DEFAULT_VEHICLES, seed + 1)
    for budget in (50, 200, 800):
        out[f"scaling_nodes_{budget}_ms"] = statistics.median(
            plan_times_ms("cor_mcts", with_search(config, node_budget=budget), scenes, 1)
        )
    for count in (0, 10, 30, 100):
        out[f"scaling_vehicles_{count}_ms"] = statistics.median(
            plan_times_ms(
                "cor_mcts",
                with_search(config, node_budget=200),
                random_scenes(8, count, seed + 2),
                1,
            )
        )
    return out


def projection_figures(repeats: int = PROJECTION_REPEATS, seed: int = 0) -> dict[str, float]:
    """Median time of one cycle's projection of PROJECTION_AGENTS agents (to_road_array and
    velocity_to_road_array) on a curved line; the same after rebuilding the window around
    the ego; the worst world -> road error of those agents [m]."""
    line = s_curve_line(
        PROJECTION_RADIUS_M,
        Placement(start_s_m=-100.0, length_m=PROJECTION_LINE_M),
        curve_start_s_m=50.0,
        arc_length_m=150.0,
        transition_m=50.0,
    )
    frame = ReferenceLineFrame(line)
    rng = np.random.default_rng(seed)
    ego_s_m = 150.0
    s = ego_s_m + rng.uniform(*PROJECTION_WINDOW_M, PROJECTION_AGENTS)
    d = rng.uniform(-7.0, 7.0, PROJECTION_AGENTS)
    x, y, yaw = frame.to_world_array(s, d)
    speed = rng.uniform(5.0, 15.0, PROJECTION_AGENTS)
    vx, vy = speed * np.cos(yaw), speed * np.sin(yaw)

    def project(on: ReferenceLineFrame) -> tuple[np.ndarray, np.ndarray]:
        s_m, d_m = on.to_road_array(x, y)
        on.velocity_to_road_array(s_m, vx, vy)
        return s_m, d_m

    def with_window() -> tuple[np.ndarray, np.ndarray]:
        low, high = PROJECTION_WINDOW_M
        return project(ReferenceLineFrame(line.window(ego_s_m + low, ego_s_m + high)))

    out: dict[str, float] = {}
    for key, cycle in (
        ("projection_50_ms", lambda: project(frame)),
        ("projection_50_window_ms", with_window),
    ):
        cycle()  # warm-up
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            cycle()
            times.append((time.perf_counter() - start) * 1e3)
        out[key] = statistics.median(times)
    s_back, d_back = with_window()
    out["projection_max_error_m"] = float(max(np.abs(s_back - s).max(), np.abs(d_back - d).max()))
    return out


def format_projection(r: dict[str, float]) -> str:
    return (
        f"road projection, {PROJECTION_AGENTS} agents on a curved {PROJECTION_LINE_M:.0f} m line "
        f"(median per cycle): {r['projection_50_ms']:.3f} ms, with the window rebuilt "
        f"{r['projection_50_window_ms']:.3f} ms; worst error {r['projection_max_error_m']:.1e} m"
    )


def format_report(r: dict[str, float]) -> str:
    lines = [
        f"COR-MCTS planner core benchmark: {int(r['scenes'])} scenes x repeats, "
        f"{int(r['vehicles'])} vehicles, "
        "paper budget (50 nodes, 1 s)",
        "backend: "
        + ("numba" if r["numba_kernels"] else "python (no numba, NUMBA_DISABLE_JIT, or chosen)")
        + "; "
        f"search loop: {'compiled' if r.get('compiled_tree') else 'Python'}",
        f"{'planner':24s} {'median':>9s} {'p95':>9s} {'p99':>9s} {'max':>9s}  [ms]",
    ]
    for key, label in (
        ("cor_mp", "COR-MP (5 s horizon)"),
        ("cor_mcts_pruning", "COR-MCTS, pruning"),
        ("cor_mcts_no_pruning", "COR-MCTS, no pruning"),
    ):
        lines.append(
            f"{label:24s} {r[key + '_median_ms']:9.2f} {r[key + '_p95_ms']:9.2f} "
            f"{r[key + '_p99_ms']:9.2f} {r[key + '_max_ms']:9.2f}"
        )
    lines += [
        f"ratio COR-MCTS pruning / COR-MP (median):      "
        f"{r['cor_mcts_pruning_median_ms'] / r['cor_mp_median_ms']:.2f}",
        f"ratio no pruning / pruning (median):           "
        f"{r['cor_mcts_no_pruning_median_ms'] / r['cor_mcts_pruning_median_ms']:.2f}",
        f"one node evaluation:                           {r['evaluation_us']:.1f} us",
        f"tree overhead (plan / (49 x evaluation)):      {r['tree_overhead_ratio']:.2f}",
        f"one evaluation at the tree's own states:       {r['evaluation_in_tree_us']:.1f} us "
        f"(overhead ratio with it: {r['tree_overhead_ratio_in_tree']:.2f})",
        f"nodes within a 100 ms deadline (median, min):  {r['nodes_at_100ms']:.0f}, "
        f"{r['nodes_at_100ms_min']:.0f} "
        f"({r['exhausted_before_100ms']:.0f} of {r['deep_plans']:.0f} trees had nothing left to "
        f"expand earlier)",
        "cost vs nodes (10 vehicles):  "
        + ", ".join(f"{n} nodes {r[f'scaling_nodes_{n}_ms']:.1f} ms" for n in (50, 200, 800)),
        "cost vs vehicles (200 nodes): "
        + ", ".join(f"{n} veh {r[f'scaling_vehicles_{n}_ms']:.1f} ms" for n in (0, 10, 30, 100)),
        "vehicles considered: the nearest 32 (by |s - s_ego|) within 250 m ahead / 100 m behind",
        format_projection(r),
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object instead of a table"
    )
    parser.add_argument(
        "--vehicles", type=int, default=DEFAULT_VEHICLES, help="surrounding vehicles per scene"
    )
    parser.add_argument("--scenes", type=int, default=DEFAULT_SCENES, help="randomised scenes")
    parser.add_argument("--repeats", type=int, default=3, help="plans per scene and planner")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scene generator")
    parser.add_argument(
        "--backend", default="auto", choices=BACKEND_NAMES, help="search.backend of every planner"
    )
    parser.add_argument(
        "--freeze-gc",
        action="store_true",
        help="gc.freeze() after the imports: the ~1e5 objects of numpy/numba are then left out of "
        "the garbage collector's full passes (each ~40 ms otherwise)",
    )
    parser.add_argument(
        "--projection", action="store_true", help="only the road projection figure (seconds)"
    )
    args = parser.parse_args(argv)
    if args.projection:
        figures = projection_figures(seed=args.seed)
        print(
            json.dumps(figures, indent=2, sort_keys=True)
            if args.json
            else format_projection(figures)
        )
        return 0
    if args.freeze_gc:
        gc.collect()
        gc.freeze()
    results = run(args.vehicles, args.scenes, args.repeats, args.seed, args.backend)
    print(json.dumps(results, indent=2, sort_keys=True) if args.json else format_report(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
