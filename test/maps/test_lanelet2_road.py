"""Road windows from hand-built Lanelet2 maps: lanes and their ends, exits (a deceleration
lane and a fork), lane changes only where the line allows them, routing to a goal, and the
rolling window's anchors on a long route."""

from __future__ import annotations

import copy
import math
import subprocess
import sys

import numpy as np
import pytest
from lanelet2.core import AttributeMap, Lanelet, LaneletMap, LineString3d, Point3d

from cormcts_ros.maps.lanelet2_map import LoadedMap, MapError, route_to_goal
from cormcts_ros.maps.lanelet2_road import RoadWindowBuilder, WindowConfig
from cormcts_ros.maps.scenario_to_lanelet2 import scenario_map
from cormcts_ros.planner import MissionKind
from cormcts_ros.worlds.scenario import build_instance, load_scenario

LANE_WIDTH_M = 3.5  # [m]
SEGMENTS_M = ((0.0, 50.0), (50.0, 100.0), (100.0, 150.0), (150.0, 200.0), (200.0, 300.0))
POINT_STEP_M = 5.0  # [m]
RAMP_RADIUS_M = 60.0  # [m] the ramps bend away to the right at this radius
RAMP_LENGTH_M = 50.0  # [m]
EGO_X_M = 10.0  # [m] the ego's start on lane 0 (y = 0)
TOLERANCE_M = 0.05  # [m]


class MapMaker:
    """Lanelets along +x from points shared by position (so successors connect)."""

    def __init__(self) -> None:
        self.next_id = 1
        self.points: dict[tuple[float, float], Point3d] = {}
        self.lanelet_map = LaneletMap()

    def _id(self) -> int:
        self.next_id += 1
        return self.next_id

    def point(self, x_m: float, y_m: float) -> Point3d:
        key = (round(x_m, 6), round(y_m, 6))
        if key not in self.points:
            self.points[key] = Point3d(self._id(), x_m, y_m, 0.0)
        return self.points[key]

    def line(self, xy: list[tuple[float, float]], subtype: str) -> LineString3d:
        points = [self.point(x, y) for x, y in xy]
        return LineString3d(
            self._id(), points, AttributeMap({"type": "line_thin", "subtype": subtype})
        )

    def straight(self, y_m: float, x0_m: float, x1_m: float, subtype: str) -> LineString3d:
        count = max(1, math.ceil((x1_m - x0_m) / POINT_STEP_M))
        return self.line([(x, y_m) for x in np.linspace(x0_m, x1_m, count + 1)], subtype)

    def ramp(self, x0_m: float, y_left_m: float) -> tuple[LineString3d, LineString3d]:
        """Bounds of a lanelet bending away to the right from x0 (left bound at y_left)."""
        t = np.linspace(0.0, RAMP_LENGTH_M, 11)
        heading = -t / RAMP_RADIUS_M
        cx = x0_m + RAMP_RADIUS_M * np.sin(t / RAMP_RADIUS_M)
        cy = y_left_m - 0.5 * LANE_WIDTH_M - RAMP_RADIUS_M * (1.0 - np.cos(t / RAMP_RADIUS_M))
        bounds = []
        for offset in (0.5 * LANE_WIDTH_M, -0.5 * LANE_WIDTH_M):
            xy = list(zip(cx - offset * np.sin(heading), cy + offset * np.cos(heading)))
            bounds.append(self.line(xy, "solid"))
        return bounds[0], bounds[1]

    def lanelet(self, left: LineString3d, right: LineString3d) -> int:
        tags = {"type": "lanelet", "subtype": "road", "location": "urban", "one_way": "yes"}
        lanelet = Lanelet(self._id(), left, right, AttributeMap(tags))
        self.lanelet_map.add(lanelet)
        return lanelet.id

    def loaded(self) -> LoadedMap:
        return LoadedMap(self.lanelet_map, "local_xy", None)


def two_lanes(
    middle: tuple[str, ...] = ("dashed",) * 5, lane1_segments: int = 5, exit_kind: str = ""
) -> tuple[LoadedMap, dict[str, list[int]]]:
    """Two lanes (y = 0 and 3.5) over SEGMENTS_M; ``middle[k]`` is the shared bound's subtype
    on segment k; lane 1 has the first ``lane1_segments`` segments; ``exit_kind``: "" none,
    "lane" a deceleration lane right of lane 0 on segment 3 then a ramp, "fork" a lanelet
    branching off lane 0 at the end of segment 2."""
    maker = MapMaker()
    ids: dict[str, list[int]] = {"lane0": [], "lane1": [], "exit": []}
    y_right, y_mid, y_left = -0.5 * LANE_WIDTH_M, 0.5 * LANE_WIDTH_M, 1.5 * LANE_WIDTH_M
    for k, (x0, x1) in enumerate(SEGMENTS_M):
        has_lane1 = k < lane1_segments
        mid = maker.straight(y_mid, x0, x1, middle[k] if has_lane1 else "solid")
        decel = exit_kind == "lane" and k == 3
        right = maker.straight(y_right, x0, x1, "dashed" if decel else "solid")
        ids["lane0"].append(maker.lanelet(mid, right))
        if has_lane1:
            ids["lane1"].append(maker.lanelet(maker.straight(y_left, x0, x1, "solid"), mid))
        if decel:
            outer = maker.straight(y_right - LANE_WIDTH_M, x0, x1, "solid")
            ids["exit"].append(maker.lanelet(right, outer))
            ids["exit"].append(maker.lanelet(*maker.ramp(x1, y_right)))
    if exit_kind == "fork":
        ids["exit"].append(maker.lanelet(*maker.ramp(SEGMENTS_M[2][1], y_mid)))
    return maker.loaded(), ids


def _route(ids: dict[str, list[int]], exit_from: int | None = None) -> list[int]:
    """Lane 0 from its first lanelet; with ``exit_from``, up to that segment then the exit."""
    if exit_from is None:
        return ids["lane0"]
    return ids["lane0"][: exit_from + 1] + ids["exit"]


def test_two_lanes_the_left_one_ending() -> None:
    loaded, ids = two_lanes(lane1_segments=2)
    window = RoadWindowBuilder(loaded, _route(ids)).window(EGO_X_M, 0.0)
    road = window.road
    assert road.lane_count == 2
    assert [lane.width_m for lane in road.lanes] == pytest.approx(
        [LANE_WIDTH_M] * 2, abs=TOLERANCE_M
    )
    assert road.lanes[0].end_s_m == pytest.approx(300.0 - EGO_X_M)  # the map ends there
    assert road.lanes[1].end_s_m == pytest.approx(100.0 - EGO_X_M, abs=TOLERANCE_M)
    assert road.lane_center_d_m(1) == pytest.approx(LANE_WIDTH_M, abs=TOLERANCE_M)
    assert window.lane_lanelet_ids == (tuple(ids["lane0"]), tuple(ids["lane1"]))
    assert window.mission.kind is MissionKind.DRIVE_ON
    assert road.exits == () and road.intersection is None
    assert window.frame.to_road(60.0, LANE_WIDTH_M) == pytest.approx(
        (50.0, LANE_WIDTH_M), abs=1e-6
    )
    short = RoadWindowBuilder(loaded, _route(ids)).window(EGO_X_M, 0.0, ahead_m=200.0)
    assert short.road.lanes[0].end_s_m == math.inf  # the map goes on past the window


def test_a_deceleration_lane_branching_right_is_the_exit_the_route_takes() -> None:
    loaded, ids = two_lanes(exit_kind="lane")
    window = RoadWindowBuilder(loaded, _route(ids, exit_from=3)).window(EGO_X_M, 0.0)
    road = window.road
    assert road.lane_count == 2  # the deceleration lane is the exit, not a lane
    assert all(ids["exit"][0] not in lane for lane in window.lane_lanelet_ids)
    (ramp,) = road.exits
    assert ramp.from_lane == 0
    assert ramp.diverge_start_s_m == pytest.approx(150.0 - EGO_X_M, abs=TOLERANCE_M)
    assert ramp.diverge_end_s_m == pytest.approx(200.0 - EGO_X_M, abs=TOLERANCE_M)
    assert window.mission.kind is MissionKind.TAKE_EXIT
    assert window.mission.target_lane == 0
    assert window.mission.open_s_m == pytest.approx(ramp.diverge_start_s_m)
    assert window.ego_off_road_m == 0.0
    in_exit_lane = RoadWindowBuilder(loaded, _route(ids, exit_from=3)).window(175.0, -LANE_WIDTH_M)
    assert in_exit_lane.ego_off_road_m == pytest.approx(0.5 * LANE_WIDTH_M, abs=TOLERANCE_M)
    # the same map driven straight on: the exit is still there, the mission is drive_on
    straight_on = RoadWindowBuilder(loaded, _route(ids)).window(EGO_X_M, 0.0)
    assert len(straight_on.road.exits) == 1
    assert straight_on.mission.kind is MissionKind.DRIVE_ON


def test_a_fork_to_the_right_is_an_exit_just_before_it() -> None:
    loaded, ids = two_lanes(lane1_segments=2, exit_kind="fork")
    window = RoadWindowBuilder(loaded, _route(ids, exit_from=2)).window(EGO_X_M, 0.0)
    (ramp,) = window.road.exits
    assert ramp.from_lane == 0
    assert ramp.diverge_end_s_m == pytest.approx(150.0 - EGO_X_M, abs=TOLERANCE_M)
    assert ramp.diverge_start_s_m < ramp.diverge_end_s_m
    assert window.mission.kind is MissionKind.TAKE_EXIT
    # the road continues straight on past the fork, not along the branch
    assert window.road.lanes[0].end_s_m == pytest.approx(300.0 - EGO_X_M)
    assert ids["lane0"][3] in window.lane_lanelet_ids[0]


def test_lane_changes_are_not_offered_across_a_solid_line() -> None:
    dashed, dashed_ids = two_lanes()
    assert RoadWindowBuilder(dashed, _route(dashed_ids)).window(EGO_X_M, 0.0).road.lane_count == 2
    solid, solid_ids = two_lanes(middle=("solid",) * 5)
    window = RoadWindowBuilder(solid, _route(solid_ids)).window(EGO_X_M, 0.0)
    assert window.road.lane_count == 1
    assert set(window.blocked_lanelet_ids) == set(solid_ids["lane1"])
    # dashed for two segments, then solid: the left lane is a lane only up to the solid line
    mixed, mixed_ids = two_lanes(middle=("dashed", "dashed", "solid", "solid", "solid"))
    window = RoadWindowBuilder(mixed, _route(mixed_ids)).window(EGO_X_M, 0.0)
    assert window.road.lane_count == 2
    assert window.road.lanes[1].end_s_m == pytest.approx(100.0 - EGO_X_M, abs=TOLERANCE_M)
    assert set(window.blocked_lanelet_ids) == set(mixed_ids["lane1"][2:])


def test_routing_to_a_goal_position() -> None:
    loaded, ids = two_lanes(exit_kind="lane")
    ramp = loaded.geometry(ids["exit"][1]).centerline_m[-2]
    builder = RoadWindowBuilder(loaded, goal_xy_m=(float(ramp[0]), float(ramp[1])))
    assert builder.route_lanelet_ids == ()
    window = builder.window(EGO_X_M, 0.0)
    route = builder.route_lanelet_ids
    assert route[0] == ids["lane0"][0] and route[-2:] == tuple(ids["exit"])
    assert window.mission.kind is MissionKind.TAKE_EXIT
    builder.set_goal((250.0, LANE_WIDTH_M))  # a new goal: routed from the ego's next position
    window = builder.window(EGO_X_M + 5.0, 0.0)
    assert builder.route_lanelet_ids[-1] == ids["lane1"][-1]
    assert window.mission.kind is MissionKind.DRIVE_ON and window.station_shift_m is None
    # a goal in the left lane: the route changes lanes (the map allows it)
    to_left = route_to_goal(loaded, (EGO_X_M, 0.0), (250.0, LANE_WIDTH_M))
    assert to_left[0] == ids["lane0"][0] and to_left[-1] == ids["lane1"][-1]
    assert set(to_left) & set(ids["lane1"]) and loaded.relation(to_left[0], to_left[1])
    solid, solid_ids = two_lanes(middle=("solid",) * 5)
    with pytest.raises(MapError, match="no route"):
        route_to_goal(solid, (EGO_X_M, 0.0), (250.0, LANE_WIDTH_M))


def test_a_route_that_does_not_connect_is_rejected() -> None:
    loaded, ids = two_lanes()
    with pytest.raises(MapError, match="neither follows"):
        RoadWindowBuilder(loaded, [ids["lane0"][0], ids["lane0"][2]])
    with pytest.raises(MapError, match="not in the map"):
        RoadWindowBuilder(loaded, [123456])


def _long_curved_road(length_m: float):  # noqa: ANN202 - (LoadedMap, route, instance)
    data = copy.deepcopy(dict(load_scenario("open_road_curved").data))
    data["geometry"] = dict(data["geometry"], length_m=length_m, arc_length_m=600.0)
    instance = build_instance("long", data, seed=None)
    converted = scenario_map(instance)
    return LoadedMap(converted.lanelet_map, "local_xy", None), converted.route_ids, instance


def test_re_anchoring_far_along_a_long_route_keeps_s_bounded_and_lanes_stable() -> None:
    loaded, route, instance = _long_curved_road(3100.0)
    lane_of = {}  # lanelet -> lane by where its centre lies on the scenario's road
    for lanelet in loaded.lanelet_map.laneletLayer:
        mid = loaded.geometry(lanelet.id).centerline_m[5]
        lane_of[lanelet.id] = instance.road.lane_at_d(instance.frame.to_road(*mid)[1])
    config = WindowConfig(reanchor_after_m=400.0)
    builder = RoadWindowBuilder(loaded, route, config=config)
    previous = None
    anchors = set()
    for ego_s in np.arange(0.0, 2800.0, 7.0):
        x, y, _ = instance.frame.to_world(float(ego_s), 0.0)
        window = builder.window(x, y)
        anchors.add(window.anchor_id)
        assert -1.0 <= window.ego_s_m <= config.reanchor_after_m + 7.0
        assert window.start_s_m >= -120.0 and window.end_s_m <= config.reanchor_after_m + 320.0
        assert window.road.lane_count == 2
        for lane, lanelets in enumerate(window.lane_lanelet_ids):
            assert {lane_of[i] for i in lanelets} == {lane}
        probe_x, probe_y, _ = instance.frame.to_world(float(ego_s) + 60.0, LANE_WIDTH_M)
        if previous is not None:  # a fixed world point: s moves by exactly the shift
            assert window.station_shift_m is not None
            s_now, d_now = window.frame.to_road(probe_x, probe_y)
            s_before, d_before = previous.frame.to_road(probe_x, probe_y)
            assert s_now == pytest.approx(s_before + window.station_shift_m, abs=1e-6)
            assert d_now == pytest.approx(d_before, abs=1e-6)
            assert (window.station_shift_m == 0.0) == (window.anchor_id == previous.anchor_id)
        previous = window
    assert len(anchors) >= 6
    builder.reanchor()
    x, y, _ = instance.frame.to_world(2800.0, 0.0)
    window = builder.window(x, y)
    assert window.anchor_id not in anchors and window.ego_s_m == pytest.approx(0.0, abs=1e-6)
    assert window.station_shift_m == pytest.approx(-(previous.ego_s_m + 7.0), abs=0.1)


def test_past_the_exit_the_window_follows_the_ramp() -> None:
    """Once the ego is on the ramp (the route's next leg) the road is the ramp's, with new
    stations; until then it is the main road with the exit ahead."""
    loaded, ids = two_lanes(exit_kind="lane")
    builder = RoadWindowBuilder(loaded, _route(ids, exit_from=3))
    for x, y in ((EGO_X_M, 0.0), (120.0, 0.0), (175.0, -LANE_WIDTH_M)):
        window = builder.window(x, y)
        assert window.leg_index == 0 and window.mission.kind is MissionKind.TAKE_EXIT
    ramp_point = loaded.geometry(ids["exit"][1]).centerline_m[3]
    window = builder.window(*ramp_point)
    assert window.leg_index == 1 and window.station_shift_m is None
    assert window.mission.kind is MissionKind.DRIVE_ON
    assert window.lane_of_lanelet(ids["exit"][1]) == 0
    assert window.road.lane_count == 1  # the main road's lanes ended behind the ego
    assert window.ego_d_m == pytest.approx(0.0, abs=TOLERANCE_M)


def test_the_map_modules_import_no_ros() -> None:
    probe = (
        "import sys, cormcts_ros.maps.lanelet2_road, cormcts_ros.maps.scenario_to_lanelet2;"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rcl_interfaces')))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
