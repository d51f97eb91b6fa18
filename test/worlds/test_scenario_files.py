"""Shipped scenario files: load, nominal case, seeded families."""

import pytest

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.worlds.scenario import (
    SCENARIO_NAMES,
    load_scenario,
    road_from_dict,
    sample_instance,
)


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_shipped_scenarios_load_with_a_slow_lead(name):
    scenario = load_scenario(name)
    nominal = scenario.nominal()
    lead = [v for v in nominal.vehicles if v.role == "lead"]
    assert len(lead) == 1 and lead[0].speed_mps == pytest.approx(20 / 3.6)
    assert nominal.ego_speed_mps == pytest.approx(20 / 3.6)
    assert all(lane.speed_limit_mps == pytest.approx(50 / 3.6) for lane in nominal.road.lanes)


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_families_are_reproducible_and_within_range(name):
    scenario = load_scenario(name)
    a, b = sample_instance(scenario, 11), sample_instance(scenario, 11)
    assert a == b
    assert sample_instance(scenario, 12) != a
    for seed in range(30):
        inst = sample_instance(scenario, seed)
        assert 15 / 3.6 - 1e-9 <= inst.ego_speed_mps <= 30 / 3.6 + 1e-9
        assert len(inst.vehicles) <= 1 + 15
        assert len({v.vehicle_id for v in inst.vehicles}) == len(inst.vehicles)
        for v in inst.vehicles:
            assert inst.road.lane_exists(v.lane, v.s_m)


def test_intersection_family_moves_lane_end_and_stop_line_together():
    scenario = load_scenario("intersection_left_turn")
    for seed in range(10):
        inst = sample_instance(scenario, seed)
        assert inst.road.lanes[1].end_s_m == inst.road.intersection.stop_line_s_m
        assert inst.goal_s_m == pytest.approx(inst.road.intersection.stop_line_s_m - 5.0)


def test_unknown_keys_and_names_are_reported():
    with pytest.raises(ConfigError, match=r"road.lanes\[0\].widht_m"):
        road_from_dict({"lanes": [{"widht_m": 3.5}]})
    with pytest.raises(ConfigError, match="neither a file nor a shipped scenario"):
        load_scenario("no_such_scenario")
