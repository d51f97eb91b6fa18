"""The supervised planner in the closed loop: fewer decision changes, and aborts that work."""

from __future__ import annotations

import pytest

from cormcts_ros.planner import Maneuver, PlannerConfig, SupervisorConfig, make_decision_pipeline
from cormcts_ros.tools.evaluate.planners import make_eval_planner
from cormcts_ros.worlds.scenario import VehicleSpec, load_scenario
from cormcts_ros.worlds.sim import (
    EpisodeConfig,
    EpisodeOutcome,
    WorldConfig,
    constant_policy,
    episode_record,
    run_episode,
)
from support.sim_worlds import instance, road

LANE_BOUNDARY_D_M = 1.75  # [m] between lane 0 (d = 0) and lane 1 (d = 3.5)


@pytest.mark.parametrize(
    "scenario", ["exit", "intersection_left_turn"]
)  # lane_end: the planner alone is calm
def test_supervisor_reduces_decision_changes_on_a_nominal_scenario(scenario: str) -> None:
    records = {}
    for supervised in (False, True):
        run = run_episode(
            load_scenario(scenario).nominal(),
            make_eval_planner("cor_mcts", supervisor=SupervisorConfig() if supervised else None),
            EpisodeConfig(),
        )
        assert run.outcome.success, (scenario, supervised, run.outcome)
        records[supervised] = episode_record(run, 0.1, nominal=True)
    plain, supervised = records[False], records[True]
    assert supervised["supervisor"] and not plain["supervisor"]
    assert supervised["decision_changes_per_min"] < plain["decision_changes_per_min"], (
        plain,
        supervised,
    )
    assert supervised["supervisor_rules"]["hysteresis"] > 0  # the rule that did it is recorded
    assert sum(plain["supervisor_rules"].values()) == 0


def test_supervisor_aborts_a_lane_change_when_a_fast_vehicle_appears_behind() -> None:
    # The follower in the target lane starts beyond the sensing range (36 m behind, range 30 m),
    # so the gate lets the change start; it comes into view while the ego is still in its lane,
    # closing at 22 m/s: too fast to brake for the ego at gap.follower_decel_mps2 (abort);
    follower = VehicleSpec(1, -36.0, 1, 30.0)
    # the episode ends in the post-abort hold
    inst = instance(road(lanes=2), [follower], ego_speed_mps=8.0, duration_s=3.0)
    world = WorldConfig(sensing_behind_m=30.0)
    always_left = constant_policy(Maneuver.CHANGE_LANE_LEFT)
    supervised = make_decision_pipeline(always_left, SupervisorConfig(), PlannerConfig())
    run = run_episode(inst, supervised, EpisodeConfig(), world)
    rules = [p.rule for p in run.plans]
    assert rules[0] == "planner" and "commit" in rules and "abort" in rules, rules
    assert (
        run.outcome is EpisodeOutcome.TIMEOUT and run.traffic_collisions == 0
    )  # no collision, still driving
    assert run.lane_changes == 1 and run.lane_change_aborts == 1
    d = run.trace.d_m
    peak = d.index(max(d))
    assert 0.0 < max(d) < LANE_BOUNDARY_D_M  # never crossed into the target lane
    assert d[-1] == 0.0 and all(
        b <= a + 1e-12 for a, b in zip(d[peak:], d[peak + 1 :])
    )  # straight back
    unsupervised = run_episode(inst, always_left, EpisodeConfig(), world)
    assert (
        unsupervised.lane_change_aborts == 0 and max(unsupervised.trace.d_m) >= 3.5
    )  # no abort without it
