"""Lanelet network -> planner road: curved, merging and splitting networks built here."""

from __future__ import annotations

import math

import numpy as np
import pytest
from commonroad.common.common_lanelet import LaneletType, LineMarking
from commonroad.scenario.intersection import Intersection, IntersectionIncomingElement

from cormcts_ros.planner.scene import MissionKind
from cormcts_ros.worlds.commonroad.lanelets import (
    HIGHWAY_FALLBACK_LIMIT_MPS,
    URBAN_FALLBACK_LIMIT_MPS,
    CommonRoadLanes,
)
from cormcts_ros.worlds.commonroad.road import road_along_route
from support.commonroad_networks import (
    WIDTH_M,
    arc,
    band,
    beside,
    link,
    network,
    offset,
    speed_sign,
    straight,
)

RADIUS_M = 200.0  # [m]


def _two_lanes(pieces: list[np.ndarray], first_id: int = 1):
    """Two parallel lanes along consecutive centre pieces (lane 0 on the pieces)."""
    rights = [band(first_id + 2 * k, c) for k, c in enumerate(pieces)]
    lefts = [band(first_id + 2 * k + 1, offset(c, WIDTH_M)) for k, c in enumerate(pieces)]
    for k in range(len(pieces)):
        beside(rights[k], lefts[k])
        if k:
            link(rights[k - 1], rights[k])
            link(lefts[k - 1], lefts[k])
    return rights, lefts


def test_curved_two_lane_road_keeps_its_bend_and_lanes():
    pieces, pose = [], (0.0, 0.0, 0.0)
    for _ in range(3):
        piece = arc(*pose, RADIUS_M, 100.0)
        pieces.append(piece)
        end = piece[-1] - piece[-2]
        pose = (float(piece[-1][0]), float(piece[-1][1]), math.atan2(end[1], end[0]))
    rights, lefts = _two_lanes(pieces)
    lanes = CommonRoadLanes(network(*rights, *lefts))
    route = lanes.route(rights[0].lanelet_id, {rights[-1].lanelet_id})
    built = road_along_route(lanes, route, (0.0, 0.0))
    assert built.road.lane_count == 2
    assert built.road.lane_center_d_m(1) == pytest.approx(WIDTH_M, abs=0.05)
    for lane in built.road.lanes:  # open behind the start, closed where the map ends
        assert math.isinf(lane.start_s_m)
        assert lane.end_s_m == pytest.approx(300.0, abs=0.5)
    assert built.mission.kind is MissionKind.DRIVE_ON
    assert built.start_s_m == pytest.approx(0.0, abs=0.05)
    kappa = built.frame.curvature_array(np.array([50.0, 150.0, 250.0]))
    assert kappa == pytest.approx(1.0 / RADIUS_M, rel=0.05)
    # a point on the left lane's centre, 120 m along the bend
    x, y = offset(pieces[1], WIDTH_M)[10]
    s, d = built.frame.to_road(float(x), float(y))
    assert d == pytest.approx(WIDTH_M, abs=0.05)
    assert s == pytest.approx(120.0, abs=0.5)


def test_merging_lane_ends_where_its_lanelets_do():
    """A right (acceleration) lane beside the main lane for 150 m, then only the main lane."""
    main = [
        band(1, straight(0, 0, 100)),
        band(2, straight(100, 0, 50)),
        band(3, straight(150, 0, 150)),
    ]
    for a, b in zip(main, main[1:]):
        link(a, b)
    merge = [band(11, straight(0, -WIDTH_M, 100)), band(12, straight(100, -WIDTH_M, 50))]
    link(merge[0], merge[1])
    beside(merge[0], main[0])
    beside(merge[1], main[1])
    lanes = CommonRoadLanes(network(*main, *merge))
    route = lanes.route(11, {3})  # from the merging lane onto the main road
    assert route[0] == 11 and route[-1] == 3
    built = road_along_route(lanes, route, (0.0, -WIDTH_M))
    road = built.road
    assert road.lane_count == 2
    assert road.lanes[0].end_s_m == pytest.approx(150.0, abs=0.5)  # the merge lane ends
    assert road.lanes[1].end_s_m == pytest.approx(300.0, abs=0.5)  # where the map ends
    assert road.continuing_lane_toward(0, 140.0) == 1
    assert built.start_d_m == pytest.approx(0.0, abs=0.05)
    assert built.lane_lanelet_ids[0] == (11, 12)


def test_a_lane_that_splits_off_begins_beside_the_road():
    """A left lane begins at 100 m (a widening), and an exit forks off to the right."""
    main = [
        band(1, straight(0, 0, 100)),
        band(2, straight(100, 0, 100)),
        band(3, straight(200, 0, 200)),
    ]
    for a, b in zip(main, main[1:]):
        link(a, b)
    added = [band(21, straight(100, WIDTH_M, 100)), band(22, straight(200, WIDTH_M, 200))]
    link(added[0], added[1])
    beside(main[1], added[0])
    beside(main[2], added[1])
    ramp = band(31, arc(200.0, 0.0, 0.0, -80.0, 60.0))  # bends away to the right
    link(main[1], ramp)
    lanes = CommonRoadLanes(network(*main, *added, ramp))
    drive_on = road_along_route(lanes, lanes.route(1, {22}), (0.0, 0.0))
    assert drive_on.road.lane_count == 2
    assert drive_on.road.lanes[1].start_s_m == pytest.approx(100.0, abs=0.5)
    assert drive_on.mission.kind is MissionKind.DRIVE_ON
    exit_route = lanes.route(1, {31})
    assert exit_route == [1, 2, 31]
    take_exit = road_along_route(lanes, exit_route, (0.0, 0.0))
    assert take_exit.mission.kind is MissionKind.TAKE_EXIT
    assert take_exit.mission.target_lane == 0
    assert take_exit.mission.close_s_m == pytest.approx(200.0, abs=0.5)  # the fork


def test_a_solid_line_blocks_the_neighbour_lane():
    right = band(1, straight(0, 0, 200), left_marking=LineMarking.SOLID)
    left = band(2, straight(0, WIDTH_M, 200), right_marking=LineMarking.SOLID)
    beside(right, left)
    lanes = CommonRoadLanes(network(right, left))
    assert lanes.lane_change_neighbour(1, "left") is None
    assert lanes.adjacent_neighbour(1, "left") == 2
    assert road_along_route(lanes, [1], (0.0, 0.0)).road.lane_count == 1


def test_speed_limits_come_from_signs_and_predecessors_else_the_fallback():
    first, second = band(1, straight(0, 0, 100)), band(2, straight(100, 0, 100))
    link(first, second)
    highway = band(3, straight(0, 50, 100), types={LaneletType.HIGHWAY})
    net = network(first, second, highway)
    speed_sign(net, 100, 22.0, {1})
    lanes = CommonRoadLanes(net)
    assert lanes.speed_limit_mps(1) == pytest.approx(22.0)
    assert lanes.speed_limit_mps(2) == pytest.approx(22.0)  # inherited from its predecessor
    assert lanes.speed_limit_mps(3) == pytest.approx(HIGHWAY_FALLBACK_LIMIT_MPS)
    lone = CommonRoadLanes(network(band(4, straight(0, 0, 50))))
    assert lone.speed_limit_mps(4) == pytest.approx(URBAN_FALLBACK_LIMIT_MPS)


def test_a_left_turn_of_an_intersection_becomes_the_turn_mission():
    rights, lefts = _two_lanes([straight(0, 0, 100), straight(100, 0, 50)])
    turn = band(50, arc(150.0, WIDTH_M, 0.0, 15.0, 15.0 * 0.5 * math.pi))
    straight_on = band(51, straight(150, 0, 30))
    link(lefts[-1], turn)
    link(rights[-1], straight_on)
    net = network(*rights, *lefts, turn, straight_on)
    incoming = IntersectionIncomingElement(
        60,
        incoming_lanelets={rights[-1].lanelet_id, lefts[-1].lanelet_id},
        successors_straight={51},
        successors_left={50},
    )
    net.add_intersection(Intersection(61, [incoming]))
    lanes = CommonRoadLanes(net)
    route = lanes.route(rights[0].lanelet_id, {50})
    built = road_along_route(lanes, route, (0.0, 0.0))
    assert built.mission.kind is MissionKind.TURN_LEFT
    assert built.road.intersection is not None
    assert built.road.intersection.stop_line_s_m == pytest.approx(150.0, abs=0.5)
    assert built.mission.target_lane == 1


def test_routes_change_lanes_only_where_allowed():
    rights, lefts = _two_lanes([straight(0, 0, 100), straight(100, 0, 100)])
    lanes = CommonRoadLanes(network(*rights, *lefts))
    # ids: lane 0 = 1, 3; lane 1 = 2, 4 (2 beside 1)
    assert lanes.route(1, {4}) in ([1, 2, 4], [1, 3, 4])
    assert lanes.lanelet_at(50.0, WIDTH_M + 0.5, 0.0) == 2
    assert lanes.lanelet_at(150.0, 0.5, 0.0) == 3
