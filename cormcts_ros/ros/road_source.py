"""Where the node's road comes from, cycle by cycle: fixed (a scenario, parameters), a
rolling window of a Lanelet2 map along a route, or the road a stack publishes on
``road/lanes`` (pure; no rclpy).

:class:`FixedRoad` hands out the same road every cycle. :class:`MapRoad` rebuilds the
window around the ego from its odometry (cormcts_ros.maps, docs/lanelet2.md): 100 m
behind to 400 m ahead by default, re-anchored as the ego moves, so a node can drive for
hours; when the stations change, :attr:`RoadUpdate.restationed` tells the node to drop
what holds them (a kept search tree). A window that cannot be built keeps the last good
one and says why; the cycle's off-road check then reports the ego leaving it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Protocol

from cormcts_ros.ros.params import (
    MAP_PATH,
    ROUTE_LANELET_IDS,
    ParamsError,
    RoadSettings,
    road_frame_from_values,
    road_settings_from_values,
    road_source_from_values,
)
from msg_adapters.errors import AdapterError
from msg_adapters.geometry import yaw_from_quaternion
from msg_adapters.road import decode_road


@dataclass(frozen=True)
class RoadUpdate:
    """The road for this cycle (None: none known yet) and what changed."""

    road: RoadSettings | None
    problem: str | None = None  # why the road is missing or out of date
    restationed: bool = False  # s coordinates changed: drop kept trees
    relabelled: bool = False  # lane indices may have changed: reset lane-change tracking


class RoadSource(Protocol):
    """Gives the road for the current ego odometry (or None before any odometry)."""

    description: str

    def update(self, ego_msg: Any | None) -> RoadUpdate:
        """The road for this cycle."""

    def set_goal(self, x_m: float, y_m: float) -> str | None:
        """Route to a goal position; the problem if the source cannot."""


class FixedRoad:
    """The same road every cycle (a scenario, the road.* parameters, or none)."""

    def __init__(self, road: RoadSettings | None) -> None:
        self._road = road
        self.description = "no road" if road is None else road.source

    def update(self, ego_msg: Any | None) -> RoadUpdate:
        return RoadUpdate(self._road)

    def set_goal(self, x_m: float, y_m: float) -> str | None:
        return "goal ignored: the road does not come from a map (road.source map)"


class MapRoad:
    """A rolling window along a route on a Lanelet2 map."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        from cormcts_ros.maps.lanelet2_map import MapError, MapProjection
        from cormcts_ros.maps.lanelet2_road import RoadWindowBuilder, WindowConfig

        self._map_error = MapError
        path = str(values[MAP_PATH]).strip()
        if not path:
            raise ParamsError(f"{MAP_PATH}: road.source map needs a Lanelet2 map file")
        route = [int(i) for i in (values.get(ROUTE_LANELET_IDS) or [])]
        self._frame_id = road_frame_from_values(values).frame_id
        self._behind_m = float(values["road.window_behind_m"])
        self._ahead_m = float(values["road.window_ahead_m"])
        lat, lon = (float(values[f"road.map_origin_{k}_deg"]) for k in ("lat", "lon"))
        projection = MapProjection(
            projector=str(values["road.map_projector"]),
            origin_lat_deg=None if math.isnan(lat) else lat,
            origin_lon_deg=None if math.isnan(lon) else lon,
        )
        try:
            self._builder = RoadWindowBuilder(
                path,
                route_lanelet_ids=route or None,
                goal_xy_m=None if route else (math.nan, math.nan),
                projection=projection,
                config=WindowConfig(frame_id=self._frame_id),
            )
        except (MapError, OSError, RuntimeError) as exc:
            raise ParamsError(f"{MAP_PATH}: {exc}") from exc
        self._has_goal = bool(route)
        self._last: RoadSettings | None = None
        self._anchor: int | None = None
        self.description = f"map {path}, route {list(route) or 'from goal_pose'}"

    def set_goal(self, x_m: float, y_m: float) -> str | None:
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return "goal ignored: non-finite position"
        self._builder.set_goal((x_m, y_m))
        self._has_goal = True
        return None

    def update(self, ego_msg: Any | None) -> RoadUpdate:
        if not self._has_goal:
            return RoadUpdate(None, "map: no route yet (road.route_lanelet_ids, or a goal pose)")
        position = _ego_position(ego_msg, self._frame_id)
        if position is None:
            return RoadUpdate(self._last, "map: waiting for ego odometry to place the window")
        x_m, y_m, yaw_rad = position
        try:
            window = self._builder.window(x_m, y_m, self._behind_m, self._ahead_m, yaw_rad)
        except self._map_error as exc:
            return RoadUpdate(self._last, f"map: {exc}")
        road = RoadSettings(
            window.frame,
            window.road,
            window.mission,
            f"{self.description}, window {window.start_s_m:.0f}..{window.end_s_m:.0f} m",
            window.lane_lanelet_ids,
        )
        first = self._last is None
        self._last = road
        restationed = not first and window.station_shift_m != 0.0
        relabelled = not first and window.anchor_id != self._anchor
        self._anchor = window.anchor_id
        return RoadUpdate(road, None, restationed, relabelled)


class TopicRoad:
    """The road a stack publishes on ``road/lanes`` (:mod:`msg_adapters.road`): the newest
    good message; a bad one is dropped with its reason, the last good road stays."""

    LATERAL_RELABEL_M = 1.0  # [m] a new reference this far from the old one: new lane indices

    def __init__(self, values: Mapping[str, Any]) -> None:
        self._frame_id = road_frame_from_values(values).frame_id
        self._road: RoadSettings | None = None
        self._pending: tuple[bool, bool] = (False, False)  # restationed, relabelled
        self.description = "topic road/lanes"

    def offer(self, msg: Any) -> str | None:
        """Take a road message; the problem if it is unusable (the last good road stays)."""
        try:
            decoded = decode_road(msg, self._frame_id)
        except AdapterError as exc:
            return str(exc)
        road = RoadSettings(decoded.frame, decoded.road, decoded.mission, self.description)
        old = self._road
        if old is not None and old.frame != road.frame:
            x_m, y_m, _ = road.frame.to_world(road.frame.line.start_s_m, 0.0)
            _, d_m = old.frame.to_road(x_m, y_m)
            relabelled = (
                abs(d_m) > self.LATERAL_RELABEL_M or road.road.lane_count != old.road.lane_count
            )
            _, was_relabelled = self._pending
            self._pending = (True, was_relabelled or relabelled)
        self._road = road
        return None

    def update(self, ego_msg: Any | None) -> RoadUpdate:
        if self._road is None:
            return RoadUpdate(None, "topic: no road received on road/lanes yet")
        restationed, relabelled = self._pending
        self._pending = (False, False)
        return RoadUpdate(self._road, None, restationed, relabelled)

    def set_goal(self, x_m: float, y_m: float) -> str | None:
        return "goal ignored: the road comes from road/lanes, not a map"


def _ego_position(ego_msg: Any | None, frame_id: str) -> tuple[float, float, float] | None:
    """(x, y, yaw) of an odometry message in the road frame, or None when unusable."""
    if ego_msg is None or getattr(ego_msg.header, "frame_id", None) != frame_id:
        return None
    p, q = ego_msg.pose.pose.position, ego_msg.pose.pose.orientation
    values = (p.x, p.y, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        return None
    return p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w)


def make_road_source(values: Mapping[str, Any], explicitly_set: set[str]) -> RoadSource:
    """The road source the parameters ask for (raises ParamsError)."""
    source = road_source_from_values(values, explicitly_set)
    if source == "map":
        return MapRoad(values)
    if source == "topic":
        return TopicRoad(values)
    return FixedRoad(road_settings_from_values(values, explicitly_set))
