"""Generated networks: straight along x, lanes aligned from the right, connections as intended,
cached."""

from __future__ import annotations

import math

import pytest

from support.sumo import require_sumo

require_sumo()
pytestmark = pytest.mark.sumo

import sumolib  # noqa: E402

from cormcts_ros.planner import ConfigError, MissionKind  # noqa: E402
from cormcts_ros.worlds.sumo.networks import (  # noqa: E402
    EXIT_WINDOW_M,
    SUMO_SCENARIO_NAMES,
    NetworkParams,
    build_network,
)

JUNCTION_TOLERANCE_M = 10.0  # [m] netconvert pulls lane ends back by the junction's half size


def _net(network):
    return sumolib.net.readNet(str(network.net_file))


def _successors(net, lane_id: str) -> set[str]:
    edge_id, index = lane_id.rsplit("_", 1)
    return {c.getTo().getID() for c in net.getEdge(edge_id).getLane(int(index)).getOutgoing()}


@pytest.mark.parametrize("name", SUMO_SCENARIO_NAMES)
def test_main_road_lanes_are_straight_at_the_planners_offsets(name: str) -> None:
    network = build_network(NetworkParams(name, 160.0))
    net = _net(network)
    for edge_id in network.plain.main_edges:
        for lane in net.getEdge(edge_id).getLanes():
            assert {round(y, 2) for _, y in lane.getShape()} == {round(lane.getIndex() * 3.5, 2)}
            assert lane.getWidth() == pytest.approx(3.5) and lane.getSpeed() == pytest.approx(
                50.0 / 3.6, abs=0.01
            )
    assert network.frame.to_road(12.0, 3.5) == (12.0, 3.5)


@pytest.mark.parametrize("name", ["lane_end", "lane_end_3to2"])
def test_lane_drop_leftmost_lane_has_no_successor(name: str) -> None:
    network = build_network(NetworkParams(name, 160.0))
    net, lanes = _net(network), network.road.lane_count
    assert _successors(net, f"approach_{lanes - 1}") == set()
    for i in range(lanes - 1):
        assert _successors(net, f"approach_{i}") == {"after"}
    end = network.road.lane_end_s_m(lanes - 1)
    assert 160.0 - JUNCTION_TOLERANCE_M <= end <= 160.0
    assert all(math.isinf(network.road.lane_end_s_m(i)) for i in range(lanes - 1))
    assert network.mission.kind is MissionKind.DRIVE_ON and network.goal_s_m == pytest.approx(
        end + 50.0
    )


def test_exit_ramp_leaves_lane_zero_only() -> None:
    network = build_network(NetworkParams("exit", 160.0))
    net = _net(network)
    assert _successors(net, "approach_0") == {"ramp", "main"}
    assert _successors(net, "approach_1") == {"main"}
    (ramp,) = network.road.exits
    assert ramp.from_lane == 0 and ramp.diverge_end_s_m - ramp.diverge_start_s_m == pytest.approx(
        EXIT_WINDOW_M
    )
    assert (
        220.0 - JUNCTION_TOLERANCE_M <= ramp.diverge_end_s_m <= 220.0
    )  # split = diverge start + 60 m
    assert network.mission.kind is MissionKind.TAKE_EXIT and network.mission.target_lane == 0


def test_intersection_left_turn_only_from_the_left_lane() -> None:
    network = build_network(NetworkParams("intersection_left_turn", 180.0))
    net = _net(network)
    assert _successors(net, "approach_1") == {"left"}
    assert _successors(net, "approach_0") == {"straight", "right"}
    inter = network.road.intersection
    assert inter is not None and inter.left_turn_lane == 1
    assert 180.0 - 1.0 <= inter.stop_line_s_m <= 180.0 + 1.0
    assert network.road.lane_end_s_m(1) == inter.stop_line_s_m
    assert (
        network.mission.kind is MissionKind.TURN_LEFT
        and network.mission.close_s_m == inter.stop_line_s_m
    )


def test_networks_are_cached_by_content(sumo_cache) -> None:
    first = build_network(NetworkParams("lane_end", 200.0))
    mtime = first.net_file.stat().st_mtime_ns
    again = build_network(NetworkParams("lane_end", 200.0))
    other = build_network(NetworkParams("lane_end", 210.0))
    assert again.net_file == first.net_file and again.net_file.stat().st_mtime_ns == mtime
    assert other.net_file != first.net_file and first.net_file.parent == sumo_cache


def test_bad_parameters_are_clear_errors() -> None:
    with pytest.raises(ConfigError, match="unknown SUMO scenario"):
        NetworkParams("roundabout")
    with pytest.raises(ConfigError, match="feature_s_m"):
        NetworkParams("lane_end", feature_s_m=float("nan"))
