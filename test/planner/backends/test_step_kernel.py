"""The fused step kernel and the compiled IDM forecast agree with the numpy reference.

``StepEvaluator.step`` runs one compiled kernel (``kernels._step_loops``) when numba is
installed and the numpy path (``step_numpy``) otherwise; ``AgentForecast.ensure`` likewise
runs ``kernels.idm_extend_loops`` compiled or its numpy loop. Each pair must give the
same results, step by step and plan by plan. The kernels are also run as plain Python,
so the logic is checked even where numba is missing.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cormcts_ros.planner import (
    EgoNodeState,
    Maneuver,
    Outcome,
    PlannerConfig,
    PredictionConfig,
    StepEvaluator,
    make_planner,
)
from cormcts_ros.planner.backends import kernels
from cormcts_ros.planner.prediction import AgentForecast
from cormcts_ros.planner.profit import lane_change_distance_m, pass_or_yield_distance_m
from cormcts_ros.tools.bench import random_scenes, with_search
from cormcts_ros.worlds.scenario import SCENARIO_NAMES
from support.scenes import nominal_scene

TOLERANCE = 1e-9  # compiled cos/pow may differ from numpy's in the last bits
STEPS_PER_SCENE = 150


def kernel_variants() -> list:
    """The step kernel as plain Python, and compiled when numba is installed."""
    variants = [pytest.param(kernels._step_loops, id="python")]
    if kernels.STEP_KERNEL is not None:
        variants.append(pytest.param(kernels.STEP_KERNEL, id="numba"))
    return variants


def scenes() -> list:
    """Randomised scenes on every shipped road, plus the nominal scenarios."""
    return random_scenes(8, 10, seed=5) + random_scenes(4, 30, seed=6) + [nominal_scene(n) for n in SCENARIO_NAMES]


def random_state(evaluator: StepEvaluator, rng: np.random.Generator) -> EgoNodeState:
    """A node state anywhere a tree may go: lanes, lane ends, mission windows, late samples."""
    road = evaluator.road
    lane = int(rng.integers(0, road.lane_count))
    d_m = road.lane_center_d_m(lane) + (float(rng.uniform(-0.8, 0.8)) if rng.random() < 0.3 else 0.0)
    speed_mps = 0.0 if rng.random() < 0.1 else float(rng.uniform(0.0, 1.3 * road.speed_limit_mps(lane)))
    return EgoNodeState(float(rng.uniform(-30.0, 170.0)), d_m, lane, speed_mps, 0.0, int(rng.integers(0, 160)))


def assert_same_step(reference, fused) -> None:
    assert fused.outcome is reference.outcome
    assert (fused.state.lane, fused.state.sample) == (reference.state.lane, reference.state.sample)
    for name in ("s_m", "d_m", "speed_mps", "accel_mps2"):
        assert getattr(fused.state, name) == pytest.approx(getattr(reference.state, name), abs=TOLERANCE), name
    assert fused.value == pytest.approx(reference.value, abs=TOLERANCE)
    for name, level in reference.levels.as_dict().items():
        assert getattr(fused.levels, name) == pytest.approx(level, abs=TOLERANCE), name


@pytest.mark.parametrize("kernel", kernel_variants())
def test_fused_step_matches_the_numpy_step(kernel):
    rng = np.random.default_rng(11)
    outcomes = set()
    config = PlannerConfig()
    for scene in scenes():
        evaluator = StepEvaluator(scene, config)
        for _ in range(STEPS_PER_SCENE):
            state = random_state(evaluator, rng)
            maneuver = Maneuver(int(rng.integers(0, len(Maneuver))))
            samples = int(rng.choice([1, 7, 20, 20, 20]))
            reference = evaluator.step_numpy(state, maneuver, samples)
            assert_same_step(reference, evaluator.step_fused(state, maneuver, samples, kernel))
            outcomes.add(reference.outcome)
    assert outcomes == set(Outcome), outcomes  # every branch of the kernel was compared


def test_step_uses_the_compiled_kernel_when_numba_is_there():
    evaluator = StepEvaluator(nominal_scene("exit"), PlannerConfig())
    assert (evaluator._step_kernel is not None) == (kernels.BACKEND == "numba")


def idm_variants() -> list:
    variants = [pytest.param(kernels.idm_extend_loops, id="python")]
    if kernels.IDM_KERNEL is not None:
        variants.append(pytest.param(kernels.IDM_KERNEL, id="numba"))
    return variants


@pytest.mark.parametrize("model", ["idm", "constant_velocity"])
@pytest.mark.parametrize("kernel", idm_variants())
def test_compiled_forecast_matches_the_numpy_forecast(kernel, model, monkeypatch):
    prediction = PredictionConfig(model=model)
    for scene in random_scenes(6, 30, seed=7):
        def forecast() -> AgentForecast:
            return AgentForecast(scene.agents, scene.road, prediction, 0.25, scene.ego, 4.5)

        monkeypatch.setattr(kernels, "IDM_KERNEL", None)
        reference = forecast()
        for samples in (3, 40, 41, 240):  # extended in pieces, as a growing tree does
            reference.ensure(samples)
        monkeypatch.setattr(kernels, "IDM_KERNEL", kernel)
        compiled = forecast()
        compiled.ensure(240)
        s_ref, v_ref = reference.window(0, 240)
        s_new, v_new = compiled.window(0, 240)
        np.testing.assert_allclose(s_new, s_ref, rtol=0.0, atol=TOLERANCE)
        np.testing.assert_allclose(v_new, v_ref, rtol=0.0, atol=TOLERANCE)
        if model == "idm":
            assert np.ptp(np.diff(v_ref, axis=0)) > 0.0  # someone actually followed someone


def use_numpy_path(monkeypatch) -> None:
    monkeypatch.setattr(kernels, "STEP_KERNEL", None)
    monkeypatch.setattr(kernels, "IDM_KERNEL", None)


def use_python_kernels(monkeypatch) -> None:
    monkeypatch.setattr(kernels, "STEP_KERNEL", kernels._step_loops)
    monkeypatch.setattr(kernels, "IDM_KERNEL", kernels.idm_extend_loops)


def decisions(planners: list[tuple[str, PlannerConfig]]) -> list:
    out = []
    for scene in random_scenes(6, 10, seed=8) + [nominal_scene(n) for n in SCENARIO_NAMES]:
        for name, config in planners:
            decision = make_planner(name, config).plan(scene, time_budget_s=60.0)
            out.append((decision.maneuver, decision.nodes, decision.depth, decision.best_sequence,
                        decision.stop_reason, decision.reason, decision.values))
    return out


def plan_configs() -> list[tuple[str, PlannerConfig]]:
    config = PlannerConfig()
    return [("cor_mp", config), ("cor_mcts", config), ("cor_mcts", with_search(config, node_budget=300, seed=3)),
            ("cor_mcts", with_search(config, backup="paper")), ("cor_mcts_no_pruning", config)]


def assert_same_decisions(fast: list, reference: list) -> None:
    assert len(fast) == len(reference)
    for got, want in zip(fast, reference):
        assert got[:6] == want[:6]
        for value, expected in zip(got[6], want[6]):
            for name in ("immediate_value", "mean_value", "accumulated_value"):
                assert getattr(value, name) == pytest.approx(getattr(expected, name), abs=TOLERANCE)
            assert dataclasses.astuple(value)[:2] + dataclasses.astuple(value)[5:] == \
                dataclasses.astuple(expected)[:2] + dataclasses.astuple(expected)[5:]


@pytest.mark.parametrize("variant", ["default", "python_kernels"])
def test_plans_are_the_same_with_and_without_the_kernels(variant, monkeypatch):
    configs = plan_configs()
    with monkeypatch.context() as patch:
        if variant == "python_kernels":
            use_python_kernels(patch)
        fast = decisions(configs)
    use_numpy_path(monkeypatch)
    reference = decisions(configs)
    assert_same_decisions(fast, reference)
    assert any(d[0].is_lane_change for d in reference) and any(not d[0].is_lane_change for d in reference)
    assert not math.isnan(sum(v.mean_value for d in reference for v in d[6]))


def needed_m_reference(evaluator: StepEvaluator, end: EgoNodeState, target_lane: int) -> float:
    """The distance owed for lane changes, written vectorised over all agents (the former form)."""
    pc, changes = evaluator.config.profit, target_lane - end.lane
    if changes == 0:
        return 0.0
    needed = lane_change_distance_m(changes, end.speed_mps, evaluator.config.maneuver.lane_change_duration_s, pc)
    in_lane = evaluator.agent_lane == end.lane + (1 if changes > 0 else -1)
    s_a, v_a = evaluator.forecast.window(end.sample, end.sample)
    ds = s_a[0] - end.s_m
    ahead_m = ds + evaluator.half_length_sum_m + pc.safety_min_gap_m + v_a[0] * pc.rear_time_headway_s
    behind_m = evaluator.half_length_sum_m + pc.safety_min_gap_m + end.speed_mps * pc.safety_time_headway_s - ds
    extra = 0.0
    for j in np.flatnonzero(in_lane & (ahead_m > 0.0) & (behind_m > 0.0)):
        extra = max(extra, pass_or_yield_distance_m(float(ahead_m[j]), float(behind_m[j]), end.speed_mps,
                                                    float(v_a[0][j]), evaluator.config.maneuver.decel_mps2))
    return needed + extra


def test_blocker_distance_matches_the_vectorised_form():
    rng = np.random.default_rng(12)
    blocked = 0
    for scene in random_scenes(12, 30, seed=9):
        evaluator = StepEvaluator(scene, PlannerConfig())
        for _ in range(100):
            end = random_state(evaluator, rng)
            target = int(rng.integers(0, evaluator.road.lane_count))
            reference = needed_m_reference(evaluator, end, target)
            assert evaluator._needed_m(end, target) == reference  # same arithmetic, same bits
            if target != end.lane:
                blocked += reference > lane_change_distance_m(
                    target - end.lane, end.speed_mps, evaluator.config.maneuver.lane_change_duration_s,
                    evaluator.config.profit)
    assert blocked > 20  # blockers were actually in the way in many cases
