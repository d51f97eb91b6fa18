"""The road topic: ``visualization_msgs/msg/MarkerArray`` <-> reference line, Road, Mission.

For stacks without Lanelet2: any node can publish the road ahead on ``road/lanes``
(reliable, transient local) and the planner (``road.source: topic``) plans on it. The
encoding (docs/ros_interface.md, "Road topic"; this module is the only code that knows it):

- ``markers[0]``: namespace ``road``, id 0, ``LINE_STRIP``: ``points`` = the reference
  line, the centre of lane 0 (the rightmost lane) in driving order, in the road frame
  (``header.frame_id``; x, y; z ignored), spaced ≤ ``MAX_POINT_SPACING_M``, spanning the
  road the planner should see; ``header.stamp`` = when the road was produced; ``text`` =
  one JSON object (:data:`ROAD_SCHEMA`) with ``s_first_m`` (station of the first point),
  ``lanes`` (lane 0 first: ``width_m``, ``speed_limit_mps``, ``start_s_m`` / ``end_s_m``,
  null = open), ``exits`` (``from_lane``, ``diverge_start_s_m``, ``diverge_end_s_m``,
  ``name``), ``intersection`` (``stop_line_s_m``, ``left_turn_lane``) or null, and
  ``mission`` (``kind`` drive_on / take_exit / turn_left, ``target_lane``, ``open_s_m``,
  ``close_s_m``). Stations are arc lengths along the reference line.
- Then, for RViz only (the planner ignores them): one ``LINE_STRIP`` per lane in namespace
  ``lanes`` (id = lane index) along its centre, ``scale.x`` = its width.

Decoding checks everything (frame, finite points, the schema, the core's own validation
of lanes / exits / mission) and raises :class:`AdapterError` with the reason.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from cormcts_ros.planner import (
    ConfigError,
    ExitRamp,
    Intersection,
    Lane,
    Mission,
    MissionKind,
    Road,
    RoadFrame,
)
from cormcts_ros.planner.reference_line import ReferenceLine, ReferenceLineFrame
from msg_adapters.errors import AdapterError
from msg_adapters.json_numbers import json_number
from msg_adapters.stamps import ns_from_time

ROAD_SCHEMA = "cormcts_ros/road/1"
ROAD_NAMESPACE = "road"
LANES_NAMESPACE = "lanes"
MAX_POINT_SPACING_M = 5.0  # [m] reference points at most this far apart (curves resolved)
ENCODE_SPACING_M = 2.0  # [m] spacing of the points this module writes
LANE_LINE_COLOR_RGBA = (0.9, 0.9, 0.9, 0.6)  # [-] lane centre lines in RViz
LANE_LINE_WIDTH_M = 0.15  # [m] RViz line width of the reference line


@dataclass(frozen=True)
class DecodedRoad:
    """The planner's road from one road message."""

    frame: ReferenceLineFrame
    road: Road
    mission: Mission
    stamp_ns: int


def _open(value: Any, default: float) -> float:
    return default if value is None else float(value)


def road_dict(road: Road, mission: Mission, s_first_m: float) -> dict[str, Any]:
    """The JSON object of the road message (:data:`ROAD_SCHEMA`)."""
    intersection = road.intersection
    return {
        "schema": ROAD_SCHEMA,
        "s_first_m": float(s_first_m),
        "lanes": [
            {
                "width_m": lane.width_m,
                "speed_limit_mps": lane.speed_limit_mps,
                "start_s_m": json_number(lane.start_s_m),
                "end_s_m": json_number(lane.end_s_m),
            }
            for lane in road.lanes
        ],
        "exits": [
            {
                "from_lane": ramp.from_lane,
                "diverge_start_s_m": ramp.diverge_start_s_m,
                "diverge_end_s_m": ramp.diverge_end_s_m,
                "name": ramp.name,
            }
            for ramp in road.exits
        ],
        "intersection": None
        if intersection is None
        else {
            "stop_line_s_m": intersection.stop_line_s_m,
            "left_turn_lane": intersection.left_turn_lane,
            "name": intersection.name,
        },
        "mission": {
            "kind": mission.kind.value,
            "target_lane": mission.target_lane,
            "open_s_m": json_number(mission.open_s_m),
            "close_s_m": json_number(mission.close_s_m),
        },
    }


def encode_road(
    frame: RoadFrame,
    road: Road,
    mission: Mission,
    stamp: Time,
    s_from_m: float,
    s_to_m: float,
) -> MarkerArray:
    """The road message of ``road`` between two stations of ``frame`` (straight or curved)."""
    count = max(2, math.ceil((s_to_m - s_from_m) / ENCODE_SPACING_M) + 1)
    s_m = np.linspace(s_from_m, s_to_m, count)
    x_m, y_m, _ = frame.to_world_array(s_m, np.zeros_like(s_m))
    reference = _line_marker(ROAD_NAMESPACE, 0, frame.frame_id, stamp, x_m, y_m)
    reference.scale.x = LANE_LINE_WIDTH_M
    reference.text = json.dumps(road_dict(road, mission, s_from_m))
    markers = [reference]
    for lane in range(road.lane_count):
        d_m = np.full_like(s_m, road.lane_center_d_m(lane))
        lx, ly, _ = frame.to_world_array(s_m, d_m)
        marker = _line_marker(LANES_NAMESPACE, lane, frame.frame_id, stamp, lx, ly)
        marker.scale.x = road.lanes[lane].width_m
        markers.append(marker)
    return MarkerArray(markers=markers)


def _line_marker(
    namespace: str, marker_id: int, frame_id: str, stamp: Time, x_m: Any, y_m: Any
) -> Marker:
    marker = Marker(ns=namespace, id=marker_id, type=Marker.LINE_STRIP, action=Marker.ADD)
    marker.header.frame_id, marker.header.stamp = frame_id, stamp
    marker.pose.orientation.w = 1.0
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = LANE_LINE_COLOR_RGBA
    marker.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in zip(x_m, y_m)]
    return marker


def decode_road(msg: MarkerArray, frame_id: str) -> DecodedRoad:
    """The road of a road message; raises :class:`AdapterError` when it cannot be trusted."""
    reference = next((m for m in msg.markers if m.ns == ROAD_NAMESPACE and m.id == 0), None)
    if reference is None:
        raise AdapterError("road: no reference line (namespace 'road', id 0)")
    if reference.header.frame_id != frame_id:
        raise AdapterError(
            f"road: frame {reference.header.frame_id!r} is not the road frame {frame_id!r}"
        )
    points = np.array([(p.x, p.y) for p in reference.points], dtype=float).reshape(-1, 2)
    if len(points) < 2 or not np.isfinite(points).all():
        raise AdapterError("road: the reference line needs at least 2 finite points")
    gaps_m = np.hypot(*np.diff(points, axis=0).T)
    if gaps_m.max() > MAX_POINT_SPACING_M:
        raise AdapterError(
            f"road: reference points {gaps_m.max():.1f} m apart (at most "
            f"{MAX_POINT_SPACING_M:g} m)"
        )
    try:
        data = json.loads(reference.text)
        if data.get("schema") != ROAD_SCHEMA:
            raise AdapterError(f"road: schema {data.get('schema')!r} is not {ROAD_SCHEMA!r}")
        road = _road(data)
        mission = _mission(data["mission"])
        mission.validate(road)
        line = ReferenceLine.from_polyline(points, float(data["s_first_m"]))
    except AdapterError:
        raise
    except (ConfigError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise AdapterError(f"road: {type(exc).__name__}: {exc}") from exc
    return DecodedRoad(
        ReferenceLineFrame(line, frame_id), road, mission, ns_from_time(reference.header.stamp)
    )


def _road(data: dict[str, Any]) -> Road:
    lanes = tuple(
        Lane(
            float(lane["width_m"]),
            float(lane["speed_limit_mps"]),
            _open(lane.get("start_s_m"), -math.inf),
            _open(lane.get("end_s_m"), math.inf),
        )
        for lane in data["lanes"]
    )
    exits = tuple(
        ExitRamp(
            int(e["from_lane"]),
            float(e["diverge_start_s_m"]),
            float(e["diverge_end_s_m"]),
            str(e.get("name", "exit")),
        )
        for e in data.get("exits") or []
    )
    inter = data.get("intersection")
    intersection = (
        None
        if inter is None
        else Intersection(
            float(inter["stop_line_s_m"]),
            int(inter["left_turn_lane"]),
            str(inter.get("name", "intersection")),
        )
    )
    return Road(lanes, exits, intersection)


def _mission(data: dict[str, Any]) -> Mission:
    target = data.get("target_lane")
    return Mission(
        MissionKind(str(data["kind"])),
        None if target is None else int(target),
        _open(data.get("open_s_m"), math.inf),
        _open(data.get("close_s_m"), math.inf),
    )
