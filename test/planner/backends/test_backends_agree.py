"""The two backends run the same math: the Python backend and numba give the same bits.

Every rule of a step is one shared function (``backends.shared.jitable``) that the Python
backend runs as it is and the numba backend compiles. Step by step (every outcome
reached), forecast by forecast and plan by plan, both backends must agree exactly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cormcts_ros.planner import (
    EgoNodeState,
    Maneuver,
    Outcome,
    PlannerConfig,
    StepModel,
    make_planner,
)
from cormcts_ros.planner.backends import kernels_for, numba_unavailable_reason, python_kernels
from cormcts_ros.planner.prediction import AgentForecast, idm_extend
from cormcts_ros.planner.profit import lane_change_distance_m, pass_or_yield_distance_m
from cormcts_ros.planner.step_kernel import needed_distance_m
from cormcts_ros.tools.bench import random_scenes, with_search
from cormcts_ros.worlds.scenario import SCENARIO_NAMES
from support.scenes import nominal_scene

STEPS_PER_SCENE = 150
needs_numba = pytest.mark.skipif(
    bool(numba_unavailable_reason()), reason=numba_unavailable_reason() or "-"
)


def scenes() -> list:
    """Randomised scenes on every shipped road, plus the nominal scenarios."""
    return (
        random_scenes(8, 10, seed=5)
        + random_scenes(4, 30, seed=6)
        + [nominal_scene(n) for n in SCENARIO_NAMES]
    )


def random_state(model: StepModel, rng: np.random.Generator) -> EgoNodeState:
    """A node state anywhere a tree may go: lanes, lane ends, mission windows, late samples."""
    road = model.road
    lane = int(rng.integers(0, road.lane_count))
    d_m = road.lane_center_d_m(lane) + (
        float(rng.uniform(-0.8, 0.8)) if rng.random() < 0.3 else 0.0
    )
    speed_mps = (
        0.0 if rng.random() < 0.1 else float(rng.uniform(0.0, 1.3 * road.speed_limit_mps(lane)))
    )
    return EgoNodeState(
        float(rng.uniform(-30.0, 170.0)), d_m, lane, speed_mps, 0.0, int(rng.integers(0, 160))
    )


@needs_numba
def test_a_step_is_the_same_in_both_backends():
    rng = np.random.default_rng(11)
    outcomes = set()
    config = PlannerConfig()
    compiled = kernels_for("numba")
    for scene in scenes():
        python_model = StepModel(scene, config, python_kernels())
        numba_model = StepModel(scene, config, compiled)
        for _ in range(STEPS_PER_SCENE):
            state = random_state(python_model, rng)
            maneuver = Maneuver(int(rng.integers(0, len(Maneuver))))
            samples = int(rng.choice([1, 7, 20, 20, 20]))
            reference = python_model.step(state, maneuver, samples)
            assert numba_model.step(state, maneuver, samples) == reference
            assert numba_model.feasible_maneuvers(
                state, samples
            ) == python_model.feasible_maneuvers(state, samples)
            outcomes.add(reference.outcome)
    assert outcomes == set(Outcome), outcomes  # every branch of the step was compared


@needs_numba
@pytest.mark.parametrize("prediction_model", ["idm", "constant_velocity"])
def test_the_forecast_is_the_same_in_both_backends(prediction_model):
    config = PlannerConfig().prediction
    prediction = dataclasses.replace(config, model=prediction_model)
    for scene in random_scenes(6, 30, seed=7):
        reference = AgentForecast(
            scene.agents, scene.road, prediction, 0.25, scene.ego, 4.5, idm_extend
        )
        for samples in (3, 40, 41, 240):  # extended in pieces, as a growing tree does
            reference.ensure(samples)
        compiled = AgentForecast(
            scene.agents,
            scene.road,
            prediction,
            0.25,
            scene.ego,
            4.5,
            kernels_for("numba").idm_extend,
        )
        compiled.ensure(240)
        s_ref, v_ref = reference.window(0, 240)
        s_new, v_new = compiled.window(0, 240)
        np.testing.assert_array_equal(s_new, s_ref)
        np.testing.assert_array_equal(v_new, v_ref)
        if prediction_model == "idm":
            assert np.ptp(np.diff(v_ref, axis=0)) > 0.0  # someone actually followed someone


def decisions(planners: list[tuple[str, PlannerConfig]], backend: str) -> list:
    out = []
    for scene in random_scenes(4, 10, seed=8) + [nominal_scene(n) for n in SCENARIO_NAMES]:
        for name, config in planners:
            decision = make_planner(name, with_search(config, backend=backend)).plan(
                scene, time_budget_s=60.0
            )
            out.append(
                (
                    decision.maneuver,
                    decision.nodes,
                    decision.depth,
                    decision.best_sequence,
                    decision.stop_reason,
                    decision.reason,
                    decision.values,
                )
            )
    return out


@needs_numba
def test_plans_are_the_same_in_both_backends():
    config = PlannerConfig()
    configs = [
        ("cor_mp", config),
        ("cor_mcts", config),
        ("cor_mcts", with_search(config, node_budget=300, seed=3)),
        ("cor_mcts", with_search(config, backup="paper")),
        ("cor_mcts_no_pruning", config),
        ("cor_mcts", with_search(config, node_budget=200, backup="mixed_return")),
    ]
    reference = decisions(configs, "python")
    assert decisions(configs, "numba") == reference
    assert any(d[0].is_lane_change for d in reference) and any(
        not d[0].is_lane_change for d in reference
    )


def needed_m_reference(model: StepModel, end: EgoNodeState, target_lane: int) -> float:
    """The distance owed for lane changes, written vectorised over all agents."""
    pc, changes = model.config.profit, target_lane - end.lane
    if changes == 0:
        return 0.0
    duration = model.config.maneuver.lane_change_duration_s
    needed = lane_change_distance_m(
        changes, end.speed_mps, duration, pc.objective_min_speed_mps, pc.objective_buffer_m
    )
    in_lane = model.agent_lane == end.lane + (1 if changes > 0 else -1)
    s_a, v_a = model.forecast.window(end.sample, end.sample)
    ds = s_a[0] - end.s_m
    ahead_m = ds + model.half_length_sum_m + pc.safety_min_gap_m + v_a[0] * pc.rear_time_headway_s
    behind_m = (
        model.half_length_sum_m
        + pc.safety_min_gap_m
        + end.speed_mps * pc.safety_time_headway_s
        - ds
    )
    extra = 0.0
    for j in np.flatnonzero(in_lane & (ahead_m > 0.0) & (behind_m > 0.0)):
        extra = max(
            extra,
            pass_or_yield_distance_m(
                float(ahead_m[j]),
                float(behind_m[j]),
                end.speed_mps,
                float(v_a[0][j]),
                model.config.maneuver.decel_mps2,
            ),
        )
    return needed + extra


def test_blocker_distance_matches_the_vectorised_form():
    rng = np.random.default_rng(12)
    blocked = 0
    for scene in random_scenes(12, 30, seed=9):
        model = StepModel(scene, PlannerConfig(), python_kernels())
        pc = model.config.profit
        for _ in range(100):
            end = random_state(model, rng)
            target = int(rng.integers(0, model.road.lane_count))
            reference = needed_m_reference(model, end, target)
            model.forecast.ensure(end.sample)
            got = needed_distance_m(
                model.tables,
                model.forecast.s_rows,
                model.forecast.v_rows,
                end.s_m,
                end.lane,
                end.speed_mps,
                end.sample,
                target,
            )
            assert got == reference  # same arithmetic, same bits
            if target != end.lane:
                blocked += reference > lane_change_distance_m(
                    target - end.lane,
                    end.speed_mps,
                    model.config.maneuver.lane_change_duration_s,
                    pc.objective_min_speed_mps,
                    pc.objective_buffer_m,
                )
    assert blocked > 20  # blockers were actually in the way in many cases
