"""The planner's road from a network the harness did not generate (test/data/sumo/highway_ramps):
bands, lane starts and ends, the exit window, widths, speed limits, the curved frame."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from support.sumo import require_sumo

require_sumo()
pytestmark = pytest.mark.sumo

from cormcts_ros.planner import ConfigError, MissionKind, ReferenceLineFrame  # noqa: E402
from cormcts_ros.worlds.sumo.route_road import (  # noqa: E402
    EXIT_WINDOW_M,
    GOAL_BEFORE_EDGE_END_M,
    band_centres_d_m,
    read_net,
    route_road,
)

NET_FILE = Path(__file__).parents[2] / "data" / "sumo" / "highway_ramps" / "highway_ramps.net.xml"
EXIT_ROUTE = ("approach", "merge", "mid", "diverge", "off_ramp")
DRIVE_ON_ROUTE = ("approach", "merge", "mid", "diverge", "main_out")
RAMP_ROUTE = ("on_ramp", "merge", "mid", "diverge", "main_out")
MAIN_MPS, RAMP_MPS = 22.22, 16.67  # [m/s] as in highway_ramps.edg.xml
MAIN_W, AUX_W = 3.75, 3.5  # [m]
CENTRE_TOLERANCE_M = 0.1  # [m] the acceptance of the issue
SAMPLE_STEP_M = 1.0  # [m] lane shapes are checked at points this far apart (not only vertices)
BEND_RAD = 500.0 / 400.0 - 400.0 / 600.0  # [rad] the median: 400 m at R -600, 500 m at R 400


@pytest.fixture(scope="module")
def net():
    return read_net(NET_FILE)


def _start_station(net, frame, edge_id: str, lane: int) -> float:
    x, y = net.getEdge(edge_id).getLane(lane).getShape()[0]
    return frame.to_road(x, y)[0]


def _end_station(net, frame, edge_id: str, lane: int) -> float:
    x, y = net.getEdge(edge_id).getLane(lane).getShape()[-1]
    return frame.to_road(x, y)[0]


def test_bands_lane_starts_and_ends(net) -> None:
    road_of_route = route_road(net, EXIT_ROUTE)
    frame = road_of_route.frame
    assert isinstance(frame, ReferenceLineFrame)
    assert road_of_route.band_offsets == {
        "approach": 1,
        "merge": 0,
        "mid": 1,
        "diverge": 0,
        "main_out": 1,
    }
    on_approach = road_of_route.road_at(100.0)
    assert on_approach.lane_count == 3
    accel = on_approach.lanes[0]  # the on-ramp's acceleration lane, ahead
    assert accel.start_s_m == pytest.approx(_start_station(net, frame, "merge", 0))
    assert accel.end_s_m == pytest.approx(_end_station(net, frame, "merge", 0))
    for band in (1, 2):
        lane = on_approach.lanes[band]
        assert (lane.start_s_m, lane.end_s_m) == (-math.inf, math.inf)
    on_mid = road_of_route.road_at(900.0)  # past the acceleration lane: the deceleration lane
    decel = on_mid.lanes[0]
    assert decel.start_s_m == pytest.approx(_start_station(net, frame, "diverge", 0))
    assert decel.end_s_m == pytest.approx(_end_station(net, frame, "diverge", 0))
    assert decel.start_s_m > accel.end_s_m + 500.0


def test_exit_window_and_mission(net) -> None:
    road_of_route = route_road(net, EXIT_ROUTE)
    split = _end_station(net, road_of_route.frame, "diverge", 0)
    (ramp,) = road_of_route.road.exits
    assert ramp.from_lane == 0 and ramp.name == "off_ramp"
    assert ramp.diverge_end_s_m == pytest.approx(split)
    assert ramp.diverge_start_s_m == pytest.approx(split - EXIT_WINDOW_M)
    mission = road_of_route.mission
    assert mission.kind is MissionKind.TAKE_EXIT and mission.target_lane == 0
    assert (mission.open_s_m, mission.close_s_m) == (ramp.diverge_start_s_m, split)
    roles = road_of_route.roles
    assert roles.approach_edge == "diverge" and roles.decision_node == "split"
    assert roles.mission_edges == ("off_ramp",) and roles.miss_edges == ("main_out",)
    assert roles.lane_routes == (EXIT_ROUTE, DRIVE_ON_ROUTE, DRIVE_ON_ROUTE)
    assert ("on_ramp", 1) in roles.entries and roles.entries[0] == ("approach", 2)


def test_drive_on_route_and_goal(net) -> None:
    road_of_route = route_road(net, DRIVE_ON_ROUTE)
    assert road_of_route.mission.kind is MissionKind.DRIVE_ON and not road_of_route.road.exits
    end = _end_station(net, road_of_route.frame, "main_out", 0)
    assert road_of_route.goal_s_m == pytest.approx(end - GOAL_BEFORE_EDGE_END_M)
    # a goal edge before the end cuts the route there
    early = route_road(net, DRIVE_ON_ROUTE, goal_edge="mid")
    assert early.roles.route == ("approach", "merge", "mid")
    assert early.goal_s_m == pytest.approx(
        _end_station(net, early.frame, "mid", 0) - GOAL_BEFORE_EDGE_END_M
    )


def test_widths_and_speed_limits_per_lane(net) -> None:
    road_of_route = route_road(net, EXIT_ROUTE)
    in_decel = road_of_route.road_at(1300.0)
    assert [lane.width_m for lane in in_decel.lanes] == [AUX_W, MAIN_W, MAIN_W]
    assert [lane.speed_limit_mps for lane in in_decel.lanes] == pytest.approx(
        [RAMP_MPS, MAIN_MPS, MAIN_MPS]
    )
    in_accel = road_of_route.road_at(500.0)
    assert [lane.speed_limit_mps for lane in in_accel.lanes] == pytest.approx([MAIN_MPS] * 3)
    from_ramp = route_road(net, RAMP_ROUTE)
    on_ramp = from_ramp.road_at(100.0)
    assert on_ramp.speed_limit_mps(0) == pytest.approx(RAMP_MPS)
    assert on_ramp.lanes[1].start_s_m == pytest.approx(
        _start_station(net, from_ramp.frame, "merge", 1)
    )


def _dense(shape: np.ndarray) -> np.ndarray:
    steps = np.hypot(*np.diff(shape, axis=0).T)
    along = np.concatenate(([0.0], np.cumsum(steps)))
    at = np.arange(0.0, along[-1], SAMPLE_STEP_M)
    return np.column_stack((np.interp(at, along, shape[:, 0]), np.interp(at, along, shape[:, 1])))


@pytest.mark.parametrize("route", [EXIT_ROUTE, RAMP_ROUTE])
def test_the_frame_puts_every_lane_centre_on_its_band_on_the_curves(net, route) -> None:
    road_of_route = route_road(net, route)
    frame = road_of_route.frame
    if route[0] == "approach":
        turn_rad = frame.line.heading_rad[-1] - frame.line.heading_rad[0]
        assert turn_rad == pytest.approx(BEND_RAD, abs=0.05), "the road bends (-38, then +72 deg)"
    worst = 0.0
    for piece in road_of_route.pieces:
        points = _dense(np.asarray(net.getLane(f"{piece.edge_id}_{piece.lane_index}").getShape()))
        s, d = frame.to_road_array(points[:, 0], points[:, 1])
        widths = [lane.width_m for lane in road_of_route.road_at(float(np.median(s))).lanes]
        worst = max(worst, float(np.abs(d - band_centres_d_m(widths)[piece.band]).max()))
    assert worst <= CENTRE_TOLERANCE_M
    assert road_of_route.lane_offset_error_m <= CENTRE_TOLERANCE_M


def test_lane_positions_and_stations_invert(net) -> None:
    road_of_route = route_road(net, EXIT_ROUTE)
    piece = road_of_route.piece("mid", 1)
    for pos in (0.0, 100.0, 350.0):
        assert piece.lane_position_m(piece.station_m(pos)) == pytest.approx(pos, abs=0.01)
    assert road_of_route.locate(2, piece.station_m(100.0)) is piece


def test_bad_routes_are_clear_errors(net) -> None:
    with pytest.raises(ConfigError, match="not an edge"):
        route_road(net, ("approach", "nowhere"))
    with pytest.raises(ConfigError, match="no connection"):
        route_road(net, ("approach", "mid"))
    with pytest.raises(ConfigError, match="not on the route"):
        route_road(net, DRIVE_ON_ROUTE, goal_edge="off_ramp")
