"""Validated configuration: defaults, dict loading, errors naming the key."""

import pytest

from cormcts_ros.planner.config import (
    ConfigError,
    ManeuverConfig,
    PlannerConfig,
    SearchConfig,
    config_from_dict,
    config_to_dict,
)


def test_defaults_are_the_paper_profile():
    cfg = PlannerConfig()
    assert cfg.search.node_budget == 50
    assert cfg.search.time_budget_s == 1.0
    assert cfg.search.exploration_c == pytest.approx(2**0.5)
    assert cfg.search.discount == 0.9
    assert cfg.maneuver.baseline_horizon_s == 5.0


def test_round_trip_through_dict():
    cfg = config_from_dict(
        PlannerConfig, {"search": {"node_budget": 200, "seed": 3}, "maneuver": {"accel_mps2": 2}}
    )
    assert cfg.search.node_budget == 200 and cfg.search.seed == 3
    assert cfg.maneuver.accel_mps2 == 2.0 and isinstance(cfg.maneuver.accel_mps2, float)
    assert config_from_dict(PlannerConfig, config_to_dict(cfg)) == cfg


@pytest.mark.parametrize(
    "data, key",
    [
        ({"search": {"node_budgte": 3}}, "search.node_budgte"),
        ({"serch": {}}, "serch"),
        ({"search": {"node_budget": "50"}}, "search.node_budget"),
        ({"search": {"pruning": 1}}, "search.pruning"),
        ({"search": {"time_budget_s": 2.0}}, "search.time_budget_s"),
        ({"maneuver": {"sample_dt_s": 0.3}}, "maneuver.sample_dt_s"),
        ({"prediction": {"model": "magic"}}, "prediction.model"),
        ({"profit": {"weights": {"safety": 0.9}}}, "profit.weights"),
        ({"search": 5}, "search"),
    ],
)
def test_bad_values_name_the_key(data, key):
    with pytest.raises(ConfigError) as info:
        config_from_dict(PlannerConfig, data)
    assert str(info.value).startswith(key)


def test_lane_change_must_fit_in_a_step():
    with pytest.raises(ConfigError, match="lane_change_duration_s"):
        ManeuverConfig(step_duration_s=2.0, lane_change_duration_s=3.0)
    with pytest.raises(ConfigError, match="node_budget"):
        SearchConfig(node_budget=1)
