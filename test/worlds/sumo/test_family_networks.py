"""The generated families in SUMO: their networks build (lane counts, limits, lane drops,
exits on either side), the SUMO episode is the own world's instance, and one runs."""

from __future__ import annotations

import math

import pytest

from support.sumo import require_sumo

require_sumo()
pytestmark = pytest.mark.sumo

from cormcts_ros.planner import ConfigError, MissionKind  # noqa: E402
from cormcts_ros.tools.evaluate.planners import make_eval_planner  # noqa: E402
from cormcts_ros.worlds.scenario import (  # noqa: E402
    FAMILY_SCENARIO_NAMES,
    load_scenario,
    sample_instance,
)
from cormcts_ros.worlds.sumo.family_episodes import network_params  # noqa: E402
from cormcts_ros.worlds.sumo.harness import HarnessConfig, run_episode  # noqa: E402
from cormcts_ros.worlds.sumo.networks import NetworkParams, build_network  # noqa: E402
from cormcts_ros.worlds.sumo.scenarios import episode_spec  # noqa: E402

JUNCTION_TOLERANCE_M = 10.0  # [m] netconvert pulls lane ends back by the junction's half size


@pytest.mark.parametrize("name", FAMILY_SCENARIO_NAMES)
def test_family_networks_build_with_the_instance_road(name: str) -> None:
    scenario = load_scenario(name)
    for seed in (0, 1):
        inst = sample_instance(scenario, seed)
        network = build_network(network_params(name, inst))
        road = network.road
        assert road.lane_count == inst.road.lane_count
        for lane in range(road.lane_count):
            assert road.speed_limit_mps(lane) == pytest.approx(inst.road.speed_limit_mps(lane))
            want, got = inst.road.lane_end_s_m(lane), road.lane_end_s_m(lane)
            assert (math.isinf(want) and math.isinf(got)) or abs(want - got) < JUNCTION_TOLERANCE_M
        assert network.mission.kind is inst.mission.kind
        if inst.road.exits:
            (want_exit,), (got_exit,) = inst.road.exits, road.exits
            assert got_exit.from_lane == want_exit.from_lane
            assert abs(got_exit.diverge_end_s_m - want_exit.diverge_end_s_m) < JUNCTION_TOLERANCE_M


def test_left_and_right_exits_with_four_lanes() -> None:
    for side, lane in (("right", 0), ("left", 3)):
        params = NetworkParams(
            "exit_test", 300.0, speed_limit_mps=130 / 3.6, layout=f"exit_{side}", lanes=4
        )
        network = build_network(params)
        (ramp,) = network.road.exits
        assert network.mission.kind is MissionKind.TAKE_EXIT and ramp.from_lane == lane
        assert network.roles.lane_routes[lane][-1] == "ramp"
    with pytest.raises(ConfigError, match="layout"):
        NetworkParams("x", 300.0, layout="roundabout", lanes=2)
    with pytest.raises(ConfigError, match="lanes"):
        NetworkParams("x", 300.0, layout="lane_drop", lanes=1)


@pytest.mark.parametrize("name", FAMILY_SCENARIO_NAMES)
def test_the_sumo_episode_is_the_own_world_instance(name: str) -> None:
    spec = episode_spec(name, 5)
    assert spec == episode_spec(name, 5)
    inst = sample_instance(load_scenario(name), 5)
    assert spec.ego_lane == inst.ego_lane and spec.duration_s == inst.duration_s
    placed = ([spec.lead] if spec.lead is not None else []) + list(spec.background)
    assert sorted((v.s_m, v.lane, v.length_m) for v in placed) == sorted(
        (v.s_m, v.lane, v.length_m) for v in inst.vehicles
    )


def test_a_short_sumo_episode_of_a_family_runs_with_the_metrics() -> None:
    spec = episode_spec("stalled_vehicle", 1)  # a stalled vehicle and a truck
    assert any(v.stalled for v in spec.background) and any(
        v.length_m > 10 for v in spec.background
    )
    config = HarnessConfig(duration_s=8.0)
    for planner in (make_eval_planner("idm_mobil"), None):
        result = run_episode(spec, planner, config)
        assert result.outcome != "error" and result.insertion_failures == 0
        assert result.lane_change_starts == result.lane_changes
        assert (result.speed_command_changes_per_min is None) == (planner is None)
