"""A CommonRoad lanelet network as the corridor builder reads a map, and routes on it.

:class:`CommonRoadLanes` offers what :func:`cormcts_ros.maps.corridor.build_corridor`
asks of a :class:`~cormcts_ros.maps.lanelet2_map.LoadedMap` (successors, predecessors,
lane-change and blocked neighbours, per-lanelet geometry, relations), so a CommonRoad road
is cut into cross-sections, lanes, a base line and branches by the same code as a
Lanelet2 map.

Read from the network:

- **drivable lanelets**: all but the types in :data:`NOT_DRIVABLE_TYPES` (sidewalks,
  crosswalks, bicycle and bus lanes, borders, parking, restricted areas) and those whose
  ``user_one_way`` excludes vehicles;
- **lanes side by side**: ``adjacent_left`` / ``adjacent_right`` with the same driving
  direction. A lane change is allowed unless the shared line marking is solid
  (:data:`NO_CROSSING_MARKINGS` on either lanelet's side); such a neighbour is *blocked*;
- **successors / predecessors** as drawn;
- **speed limits**: the smallest ``MAX_SPEED`` traffic-sign element referenced by the
  lanelet (CommonRoad values are m/s); without one, the limit of the nearest predecessor
  that has one (up to :data:`SPEED_LIMIT_SEARCH_DEPTH` lanelets back); without that, the
  documented fallback by lanelet type: :data:`HIGHWAY_FALLBACK_LIMIT_MPS` (interstate,
  highway, ramps), :data:`COUNTRY_FALLBACK_LIMIT_MPS` (country), else
  :data:`URBAN_FALLBACK_LIMIT_MPS`;
- **turn directions**: a lanelet listed in an intersection incoming's ``successors_left``
  / ``_right`` / ``_straight`` is tagged ``left`` / ``right`` / ``straight`` (the corridor
  tells a left turn from an exit by it).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np
from commonroad.common.common_lanelet import LaneletType, LineMarking, RoadUser
from commonroad.scenario.lanelet import Lanelet, LaneletNetwork

from cormcts_ros.maps.lanelet2_map import LaneletGeometry, MapError, wrap_rad

KPH_PER_MPS = 3.6  # [km/h per m/s]
HIGHWAY_FALLBACK_LIMIT_MPS = 130.0 / KPH_PER_MPS  # [m/s] no sign: interstate/highway/ramps
COUNTRY_FALLBACK_LIMIT_MPS = 100.0 / KPH_PER_MPS  # [m/s] no sign: country roads
URBAN_FALLBACK_LIMIT_MPS = 50.0 / KPH_PER_MPS  # [m/s] no sign: everything else
SPEED_LIMIT_SEARCH_DEPTH = 20  # [-] predecessors searched for a limit
LANE_CHANGE_COST_M = 20.0  # [m] routing cost of a lane change (fewer changes on ties)
HEADING_TOLERANCE_RAD = 0.5 * math.pi  # [rad] a lanelet this far off the yaw is not "the" one
NOT_DRIVABLE_TYPES = frozenset(
    {
        LaneletType.SIDEWALK,
        LaneletType.CROSSWALK,
        LaneletType.BICYCLE_LANE,
        LaneletType.BUS_LANE,
        LaneletType.BUS_STOP,
        LaneletType.BORDER,
        LaneletType.PARKING,
        LaneletType.RESTRICTED,
        LaneletType.RESTRICTED_AREA,
    }
)
HIGHWAY_TYPES = frozenset(
    {
        LaneletType.INTERSTATE,
        LaneletType.HIGHWAY,
        LaneletType.ACCESS_RAMP,
        LaneletType.EXIT_RAMP,
    }
)
NO_CROSSING_MARKINGS = frozenset(
    {
        LineMarking.SOLID,
        LineMarking.SOLID_SOLID,
        LineMarking.BROAD_SOLID,
        LineMarking.CURB,
        LineMarking.LOWERED_CURB,
    }
)
VEHICLE_USERS = frozenset({RoadUser.VEHICLE, RoadUser.CAR})
TURN_LEFT, TURN_RIGHT, STRAIGHT = "left", "right", "straight"


@dataclass
class CommonRoadLanes:
    """The lanelet network of a CommonRoad scenario, read as the corridor builder needs."""

    network: LaneletNetwork
    _geometry: dict[int, LaneletGeometry] = field(init=False, repr=False, default_factory=dict)
    _turns: dict[int, str] = field(init=False, repr=False, default_factory=dict)
    _limits: dict[int, float] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        for intersection in self.network.intersections:
            for incoming in intersection.incomings:
                for ids, turn in (
                    (incoming.successors_left, TURN_LEFT),
                    (incoming.successors_right, TURN_RIGHT),
                    (incoming.successors_straight, STRAIGHT),
                ):
                    for lanelet_id in ids or ():
                        self._turns[int(lanelet_id)] = turn

    # --- what build_corridor reads (the LoadedMap interface) --------------------------

    def lanelet(self, lanelet_id: int) -> Lanelet:
        found = self.network.find_lanelet_by_id(int(lanelet_id))
        if found is None:
            raise MapError(f"commonroad: lanelet {lanelet_id} is not in the network")
        return found

    def geometry(self, lanelet_id: int) -> LaneletGeometry:
        """Centre line, mean width, speed limit and turn direction (computed once)."""
        cached = self._geometry.get(lanelet_id)
        if cached is None:
            cached = self._build_geometry(self.lanelet(lanelet_id))
            self._geometry[lanelet_id] = cached
        return cached

    def successors(self, lanelet_id: int) -> list[int]:
        return [i for i in self.lanelet(lanelet_id).successor or () if self.drivable(i)]

    def predecessors(self, lanelet_id: int) -> list[int]:
        return [i for i in self.lanelet(lanelet_id).predecessor or () if self.drivable(i)]

    def lane_change_neighbour(self, lanelet_id: int, side: str) -> int | None:
        """The same-direction neighbour on ``side`` (left/right) a lane change may enter."""
        neighbour = self._same_direction_neighbour(lanelet_id, side)
        if neighbour is None or not self._crossable(lanelet_id, neighbour, side):
            return None
        return neighbour

    def adjacent_neighbour(self, lanelet_id: int, side: str) -> int | None:
        """The same-direction neighbour on ``side`` across a line that forbids changing."""
        neighbour = self._same_direction_neighbour(lanelet_id, side)
        if neighbour is None or self._crossable(lanelet_id, neighbour, side):
            return None
        return neighbour

    def relation(self, from_id: int, to_id: int) -> str | None:
        """Successor, Left, Right, AdjacentLeft, AdjacentRight or None (Lanelet2's names)."""
        if to_id in self.successors(from_id):
            return "Successor"
        for side in ("left", "right"):
            if self.lane_change_neighbour(from_id, side) == to_id:
                return side.capitalize()
            if self.adjacent_neighbour(from_id, side) == to_id:
                return f"Adjacent{side.capitalize()}"
        return None

    # --- reading lanelets -------------------------------------------------------------

    def drivable(self, lanelet_id: int) -> bool:
        """A lanelet a vehicle may drive in, in its drawn direction."""
        lanelet = self.network.find_lanelet_by_id(int(lanelet_id))
        if lanelet is None:
            return False
        if set(lanelet.lanelet_type or ()) & NOT_DRIVABLE_TYPES:
            return False
        users = set(lanelet.user_one_way or ())
        return not users or bool(users & VEHICLE_USERS)

    def _same_direction_neighbour(self, lanelet_id: int, side: str) -> int | None:
        lanelet = self.lanelet(lanelet_id)
        if side == "left":
            neighbour, same = lanelet.adj_left, lanelet.adj_left_same_direction
        else:
            neighbour, same = lanelet.adj_right, lanelet.adj_right_same_direction
        if neighbour is None or not same or not self.drivable(neighbour):
            return None
        return int(neighbour)

    def _crossable(self, lanelet_id: int, neighbour_id: int, side: str) -> bool:
        here, there = self.lanelet(lanelet_id), self.lanelet(neighbour_id)
        if side == "left":
            markings = (here.line_marking_left_vertices, there.line_marking_right_vertices)
        else:
            markings = (here.line_marking_right_vertices, there.line_marking_left_vertices)
        return not any(m in NO_CROSSING_MARKINGS for m in markings)

    def _build_geometry(self, lanelet: Lanelet) -> LaneletGeometry:
        left = np.asarray(lanelet.left_vertices, dtype=float)
        right = np.asarray(lanelet.right_vertices, dtype=float)
        center = 0.5 * (left + right)
        length = float(np.hypot(*np.diff(center, axis=0).T).sum())
        width = float(np.mean(np.hypot(*(left - right).T)))
        lanelet_id = int(lanelet.lanelet_id)
        return LaneletGeometry(
            lanelet_id,
            center,
            length,
            width,
            self.speed_limit_mps(lanelet_id),
            self._turns.get(lanelet_id, ""),
        )

    def speed_limit_mps(self, lanelet_id: int) -> float:
        """The lanelet's limit: its sign, a predecessor's sign, or the fallback by type."""
        cached = self._limits.get(lanelet_id)
        if cached is not None:
            return cached
        limit = self._signed_limit_mps(lanelet_id)
        frontier, seen = [lanelet_id], {lanelet_id}
        for _ in range(SPEED_LIMIT_SEARCH_DEPTH):
            if limit is not None or not frontier:
                break
            frontier = [p for i in frontier for p in self.predecessors(i) if p not in seen]
            seen.update(frontier)
            found = [x for x in (self._signed_limit_mps(p) for p in frontier) if x is not None]
            limit = min(found) if found else None
        if limit is None:
            limit = fallback_limit_mps(self.lanelet(lanelet_id))
        self._limits[lanelet_id] = limit
        return limit

    def _signed_limit_mps(self, lanelet_id: int) -> float | None:
        values = []
        for sign_id in self.lanelet(lanelet_id).traffic_signs or ():
            sign = self.network.find_traffic_sign_by_id(sign_id)
            for element in sign.traffic_sign_elements if sign is not None else ():
                if (
                    element.traffic_sign_element_id.name == "MAX_SPEED"
                    and element.additional_values
                ):
                    values.append(float(element.additional_values[0]))
        return min(values) if values else None

    # --- locating and routing ---------------------------------------------------------

    def lanelet_at(self, x_m: float, y_m: float, yaw_rad: float | None = None) -> int:
        """The drivable lanelet containing the point (the best aligned with ``yaw_rad`` if
        several do), else the one whose centre line is nearest."""
        found = self.network.find_lanelet_by_position([np.array([x_m, y_m])])[0]
        candidates = [int(i) for i in found if self.drivable(i)]
        if yaw_rad is not None:
            aligned = [
                i
                for i in candidates
                if abs(self._heading_error_rad(i, x_m, y_m, yaw_rad)) < HEADING_TOLERANCE_RAD
            ]
            candidates = aligned or candidates
        if candidates:
            if yaw_rad is None or len(candidates) == 1:
                return candidates[0]
            return min(
                candidates, key=lambda i: abs(self._heading_error_rad(i, x_m, y_m, yaw_rad))
            )
        drivable = [
            int(ll.lanelet_id) for ll in self.network.lanelets if self.drivable(ll.lanelet_id)
        ]
        if not drivable:
            raise MapError("commonroad: the lanelet network has no drivable lanelet")
        return min(drivable, key=lambda i: self._distance_m(i, x_m, y_m))

    def _nearest_index(self, lanelet_id: int, x_m: float, y_m: float) -> int:
        points = self.geometry(lanelet_id).centerline_m
        return int(np.argmin(np.hypot(points[:, 0] - x_m, points[:, 1] - y_m)))

    def _distance_m(self, lanelet_id: int, x_m: float, y_m: float) -> float:
        point = self.geometry(lanelet_id).centerline_m[self._nearest_index(lanelet_id, x_m, y_m)]
        return float(math.hypot(point[0] - x_m, point[1] - y_m))

    def _heading_error_rad(self, lanelet_id: int, x_m: float, y_m: float, yaw_rad: float) -> float:
        points = self.geometry(lanelet_id).centerline_m
        k = min(self._nearest_index(lanelet_id, x_m, y_m), len(points) - 2)
        step = points[k + 1] - points[k]
        return wrap_rad(math.atan2(step[1], step[0]) - yaw_rad)

    def route(self, start_id: int, goal_ids: set[int]) -> list[int]:
        """Shortest route (lanelet lengths, LANE_CHANGE_COST_M per change) from a lanelet to
        any of the goal lanelets; MapError when none is reachable."""
        if start_id in goal_ids:
            return [start_id]
        best: dict[int, float] = {start_id: 0.0}
        previous: dict[int, int] = {}
        queue = [(0.0, start_id)]
        while queue:
            cost, here = heapq.heappop(queue)
            if here in goal_ids:
                return _unwind(previous, here)
            if cost > best.get(here, math.inf):
                continue
            for there, step in self._edges(here):
                total = cost + step
                if total < best.get(there, math.inf):
                    best[there], previous[there] = total, here
                    heapq.heappush(queue, (total, there))
        raise MapError(f"commonroad: no route from lanelet {start_id} to {sorted(goal_ids)}")

    def _edges(self, lanelet_id: int) -> list[tuple[int, float]]:
        edges = [(s, self.geometry(lanelet_id).length_m) for s in self.successors(lanelet_id)]
        for side in ("left", "right"):
            neighbour = self.lane_change_neighbour(lanelet_id, side)
            if neighbour is not None:
                edges.append((neighbour, LANE_CHANGE_COST_M))
        return edges


def _unwind(previous: dict[int, int], last: int) -> list[int]:
    path = [last]
    while path[-1] in previous:
        path.append(previous[path[-1]])
    return path[::-1]


def fallback_limit_mps(lanelet: Lanelet) -> float:
    """The documented limit of a lanelet without a speed sign (module docstring)."""
    types = set(lanelet.lanelet_type or ())
    if types & HIGHWAY_TYPES:
        return HIGHWAY_FALLBACK_LIMIT_MPS
    if LaneletType.COUNTRY in types:
        return COUNTRY_FALLBACK_LIMIT_MPS
    return URBAN_FALLBACK_LIMIT_MPS
