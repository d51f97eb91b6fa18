"""The generated scenario families (issue #17): valid, reproducible instances that span
their ranges, and a short closed-loop episode of each in the own world."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.tools.evaluate.planners import make_eval_planner
from cormcts_ros.worlds.maneuver_metrics import MANEUVER_METRIC_KEYS
from cormcts_ros.worlds.scenario import (
    FAMILY_SCENARIO_NAMES,
    Scenario,
    ScenarioInstance,
    load_scenario,
    sample_instance,
)
from cormcts_ros.worlds.sim.episode import run_episode
from cormcts_ros.worlds.sim.metrics import episode_record
from cormcts_ros.worlds.traffic_mix import (
    MERGE_GAP_M,
    ROLE_LEAD,
    ROLE_QUEUE,
    ROLE_STALLED,
    STANDSTILL_GAP_M,
)

SEEDS = range(60)
KPH = 3.6


def _instances(name: str) -> list[ScenarioInstance]:
    scenario = load_scenario(name)
    return [sample_instance(scenario, seed) for seed in SEEDS]


def _fingerprint(inst: ScenarioInstance) -> tuple:
    return (
        inst.road,
        inst.mission,
        inst.ego_lane,
        inst.ego_speed_mps,
        inst.vehicles,
        inst.goal_s_m,
        inst.duration_s,
    )


@pytest.mark.parametrize("name", FAMILY_SCENARIO_NAMES)
def test_family_is_reproducible_and_respects_its_ranges(name: str) -> None:
    scenario = load_scenario(name)
    assert _fingerprint(sample_instance(scenario, 7)) == _fingerprint(sample_instance(scenario, 7))
    assert _fingerprint(sample_instance(scenario, 7)) != _fingerprint(sample_instance(scenario, 8))
    instances = _instances(name)
    lanes = {inst.road.lane_count for inst in instances}
    limits_kph = {round(inst.road.speed_limit_mps(0) * KPH, 6) for inst in instances}
    assert lanes == {2, 3, 4}
    assert limits_kph <= {float(k) for k in range(30, 131, 10)} and len(limits_kph) >= 8
    assert min(limits_kph) <= 40 and max(limits_kph) >= 120
    for inst in instances:
        limit = inst.road.speed_limit_mps(0)
        assert 0.0 <= inst.ego_speed_mps <= 0.9 * limit + 1e-9
        assert 0 <= inst.ego_lane < inst.road.lane_count
        for v in inst.vehicles:
            assert 0 <= v.lane < inst.road.lane_count
            assert inst.road.lane_exists(v.lane, v.s_m + 0.5 * v.length_m)
            assert 0.0 <= v.speed_mps <= limit + 1e-9
            if v.lane == inst.ego_lane:  # nobody on top of the ego
                assert abs(v.s_m - inst.ego_s_m) > 0.5 * (v.length_m + 4.5)
        by_lane: dict[int, list] = {}
        for v in sorted(inst.vehicles, key=lambda v: v.s_m):
            by_lane.setdefault(v.lane, []).append(v)
        for queue in by_lane.values():  # no overlaps: at least a standstill gap
            for rear, front in zip(queue[:-1], queue[1:]):
                gap = front.s_m - rear.s_m - 0.5 * (front.length_m + rear.length_m)
                assert gap >= STANDSTILL_GAP_M - 1e-6, (name, inst.seed, rear, front)


@pytest.mark.parametrize("name", FAMILY_SCENARIO_NAMES)
def test_family_mixes_in_trucks_and_spans_empty_to_congested(name: str) -> None:
    instances = _instances(name)
    lengths = [v.length_m for inst in instances for v in inst.vehicles]
    trucks = [x for x in lengths if x > 10.0]
    assert trucks and all(12.0 <= x <= 18.0 for x in trucks)
    assert all(x == 4.5 for x in lengths if x <= 10.0)
    per_km = [
        sum(1 for v in inst.vehicles if v.role == "traffic")
        / (inst.road.lane_count * 0.48)  # background span: 480 m
        for inst in instances
    ]
    assert min(per_km) <= 3.0 and max(per_km) >= 25.0


def test_lane_drop_families_start_the_ego_in_the_ending_lane() -> None:
    forced = _instances("forced_merge_queue")
    assert all(inst.road.lanes[inst.ego_lane].end_s_m < math.inf for inst in forced)
    mixed = [
        inst.road.lanes[inst.ego_lane].end_s_m < math.inf
        for inst in _instances("lane_drop_traffic")
    ]
    assert any(mixed) and not all(mixed)  # the ending lane, and other lanes too


def _queue_gaps(inst: ScenarioInstance) -> list[float]:
    queue = sorted((v for v in inst.vehicles if v.role == ROLE_QUEUE), key=lambda v: v.s_m)
    return [
        front.s_m - rear.s_m - 0.5 * (front.length_m + rear.length_m)
        for rear, front in zip(queue[:-1], queue[1:])
    ]


def test_forced_merge_queue_gaps_span_dense_to_free_and_leave_a_merge_gap() -> None:
    medians = []
    for inst in _instances("forced_merge_queue"):
        queue = [v for v in inst.vehicles if v.role == ROLE_QUEUE]
        end = inst.road.lanes[inst.ego_lane].end_s_m
        assert queue and {v.lane for v in queue} == {inst.ego_lane - 1}  # the continuing lane
        gaps = _queue_gaps(inst)
        medians.append(float(np.median(gaps)))
        ordered = sorted(queue, key=lambda v: v.s_m)
        reachable = [
            front.s_m - rear.s_m - 0.5 * (front.length_m + rear.length_m)
            for rear, front in zip(ordered[:-1], ordered[1:])
            if rear.s_m + 0.5 * rear.length_m >= inst.ego_s_m and front.s_m <= end - 30.0
        ]
        if reachable:
            assert max(reachable) >= MERGE_GAP_M - 1e-6, inst.seed
    assert min(medians) < 6.0 and max(medians) > 30.0


def test_stalled_vehicle_family_has_stalled_and_very_slow_vehicles_in_the_ego_lane() -> None:
    stalled = slow = 0
    for inst in _instances("stalled_vehicle"):
        (blocker,) = [v for v in inst.vehicles if v.role in (ROLE_STALLED, ROLE_LEAD)]
        assert blocker.lane == inst.ego_lane and 40.0 <= blocker.s_m - inst.ego_s_m <= 200.0
        if blocker.role == ROLE_STALLED:
            stalled += 1
            assert blocker.speed_mps == 0.0
        else:
            slow += 1
            assert 3.0 / KPH - 1e-9 <= blocker.speed_mps <= 20.0 / KPH + 1e-9
    assert stalled >= 10 and slow >= 10


@pytest.mark.parametrize(("name", "side"), [("exit_right", "right"), ("exit_left", "left")])
def test_exit_families_leave_on_their_side_and_start_the_ego_anywhere(
    name: str, side: str
) -> None:
    ego_lanes = set()
    for inst in _instances(name):
        (ramp,) = inst.road.exits
        assert ramp.from_lane == (0 if side == "right" else inst.road.lane_count - 1)
        assert inst.mission.kind.value == "take_exit"
        ego_lanes.add((inst.road.lane_count, inst.ego_lane))
    assert {(4, 0), (4, 3), (3, 1)} <= ego_lanes


def test_family_entries_are_validated() -> None:
    base = load_scenario("open_highway")
    bad_choice = dataclasses.replace(base, family={"layout.lanes": {"choice": []}})
    with pytest.raises(ConfigError, match="choice"):
        sample_instance(bad_choice, 0)
    bad_step = dataclasses.replace(base, family={"layout.lanes": [2, 4, 0]})
    with pytest.raises(ConfigError, match="step"):
        sample_instance(bad_step, 0)
    too_many = dataclasses.replace(base, family={"layout.lanes": [2, 9, 1]})
    with pytest.raises(ConfigError, match="layout.lanes"):
        for seed in range(20):
            sample_instance(too_many, seed)
    data = dict(base.data, traffic={"truck_length_m": [5.0, 8.0]})
    with pytest.raises(ConfigError, match="truck_length_m"):
        Scenario("x", "", data).nominal()
    data = dict(base.data, ego={"s_m": 0.0, "lane": "ending"})
    with pytest.raises(ConfigError, match="no lane drop"):
        Scenario("x", "", data).nominal()


@pytest.mark.parametrize("name", FAMILY_SCENARIO_NAMES)
def test_a_short_closed_loop_episode_of_each_family_runs(name: str) -> None:
    inst = dataclasses.replace(sample_instance(load_scenario(name), 3), duration_s=8.0)
    run = run_episode(inst, make_eval_planner("idm_mobil"))
    assert run.outcome.terminal and run.plans and run.traffic_collisions == 0
    record = episode_record(run, 0.1, nominal=False)
    for key in MANEUVER_METRIC_KEYS:
        assert key in record
    assert record["lane_change_starts"] == record["lane_changes"]
