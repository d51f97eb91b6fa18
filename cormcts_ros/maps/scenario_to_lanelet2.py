"""Scenario file -> Lanelet2 map (.osm), and the route of the scenario's mission.

``python -m cormcts_ros.scenario_to_lanelet2 SCENARIO OUT.osm`` (SCENARIO: a shipped name
such as ``exit_curved`` or a path) writes the map and prints the route's lanelet ids on
one line, comma-separated.

The map follows the scenario's reference line (straight, or its ``geometry`` section):

- lanelets about LANELET_LENGTH_M long, also split at every lane start/end, exit window
  and stop line; bound points every POINT_SPACING_M;
- bounds shared by neighbouring lanes: ``type=line_thin, subtype=dashed`` (lane changes
  allowed); road edges ``line_thin`` ``solid``; a lane drop ends its lanelet;
- an exit: a deceleration lanelet right of its lane over the exit's window (dashed
  between them), then a ramp lanelet bending away to the right;
- an intersection: the left-turn lane's lanelet ends at the stop line and is followed by a
  90 degree turn lanelet (``turn_direction=left``) and a cross-road lanelet; the other
  lanes cross the intersection in lanelets tagged ``turn_direction=straight``;
- lanelet tags: ``type=lanelet``, ``subtype=road`` (``highway`` from
  HIGHWAY_MIN_SPEED_KPH), ``location=urban`` (``nonurban`` above URBAN_MAX_SPEED_KPH),
  ``one_way=yes``, ``speed_limit`` [km/h];
- points carry ``local_x`` / ``local_y`` (the scenario's world frame, metres) and
  lat/lon from ``UtmProjector`` about DEFAULT_ORIGIN_LAT_LON_DEG.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import lanelet2
import lanelet2.routing
import lanelet2.traffic_rules
import numpy as np
from lanelet2.core import AttributeMap, Lanelet, LaneletMap, LineString3d, Point3d
from lanelet2.io import Origin
from lanelet2.projection import UtmProjector

from cormcts_ros.maps.lanelet2_map import LOCAL_X_TAG, LOCAL_Y_TAG, MapError
from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.reference_line import ReferenceLineFrame
from cormcts_ros.planner.road import ExitRamp, Lane, Road, RoadFrame
from cormcts_ros.planner.scene import MissionKind
from cormcts_ros.worlds.scenario import (
    GEOMETRY_LENGTH_M,
    GEOMETRY_START_S_M,
    KPH_PER_MPS,
    ScenarioInstance,
    load_scenario,
)

LANELET_LENGTH_M = 50.0  # [m] lanelets are split about this often
POINT_SPACING_M = 2.0  # [m] at most this between bound points
MIN_PIECE_M = 15.0  # [m] a regular split this close to a feature station is dropped
STATION_EPS_M = 1e-6  # [m]
RAMP_LENGTH_M = 60.0  # [m] of the ramp lanelet after the exit window
RAMP_RADIUS_M = 80.0  # [m] the ramp bends away from the road's own curvature at this radius
TURN_RADIUS_M = 15.0  # [m] centre line of the left-turn lanelet
TURN_ANGLE_RAD = 0.5 * math.pi  # [rad]
CROSS_ROAD_LENGTH_M = 50.0  # [m] of the lanelet after the turn
INTERSECTION_LENGTH_M = 20.0  # [m] straight-on lanelets across the intersection
HIGHWAY_MIN_SPEED_KPH = 80.0  # [km/h] subtype=highway from this limit on
URBAN_MAX_SPEED_KPH = 60.0  # [km/h] location=urban up to this limit
DEFAULT_ORIGIN_LAT_LON_DEG = (49.0, 8.4)  # [deg] lat/lon of the map frame's origin


@dataclass(frozen=True)
class ConvertedMap:
    """The map of a scenario and the lanelet ids of its mission's route."""

    lanelet_map: LaneletMap
    route_ids: tuple[int, ...]


@dataclass
class _Builder:
    """Points shared by key, lanelets and linestrings with ids from one counter."""

    frame: RoadFrame
    next_id: int = 1
    points: dict[tuple, Point3d] = field(default_factory=dict)
    bounds: dict[tuple[int, int], LineString3d] = field(default_factory=dict)  # (j, piece)
    lanelet_map: LaneletMap = field(default_factory=LaneletMap)

    def new_id(self) -> int:
        self.next_id += 1
        return self.next_id - 1

    def point_xy(self, key: tuple, x_m: float, y_m: float) -> Point3d:
        point = self.points.get(key)
        if point is None:
            point = Point3d(self.new_id(), float(x_m), float(y_m), 0.0)
            point.attributes[LOCAL_X_TAG] = f"{x_m:.6f}"
            point.attributes[LOCAL_Y_TAG] = f"{y_m:.6f}"
            self.points[key] = point
        return point

    def road_point(self, key: object, s_m: float, d_m: float) -> Point3d:
        x, y, _ = self.frame.to_world(s_m, d_m)
        return self.point_xy((key, round(s_m, 6)), x, y)

    def line(self, points: list[Point3d], subtype: str) -> LineString3d:
        return LineString3d(
            self.new_id(), points, AttributeMap({"type": "line_thin", "subtype": subtype})
        )

    def lanelet(self, left: LineString3d, right: LineString3d, tags: dict[str, str]) -> Lanelet:
        lanelet = Lanelet(self.new_id(), left, right, AttributeMap(tags))
        self.lanelet_map.add(lanelet)
        return lanelet


# --- the road ---------------------------------------------------------------------------


def scenario_map(instance: ScenarioInstance) -> ConvertedMap:
    """The Lanelet2 map of a scenario instance and its route (module docstring)."""
    start_s, end_s = _station_range(instance)
    road = instance.road
    stations = _split_stations(instance, start_s, end_s)
    builder = _Builder(instance.frame)
    lanes = _lane_lanelets(builder, road, stations)
    special = {}
    if road.exits:
        special["exit"] = _exit_lanelets(builder, road, stations)
    if road.intersection is not None:
        special["turn"] = _turn_lanelets(builder, road)
    route = _mission_route(builder, instance, lanes, stations, special)
    return ConvertedMap(builder.lanelet_map, route)


def _station_range(instance: ScenarioInstance) -> tuple[float, float]:
    """Stations the map covers: the reference line's (a straight road: the defaults)."""
    frame = instance.frame
    if isinstance(frame, ReferenceLineFrame):
        return frame.line.start_s_m, frame.line.end_s_m
    return GEOMETRY_START_S_M, GEOMETRY_START_S_M + GEOMETRY_LENGTH_M


def _feature_stations(instance: ScenarioInstance) -> list[float]:
    road = instance.road
    features = [s for lane in road.lanes for s in (lane.start_s_m, lane.end_s_m)]
    for ramp in road.exits:
        features += [ramp.diverge_start_s_m, ramp.diverge_end_s_m]
    if road.intersection is not None:
        stop = road.intersection.stop_line_s_m
        features += [stop, stop + INTERSECTION_LENGTH_M]
    return [s for s in features if math.isfinite(s)]


def _split_stations(instance: ScenarioInstance, start_s: float, end_s: float) -> list[float]:
    """Lanelet boundaries: every LANELET_LENGTH_M and at every feature station."""
    features = sorted({s for s in _feature_stations(instance) if start_s < s < end_s})
    count = max(1, round((end_s - start_s) / LANELET_LENGTH_M))
    grid = [start_s + (end_s - start_s) * i / count for i in range(count + 1)]
    keep = [
        s
        for s in grid
        if s in (start_s, end_s) or all(abs(s - f) >= MIN_PIECE_M for f in features)
    ]
    return sorted(set(keep) | set(features))


def _boundary_d_m(road: Road, j: int) -> float:
    """Lateral position of boundary j (0: right edge of lane 0; j: left edge of lane j-1)."""
    if j == 0:
        return -0.5 * road.lanes[0].width_m
    return road.lane_center_d_m(j - 1) + 0.5 * road.lanes[j - 1].width_m


def _lane_on(lane: Lane, s_a: float, s_b: float) -> bool:
    return lane.start_s_m <= s_a + STATION_EPS_M and s_b <= lane.end_s_m + STATION_EPS_M


def _piece_stations(s_a: float, s_b: float) -> np.ndarray:
    count = max(1, math.ceil((s_b - s_a) / POINT_SPACING_M - 1e-9))
    return np.linspace(s_a, s_b, count + 1)


def _road_line(
    builder: _Builder, key: object, d_m: float, s_a: float, s_b: float, subtype: str
) -> LineString3d:
    points = [builder.road_point(key, float(s), d_m) for s in _piece_stations(s_a, s_b)]
    return builder.line(points, subtype)


def _lanelet_tags(speed_limit_mps: float, turn_direction: str = "") -> dict[str, str]:
    kph = round(speed_limit_mps * KPH_PER_MPS, 3)
    tags = {
        "type": "lanelet",
        "subtype": "highway" if kph >= HIGHWAY_MIN_SPEED_KPH else "road",
        "location": "urban" if kph <= URBAN_MAX_SPEED_KPH else "nonurban",
        "one_way": "yes",
        "speed_limit": f"{kph:g}",
    }
    if turn_direction:
        tags["turn_direction"] = turn_direction
    return tags


def _exit_window(road: Road, s_a: float, s_b: float) -> int | None:
    """The lane an exit's deceleration lanelet lies beside on [s_a, s_b], if any."""
    for ramp in road.exits:
        if ramp.diverge_start_s_m <= s_a + STATION_EPS_M and s_b <= (
            ramp.diverge_end_s_m + STATION_EPS_M
        ):
            return ramp.from_lane
    return None


def _lane_lanelets(
    builder: _Builder, road: Road, stations: list[float]
) -> dict[tuple[int, int], Lanelet]:
    """Lanelets of the scenario's lanes: (lane, piece index) -> lanelet."""
    lanelets: dict[tuple[int, int], Lanelet] = {}
    stop = road.intersection.stop_line_s_m if road.intersection is not None else None
    for piece, (s_a, s_b) in enumerate(zip(stations[:-1], stations[1:])):
        present = [_lane_on(lane, s_a, s_b) for lane in road.lanes]
        exit_lane = _exit_window(road, s_a, s_b)
        for j in range(road.lane_count + 1):
            right_lane = j > 0 and present[j - 1]
            left_lane = j < road.lane_count and present[j]
            if not (right_lane or left_lane):
                continue
            shared = (right_lane and left_lane) or (j == exit_lane and left_lane)
            builder.bounds[(j, piece)] = _road_line(
                builder, j, _boundary_d_m(road, j), s_a, s_b, "dashed" if shared else "solid"
            )
        crossing = stop is not None and abs(s_a - stop) < STATION_EPS_M
        for i, lane in enumerate(road.lanes):
            if present[i]:
                tags = _lanelet_tags(lane.speed_limit_mps, "straight" if crossing else "")
                lanelets[(i, piece)] = builder.lanelet(
                    builder.bounds[(i + 1, piece)], builder.bounds[(i, piece)], tags
                )
    return lanelets


def _exit_lanelets(builder: _Builder, road: Road, stations: list[float]) -> list[Lanelet]:
    """Per exit: its deceleration lanelets (one per piece of the window, sharing the
    lane's right bound), then the ramp; returns the ramps, in the order of the exits."""
    ramps: list[Lanelet] = []
    for ramp in road.exits:
        lane = road.lanes[ramp.from_lane]
        d_left = _boundary_d_m(road, ramp.from_lane)
        d_right = d_left - lane.width_m
        tags = _lanelet_tags(lane.speed_limit_mps)
        for piece, (s_a, s_b) in enumerate(zip(stations[:-1], stations[1:])):
            if _exit_window(road, s_a, s_b) != ramp.from_lane:
                continue
            left = builder.bounds[(ramp.from_lane, piece)]
            right = _road_line(builder, ("exit", ramp.name), d_right, s_a, s_b, "solid")
            builder.lanelet(left, right, tags)
        ramps.append(_ramp_lanelet(builder, ramp, d_left, d_right, tags))
    return ramps


def _arc_points(
    x0: float, y0: float, heading: float, curvature: float, length_m: float, offset_m: float
) -> list[tuple[float, float]]:
    """Points every POINT_SPACING_M on a constant-curvature curve from a pose, shifted
    ``offset_m`` to its left."""
    t = np.linspace(0.0, length_m, max(2, math.ceil(length_m / POINT_SPACING_M) + 1))
    theta = heading + curvature * t
    if abs(curvature) < 1e-12:
        x, y = x0 + t * math.cos(heading), y0 + t * math.sin(heading)
    else:
        x = x0 + (np.sin(theta) - math.sin(heading)) / curvature
        y = y0 - (np.cos(theta) - math.cos(heading)) / curvature
    return list(zip(x - offset_m * np.sin(theta), y + offset_m * np.cos(theta)))


def _curve_lanelet(
    builder: _Builder,
    start_left: Point3d,
    start_right: Point3d,
    pose: tuple[float, float, float],
    curvature: float,
    length_m: float,
    width_m: float,
    tags: dict[str, str],
    key: str,
) -> Lanelet:
    """A lanelet along a constant-curvature centre line, starting at two existing points."""
    x0, y0, heading = pose
    lines = []
    for side, first, offset in (
        ("l", start_left, 0.5 * width_m),
        ("r", start_right, -0.5 * width_m),
    ):
        xy = _arc_points(x0, y0, heading, curvature, length_m, offset)
        points = [first] + [
            builder.point_xy((key, side, k), x, y) for k, (x, y) in enumerate(xy[1:], start=1)
        ]
        lines.append(builder.line(points, "solid"))
    return builder.lanelet(lines[0], lines[1], tags)


def _ramp_lanelet(
    builder: _Builder, ramp: ExitRamp, d_left: float, d_right: float, tags: dict[str, str]
) -> Lanelet:
    """The ramp after an exit window: bending away to the right of the road."""
    frame = builder.frame
    s_m = ramp.diverge_end_s_m
    x, y, heading = frame.to_world(s_m, 0.5 * (d_left + d_right))
    return _curve_lanelet(
        builder,
        builder.road_point(ramp.from_lane, s_m, d_left),  # the gore: the lane's bound point
        builder.road_point(("exit", ramp.name), s_m, d_right),
        (x, y, heading),
        _road_curvature(frame, s_m) - 1.0 / RAMP_RADIUS_M,
        RAMP_LENGTH_M,
        d_left - d_right,
        tags,
        f"ramp_{ramp.name}",
    )


def _road_curvature(frame: RoadFrame, s_m: float) -> float:
    return float(frame.curvature_array(np.array([s_m]))[0])


def _turn_lanelets(builder: _Builder, road: Road) -> list[Lanelet]:
    """The left turn at the stop line (turn_direction=left), then the cross road."""
    inter = road.intersection
    lane_index = inter.left_turn_lane
    lane = road.lanes[lane_index]
    stop = inter.stop_line_s_m
    d_center = road.lane_center_d_m(lane_index)
    x, y, heading = builder.frame.to_world(stop, d_center)
    tags = _lanelet_tags(lane.speed_limit_mps, "left")
    turn = _curve_lanelet(
        builder,
        builder.road_point(lane_index + 1, stop, _boundary_d_m(road, lane_index + 1)),
        builder.road_point(lane_index, stop, _boundary_d_m(road, lane_index)),
        (x, y, heading),
        1.0 / TURN_RADIUS_M,
        TURN_RADIUS_M * TURN_ANGLE_RAD,
        lane.width_m,
        tags,
        "turn",
    )
    end_left = turn.leftBound[len(turn.leftBound) - 1]
    end_right = turn.rightBound[len(turn.rightBound) - 1]
    cx = 0.5 * (end_left.x + end_right.x)
    cy = 0.5 * (end_left.y + end_right.y)
    cross = _curve_lanelet(
        builder,
        end_left,
        end_right,
        (cx, cy, heading + TURN_ANGLE_RAD),
        0.0,
        CROSS_ROAD_LENGTH_M,
        lane.width_m,
        _lanelet_tags(lane.speed_limit_mps),
        "cross",
    )
    return [turn, cross]


# --- the route ------------------------------------------------------------------------


def _mission_route(
    builder: _Builder,
    instance: ScenarioInstance,
    lanes: dict[tuple[int, int], Lanelet],
    stations: list[float],
    special: dict[str, list[Lanelet]],
) -> tuple[int, ...]:
    """Lanelet ids from the ego's lanelet to the mission's goal (Lanelet2 routing)."""
    piece = max(0, int(np.searchsorted(stations, instance.ego_s_m, side="right")) - 1)
    piece = min(piece, len(stations) - 2)
    start = lanes.get((instance.ego_lane, piece))
    if start is None:
        raise MapError(f"converter: the ego's lane {instance.ego_lane} has no lanelet there")
    kind = instance.mission.kind
    if kind is MissionKind.TAKE_EXIT:
        taken = [
            i
            for i, ramp in enumerate(instance.road.exits)
            if ramp.diverge_start_s_m == instance.mission.open_s_m
        ]
        goal = special["exit"][taken[0]]
    elif kind is MissionKind.TURN_LEFT:
        goal = special["turn"][-1]
    else:
        goal = _drive_on_goal(instance.road, instance.ego_lane, lanes, len(stations) - 2)
    rules = lanelet2.traffic_rules.create(
        lanelet2.traffic_rules.Locations.Germany, lanelet2.traffic_rules.Participants.Vehicle
    )
    graph = lanelet2.routing.RoutingGraph(builder.lanelet_map, rules)
    path = graph.shortestPath(start, goal)
    if path is None:
        raise MapError(f"converter: no route from lanelet {start.id} to {goal.id}")
    return tuple(int(ll.id) for ll in path)


def _drive_on_goal(road: Road, ego_lane: int, lanes: dict, last_piece: int) -> Lanelet:
    """The last lanelet of the ego's lane, or of the nearest lane reaching the map's end."""
    reaching = [i for i in range(road.lane_count) if (i, last_piece) in lanes]
    if not reaching:
        raise MapError("converter: no lane reaches the end of the map")
    lane = min(reaching, key=lambda i: (abs(i - ego_lane), i))
    return lanes[(lane, last_piece)]


# --- writing ----------------------------------------------------------------------------


def write_scenario_map(
    scenario: str,
    out_path: str | Path,
    origin_lat_lon_deg: tuple[float, float] = DEFAULT_ORIGIN_LAT_LON_DEG,
) -> tuple[int, ...]:
    """Write the map of a scenario's nominal case; returns the route's lanelet ids."""
    converted = scenario_map(load_scenario(scenario).nominal())
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    lanelet2.io.write(str(out), converted.lanelet_map, UtmProjector(Origin(*origin_lat_lon_deg)))
    return converted.route_ids


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m cormcts_ros.scenario_to_lanelet2",
        description="Write a scenario's road as a Lanelet2 map; print the route's lanelet ids.",
    )
    parser.add_argument("scenario", help="shipped scenario name (e.g. exit_curved) or a path")
    parser.add_argument("out", help="output .osm file")
    parser.add_argument(
        "--origin",
        nargs=2,
        type=float,
        metavar=("LAT", "LON"),
        default=DEFAULT_ORIGIN_LAT_LON_DEG,
        help="lat/lon [deg] of the map frame's origin (default: %(default)s)",
    )
    args = parser.parse_args(argv)
    try:
        route = write_scenario_map(args.scenario, args.out, tuple(args.origin))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(",".join(str(i) for i in route))
    return 0


if __name__ == "__main__":
    sys.exit(main())
