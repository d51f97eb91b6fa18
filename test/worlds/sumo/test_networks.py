"""Generated networks: straight along x, lanes aligned from the right, connections as intended,
cached; the curved variants: the same network bent, read back through the same code."""

from __future__ import annotations

import math

import numpy as np
import pytest

from support.sumo import require_sumo

require_sumo()
pytestmark = pytest.mark.sumo

import sumolib  # noqa: E402

from cormcts_ros.planner import (  # noqa: E402
    ConfigError,
    MissionKind,
    ReferenceLineFrame,
    StraightRoadFrame,
)
from cormcts_ros.worlds.sumo.networks import (  # noqa: E402
    EXIT_WINDOW_M,
    SUMO_CURVED_SCENARIO_NAMES,
    SUMO_SCENARIO_NAMES,
    NetworkParams,
    build_network,
)
from cormcts_ros.worlds.sumo.route_road import EdgeRoles  # noqa: E402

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
    for edge_id in network.roles.main_edges:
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


# the roles the generated scenarios had when they were written down by hand (before the
# network -> road code derived them from the route)
KNOWN_ROLES = {
    "lane_end": EdgeRoles(
        ("approach", "after"),
        ("approach", "after"),
        "approach",
        mission_route=("approach", "after"),
    ),
    "exit": EdgeRoles(
        ("approach", "ramp"),
        ("approach", "main"),
        "approach",
        mission_edges=("ramp",),
        miss_edges=("main",),
        lane_routes=(("approach", "ramp"), ("approach", "main")),
        mission_route=("approach", "ramp"),
        other_routes=(("approach", "main"),),
    ),
    "intersection_left_turn": EdgeRoles(
        ("approach", "left"),
        ("approach", "straight"),
        "approach",
        mission_edges=("left",),
        miss_edges=("straight", "right"),
        lane_routes=(("approach", "straight"), ("approach", "left")),
        mission_route=("approach", "left"),
        other_routes=(("approach", "straight"), ("approach", "right")),
    ),
    "open_road": EdgeRoles(("road",), ("road",), "road", mission_route=("road",)),
}
ROLE_FIELDS = (
    "route",
    "main_edges",
    "approach_edge",
    "mission_edges",
    "miss_edges",
    "lane_routes",
    "mission_route",
    "other_routes",
)


@pytest.mark.parametrize("name", sorted(KNOWN_ROLES))
def test_edge_roles_follow_from_the_route_as_they_were_written(name: str) -> None:
    for variant in (name, f"{name}_curved"):
        roles = build_network(NetworkParams(variant, 160.0)).roles
        for field in ROLE_FIELDS:
            assert getattr(roles, field) == getattr(KNOWN_ROLES[name], field), (variant, field)


def test_straight_networks_keep_the_exact_straight_frame() -> None:
    frame = build_network(NetworkParams("exit", 160.0)).frame
    assert isinstance(frame, StraightRoadFrame)
    assert (frame.origin_x_m, frame.origin_y_m, frame.heading_rad) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("name", SUMO_CURVED_SCENARIO_NAMES)
def test_curved_variants_bend_the_same_road(name: str) -> None:
    """The same lanes, lane end, split and stop line (within the junction shapes' few
    centimetres), on a reference line through the bent lane 0, and every lane on its band."""
    curved = build_network(NetworkParams(name, 160.0))
    straight = build_network(NetworkParams(name.removesuffix("_curved"), 160.0))
    assert isinstance(curved.frame, ReferenceLineFrame)
    curvature = np.abs(curved.frame.line.curvature_per_m)
    in_bends = curvature[curvature > 0.5 / 300.0]  # net.xml's 0.01 m make it noisy (docs/sumo.md)
    assert np.median(in_bends) == pytest.approx(1 / 300, rel=0.1), "300 m bends"
    assert curved.route_road.lane_offset_error_m < 0.05
    assert curved.road.lane_count == straight.road.lane_count
    for bent, plain in zip(curved.road.lanes, straight.road.lanes):
        assert bent.end_s_m == pytest.approx(plain.end_s_m, abs=0.5)
    assert curved.mission.kind is straight.mission.kind
    assert curved.mission.close_s_m == pytest.approx(straight.mission.close_s_m, abs=0.5)
    assert curved.goal_s_m == pytest.approx(straight.goal_s_m, abs=0.5)
