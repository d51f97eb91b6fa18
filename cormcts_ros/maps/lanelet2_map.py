"""A Lanelet2 map (.osm) in metric x/y, and what the road builder reads per lanelet.

Coordinates: when every point of the map carries ``local_x`` / ``local_y`` tags (Autoware
maps do, and the scenario converter writes them), those metric values are the map frame
and the projector is not used. Otherwise latitude/longitude are projected about an origin
with ``lanelet2.projection.UtmProjector`` (the default: UTM easting/northing minus the
origin's, Lanelet2's own recommendation) or ``LocalCartesianProjector`` (east/north on the
plane tangent at the origin). The origin is the ``origin_lat_deg`` / ``origin_lon_deg``
parameters, else the ``+lat_0`` / ``+lon_0`` of a ``<geoReference>`` element in the file
(the convention of OpenDRIVE converters), else the file's first node.

Per lanelet the builder reads its bounds (centre line and width), ``turn_direction`` and
the traffic rules' speed limit and passability (Germany, vehicle); the routing graph gives
successors and neighbours. Pure Python on top of the ``lanelet2`` wheel (no rclpy).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

try:
    import lanelet2
    import lanelet2.geometry
    import lanelet2.routing
    import lanelet2.traffic_rules
    from lanelet2.core import BasicPoint2d, ConstLanelet, LaneletMap
    from lanelet2.io import Origin
    from lanelet2.projection import LocalCartesianProjector, UtmProjector
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise ImportError(
        "cormcts_ros.maps needs the lanelet2 wheel: pip install 'cormcts_ros[map]'"
    ) from exc

from cormcts_ros.planner.config import ConfigError

LOCAL_X_TAG = "local_x"  # point tags with metric map coordinates (Autoware)
LOCAL_Y_TAG = "local_y"
TURN_DIRECTION_TAG = "turn_direction"
PROJECTORS: tuple[str, ...] = ("utm", "local_cartesian")
CENTERLINE_STEP_M = 2.0  # [m] at most this between centre-line samples
HEADING_PROBE_M = 20.0  # [m] along a successor where its heading is compared (branches)
CURVATURE_PROBE_M = 10.0  # [m] end stretch of a lanelet whose curvature is measured
NEAREST_CANDIDATES = 8  # [-] lanelets compared when locating a point
GEO_REFERENCE = re.compile(r"<geoReference>(.*?)</geoReference>", re.S)
FIRST_NODE = re.compile(r"<node\b[^>]*\blat=\"([-0-9.eE+]+)\"[^>]*\blon=\"([-0-9.eE+]+)\"")


class MapError(ConfigError):
    """A map or route the road builder cannot use (the message says why)."""


@dataclass(frozen=True)
class MapProjection:
    """How the map's points become metric x/y (see the module docstring)."""

    projector: str = "utm"  # utm | local_cartesian (only without local_x/local_y tags)
    origin_lat_deg: float | None = None  # [deg] None: the file's geoReference or first node
    origin_lon_deg: float | None = None  # [deg]
    use_local_xy: bool = True  # take local_x/local_y when every point carries them

    def __post_init__(self) -> None:
        if self.projector not in PROJECTORS:
            raise MapError(f"map.projector: {self.projector!r} is not one of {PROJECTORS}")
        if (self.origin_lat_deg is None) != (self.origin_lon_deg is None):
            raise MapError("map.origin: give both origin_lat_deg and origin_lon_deg, or neither")


@dataclass(frozen=True)
class LaneletGeometry:
    """What the road builder needs of one lanelet, in the map frame."""

    lanelet_id: int
    centerline_m: np.ndarray  # N x 2, driving order (mean of the bounds)
    length_m: float  # [m] of the centre line
    mean_width_m: float  # [m] mean distance between the bounds
    speed_limit_mps: float  # [m/s] from the traffic rules
    turn_direction: str  # "" when untagged, else left / right / straight

    def heading_at_rad(self, distance_m: float) -> float:
        """Heading of the centre line ``distance_m`` from its start (clamped)."""
        points = self.centerline_m
        steps = np.diff(points, axis=0)
        reach = np.concatenate(([0.0], np.cumsum(np.hypot(steps[:, 0], steps[:, 1]))))
        k = int(np.clip(np.searchsorted(reach, distance_m, side="right") - 1, 0, len(steps) - 1))
        return math.atan2(steps[k, 1], steps[k, 0])

    @property
    def start_heading_rad(self) -> float:
        return self.heading_at_rad(0.0)

    @property
    def end_heading_rad(self) -> float:
        return self.heading_at_rad(self.length_m)

    def end_curvature_per_m(self) -> float:
        """Mean curvature over the last CURVATURE_PROBE_M (or the whole lanelet)."""
        span = min(CURVATURE_PROBE_M, self.length_m)
        if span <= 0.0:
            return 0.0
        turn = wrap_rad(self.end_heading_rad - self.heading_at_rad(self.length_m - span))
        return turn / span


@dataclass
class LoadedMap:
    """A loaded Lanelet2 map with its traffic rules and routing graph (vehicle, Germany)."""

    lanelet_map: LaneletMap
    coordinates: str  # local_xy | utm | local_cartesian
    origin_lat_lon_deg: tuple[float, float] | None
    source: str = ""
    _rules: object = field(init=False, repr=False)
    _graph: object = field(init=False, repr=False)
    _geometry: dict[int, LaneletGeometry] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        self._rules = lanelet2.traffic_rules.create(
            lanelet2.traffic_rules.Locations.Germany, lanelet2.traffic_rules.Participants.Vehicle
        )
        self._graph = lanelet2.routing.RoutingGraph(self.lanelet_map, self._rules)

    @property
    def traffic_rules(self):  # noqa: ANN201 - a lanelet2 TrafficRules object
        return self._rules

    @property
    def routing_graph(self):  # noqa: ANN201 - a lanelet2 RoutingGraph
        return self._graph

    def lanelet(self, lanelet_id: int) -> ConstLanelet:
        layer = self.lanelet_map.laneletLayer
        if not layer.exists(int(lanelet_id)):
            raise MapError(f"route: lanelet {lanelet_id} is not in the map")
        return layer[int(lanelet_id)]

    def geometry(self, lanelet_id: int) -> LaneletGeometry:
        """Centre line, width, limit and turn direction of a lanelet (computed once)."""
        cached = self._geometry.get(lanelet_id)
        if cached is None:
            cached = lanelet_geometry(self.lanelet(lanelet_id), self._rules)
            self._geometry[lanelet_id] = cached
        return cached

    def successors(self, lanelet_id: int) -> list[int]:
        """Lanelets that follow this one, without lane changes (as drawn: see _as_drawn)."""
        following = self._graph.following(self.lanelet(lanelet_id), False)
        return [ll.id for ll in following if not ll.inverted()]

    def predecessors(self, lanelet_id: int) -> list[int]:
        previous = self._graph.previous(self.lanelet(lanelet_id), False)
        return [ll.id for ll in previous if not ll.inverted()]

    def lane_change_neighbour(self, lanelet_id: int, side: str) -> int | None:
        """The neighbour on ``side`` (left/right) a lane change may enter, if any."""
        ll = self.lanelet(lanelet_id)
        return _as_drawn(self._graph.left(ll) if side == "left" else self._graph.right(ll))

    def adjacent_neighbour(self, lanelet_id: int, side: str) -> int | None:
        """The same-direction neighbour on ``side`` across a line that forbids changing."""
        ll = self.lanelet(lanelet_id)
        graph = self._graph
        return _as_drawn(graph.adjacentLeft(ll) if side == "left" else graph.adjacentRight(ll))

    def relation(self, from_id: int, to_id: int) -> str | None:
        """Routing relation from one lanelet to the next (Successor, Left, Right, ...)."""
        relation = self._graph.routingRelation(self.lanelet(from_id), self.lanelet(to_id))
        return None if relation is None else str(relation).rsplit(".", 1)[-1]


def _as_drawn(lanelet: ConstLanelet | None) -> int | None:
    """The id of a lanelet used in its drawn direction; None for none, or for a
    bidirectional lanelet (``one_way=no``) used against it (not supported)."""
    return None if lanelet is None or lanelet.inverted() else int(lanelet.id)


def wrap_rad(angle_rad: float) -> float:
    """An angle wrapped to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


# --- loading ----------------------------------------------------------------------------


def load_lanelet2_map(path: str | Path, projection: MapProjection = MapProjection()) -> LoadedMap:
    """Load a Lanelet2 .osm file into metric map coordinates (module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise MapError(f"map: no such file {str(path)!r}")
    origin = _origin_of(path, projection)
    projector = (
        UtmProjector(Origin(*origin))
        if projection.projector == "utm"
        else LocalCartesianProjector(Origin(*origin))
    )
    try:
        lanelet_map = lanelet2.io.load(str(path), projector)
    except Exception as exc:  # noqa: BLE001 - lanelet2 raises its own error types
        raise MapError(f"map {path}: Lanelet2 cannot read it: {exc}") from exc
    if not len(lanelet_map.laneletLayer):
        raise MapError(f"map {path}: it holds no lanelets")
    if projection.use_local_xy and _apply_local_xy(lanelet_map.pointLayer):
        return LoadedMap(lanelet_map, "local_xy", None, str(path))
    return LoadedMap(lanelet_map, projection.projector, origin, str(path))


def _origin_of(path: Path, projection: MapProjection) -> tuple[float, float]:
    """(lat, lon) of the projection origin: parameter, geoReference, or the first node."""
    if projection.origin_lat_deg is not None and projection.origin_lon_deg is not None:
        return float(projection.origin_lat_deg), float(projection.origin_lon_deg)
    with open(path, encoding="utf-8", errors="replace") as stream:
        head = stream.read(1 << 20)  # the header and first nodes are near the top
    reference = GEO_REFERENCE.search(head)
    if reference:
        lat = re.search(r"\+lat_0=([-0-9.eE+]+)", reference.group(1))
        lon = re.search(r"\+lon_0=([-0-9.eE+]+)", reference.group(1))
        if lat and lon:
            return float(lat.group(1)), float(lon.group(1))
    node = FIRST_NODE.search(head)
    if node is None:
        raise MapError(f"map {path}: no origin given and no node with lat/lon found")
    return float(node.group(1)), float(node.group(2))


def _apply_local_xy(points: Iterable) -> bool:
    """Move every point to its local_x/local_y tags; False (nothing moved) unless all have
    them."""
    tagged = []
    for point in points:
        attributes = point.attributes
        if LOCAL_X_TAG not in attributes or LOCAL_Y_TAG not in attributes:
            return False
        tagged.append((point, float(attributes[LOCAL_X_TAG]), float(attributes[LOCAL_Y_TAG])))
    for point, x_m, y_m in tagged:
        point.x, point.y = x_m, y_m
    return bool(tagged)


# --- per-lanelet geometry ---------------------------------------------------------------


def lanelet_geometry(lanelet: ConstLanelet, rules: object) -> LaneletGeometry:
    """Centre line (mean of the bounds), mean width, speed limit, turn direction."""
    left = _polyline(lanelet.leftBound)
    right = _polyline(lanelet.rightBound)
    count = max(len(left), len(right), math.ceil(_length(left) / CENTERLINE_STEP_M) + 1, 2)
    left_s, right_s = _resample(left, count), _resample(right, count)
    center = 0.5 * (left_s + right_s)
    attributes = lanelet.attributes
    turn = attributes[TURN_DIRECTION_TAG] if TURN_DIRECTION_TAG in attributes else ""
    return LaneletGeometry(
        int(lanelet.id),
        center,
        _length(center),
        float(np.mean(np.hypot(*(left_s - right_s).T))),
        float(rules.speedLimit(lanelet).speedLimitMPS),
        str(turn),
    )


def _polyline(line_string: Sequence) -> np.ndarray:
    return np.array([(p.x, p.y) for p in line_string], dtype=float)


def _length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum())


def _resample(points: np.ndarray, count: int) -> np.ndarray:
    """``count`` points at equal fractions of the polyline's length."""
    reach = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))))
    if reach[-1] <= 0.0:
        return np.repeat(points[:1], count, axis=0)
    at = np.linspace(0.0, reach[-1], count)
    return np.column_stack(
        (np.interp(at, reach, points[:, 0]), np.interp(at, reach, points[:, 1]))
    )


# --- locating and routing ---------------------------------------------------------------


def lanelet_at(loaded: LoadedMap, x_m: float, y_m: float, yaw_rad: float | None = None) -> int:
    """The lanelet containing (or nearest to) a point; with ``yaw_rad``, the one whose
    direction there is closest to it."""
    point = BasicPoint2d(float(x_m), float(y_m))
    found = lanelet2.geometry.findNearest(
        loaded.lanelet_map.laneletLayer, point, NEAREST_CANDIDATES
    )
    passable = [
        (distance, ll) for distance, ll in found if loaded.traffic_rules.canPass(ll)
    ] or list(found)
    if not passable:
        raise MapError(f"map: no lanelet near ({x_m:.1f}, {y_m:.1f})")
    nearest = min(distance for distance, _ in passable)
    close = [ll for distance, ll in passable if distance <= nearest + 1e-6]
    if yaw_rad is None or len(close) == 1:
        return int(close[0].id)
    return int(min(close, key=lambda ll: _heading_error_rad(loaded, ll.id, x_m, y_m, yaw_rad)).id)


def _heading_error_rad(loaded: LoadedMap, lanelet_id: int, x_m: float, y_m: float, yaw: float):
    geometry = loaded.geometry(lanelet_id)
    points = geometry.centerline_m
    k = int(np.argmin(np.hypot(points[:, 0] - x_m, points[:, 1] - y_m)))
    k = min(k, len(points) - 2)
    step = points[k + 1] - points[k]
    return abs(wrap_rad(math.atan2(step[1], step[0]) - yaw))


def route_to_goal(
    loaded: LoadedMap,
    start_xy_m: tuple[float, float],
    goal_xy_m: tuple[float, float],
    start_yaw_rad: float | None = None,
) -> list[int]:
    """Lanelet ids of the shortest route (lane changes allowed) from a start to a goal."""
    start = loaded.lanelet(lanelet_at(loaded, *start_xy_m, start_yaw_rad))
    goal = loaded.lanelet(lanelet_at(loaded, *goal_xy_m))
    path = loaded.routing_graph.shortestPath(start, goal)
    if path is None:
        raise MapError(
            f"route: no route for a vehicle from lanelet {start.id} to lanelet {goal.id}"
        )
    return [int(ll.id) for ll in path]


def validate_route(loaded: LoadedMap, route_ids: Sequence[int]) -> list[int]:
    """The route as ints; each step must be a successor or an allowed lane change."""
    ids = [int(i) for i in route_ids]
    if not ids:
        raise MapError("route: at least one lanelet id is required")
    for lanelet_id in ids:
        lanelet = loaded.lanelet(lanelet_id)
        if not loaded.traffic_rules.canPass(lanelet):
            raise MapError(f"route: lanelet {lanelet_id} is not passable for a vehicle")
    for a, b in zip(ids[:-1], ids[1:]):
        if loaded.relation(a, b) not in ("Successor", "Left", "Right"):
            raise MapError(
                f"route: lanelet {b} neither follows {a} nor is reachable by a lane change"
            )
    return ids
