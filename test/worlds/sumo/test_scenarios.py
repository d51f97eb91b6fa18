"""Episode specs: reproducible from the seed, the paper's nominal case, sane placements (no SUMO
needed)."""

from __future__ import annotations

import pytest

from cormcts_ros.planner import ConfigError
from cormcts_ros.worlds.sumo.networks import SUMO_CURVED_SCENARIO_NAMES, SUMO_SCENARIO_NAMES
from cormcts_ros.worlds.sumo.scenarios import (
    INITIAL_MIN_SPACING_M,
    SCENARIOS,
    VEHICLE_LENGTH_M,
    episode_spec,
    safe_follow_speed_mps,
)

KPH = 1.0 / 3.6


def test_every_evaluation_scenario_exists() -> None:
    assert (
        set(SCENARIOS) - set(SUMO_CURVED_SCENARIO_NAMES)
        == {
            "lane_end",
            "exit",
            "intersection_left_turn",
            "lane_end_3to2",
            "open_road",
            "open_road_3lane",
        }
        == set(SUMO_SCENARIO_NAMES)
    )


@pytest.mark.parametrize("name", SUMO_SCENARIO_NAMES)
def test_nominal_is_the_papers_case(name: str) -> None:
    spec = episode_spec(name, seed=5, nominal=True)
    assert spec.lead.s_m == 30.0 and spec.lead.speed_mps == pytest.approx(20.0 * KPH)
    assert spec.ego_speed_mps == pytest.approx(20.0 * KPH) and spec.lead.lane == spec.ego_lane
    assert spec.background == () and spec.arrivals == () and spec.sigma == 0.0
    assert spec.network.feature_s_m == SCENARIOS[name].nominal_feature_s_m


@pytest.mark.parametrize("name", SUMO_SCENARIO_NAMES)
def test_family_is_reproducible_and_varies_with_the_seed(name: str) -> None:
    assert episode_spec(name, 3) == episode_spec(name, 3)
    specs = [episode_spec(name, seed) for seed in range(6)]
    assert len({(s.lead.s_m, s.ego_speed_mps) for s in specs}) == 6
    for spec in specs:
        assert (
            20.0 <= spec.lead.s_m <= 45.0
            and 15.0 * KPH - 1e-9 <= spec.lead.speed_mps <= 30.0 * KPH
        )
        low, high = SCENARIOS[name].feature_range_m
        assert low <= spec.network.feature_s_m <= high and spec.network.feature_s_m % 10.0 == 0.0
        assert spec.sigma == SCENARIOS[name].traffic.sigma and spec.arrivals, (
            "background demand is missing"
        )


@pytest.mark.parametrize("name", SUMO_SCENARIO_NAMES)
def test_placed_vehicles_do_not_overlap_and_can_be_inserted(name: str) -> None:
    for seed in range(10):
        spec = episode_spec(name, seed)
        ego = ("ego", 0.0, spec.ego_lane, spec.ego_speed_mps)
        everyone = [ego] + [
            (v.vehicle_id, v.s_m, v.lane, v.speed_mps) for v in (spec.lead, *spec.background)
        ]
        for i, (_, s_i, lane_i, v_i) in enumerate(everyone):
            ahead = [
                (s, v)
                for j, (_, s, lane, v) in enumerate(everyone)
                if j != i and lane == lane_i and s > s_i
            ]
            if not ahead:
                continue
            s_lead, v_lead = min(ahead)
            assert s_lead - s_i >= min(INITIAL_MIN_SPACING_M, 15.0) - 1e-9
            assert v_i <= safe_follow_speed_mps(s_lead - s_i - VEHICLE_LENGTH_M, v_lead) + 1e-9


def test_routes_of_placed_vehicles_follow_their_lane() -> None:
    for seed in range(10):
        for v in episode_spec("exit", seed).background:
            assert not (v.lane == 1 and v.to_mission), "lane 1 has no connection to the ramp"
        for v in episode_spec("intersection_left_turn", seed).background:
            assert v.to_mission == (v.lane == 1), "only lane 1 turns left"


def test_safe_follow_speed_is_the_stopping_distance_rule() -> None:
    assert safe_follow_speed_mps(2.5, 0.0) == 0.0  # at the min gap behind a standing car
    v = safe_follow_speed_mps(32.5, 0.0)  # g = 30 m: v + v^2/9 = 30  ->  v = 12.58 m/s
    assert v + v * v / 9.0 == pytest.approx(30.0)


def test_unknown_scenario_is_a_clear_error() -> None:
    with pytest.raises(ConfigError, match="unknown SUMO scenario 'roundabout'"):
        episode_spec("roundabout", 0)


@pytest.mark.parametrize("name", SUMO_SCENARIO_NAMES)
def test_curved_variants_draw_the_same_family_as_the_straight_ones(name: str) -> None:
    straight, curved = episode_spec(name, 9), episode_spec(f"{name}_curved", 9)
    assert curved.scenario == f"{name}_curved" and curved.network.scenario == curved.scenario
    assert (curved.lead, curved.background, curved.arrivals, curved.network.feature_s_m) == (
        straight.lead,
        straight.background,
        straight.arrivals,
        straight.network.feature_s_m,
    )
