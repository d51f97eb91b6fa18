"""The planner's road along a route on a CommonRoad lanelet network (curved road model).

The route's leg is cut into cross-sections, lanes, a base line and branches by
:func:`cormcts_ros.maps.corridor.build_corridor` (the Lanelet2 road builder), reading the
network through :class:`~.lanelets.CommonRoadLanes`. The road is then the Lanelet2
road builder's window (:mod:`cormcts_ros.maps.lanelet2_road`) over the **whole** leg,
anchored at the ego's start: ``s = 0`` at the ego, the reference line is the centre of
lane 0 (the rightmost lane that has not ended behind the ego), lanes begin and end where
their lanelets do, merging lanes end and split lanes begin, a branch to the right is an
exit (its deceleration lane's extent is the window) and a ``left`` turn an intersection.
The mission is where the route leaves the road: ``take_exit`` / ``turn_left``, else
``drive_on``. One road serves the whole episode (CommonRoad scenarios cover a few hundred
metres).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from cormcts_ros.maps.corridor import build_corridor
from cormcts_ros.maps.lanelet2_map import MapError
from cormcts_ros.maps.lanelet2_road import _Anchor, _assemble, _window_chains, _window_line
from cormcts_ros.planner.reference_line import ReferenceLineFrame
from cormcts_ros.planner.road import Road
from cormcts_ros.planner.scene import Mission
from cormcts_ros.worlds.commonroad.lanelets import CommonRoadLanes

DEFAULT_MARGIN_M = 300.0  # [m] road kept behind the route's start and past its end
FRAME_ID = "map"  # CommonRoad scenarios are in one Cartesian frame


@dataclass(frozen=True)
class RouteRoad:
    """The road of a route: frame, lanes, mission, and where the start lies on it."""

    frame: ReferenceLineFrame
    road: Road
    mission: Mission
    route_ids: tuple[int, ...]
    lane_lanelet_ids: tuple[tuple[int, ...], ...]  # per lane: its lanelets
    start_s_m: float  # [m] station of the start point (0 by construction, up to projection)
    start_d_m: float  # [m] its lateral position (from lane 0's centre)


def road_along_route(
    lanes: CommonRoadLanes,
    route_ids: Sequence[int],
    start_xy_m: tuple[float, float],
    margin_m: float = DEFAULT_MARGIN_M,
) -> RouteRoad:
    """The road along ``route_ids`` with stations from the start point (module docstring)."""
    corridor = build_corridor(lanes, list(route_ids), 0, margin_m)  # type: ignore[arg-type]
    line = corridor.line
    base_s, base_d = line.project_scalar(float(start_xy_m[0]), float(start_xy_m[1]))
    lo, hi = line.start_s_m, line.end_s_m
    chains = _window_chains(corridor, lo, hi, base_s)
    if not chains:
        raise MapError(f"commonroad: no lane of the route near the start (s={base_s:.1f} m)")
    heading = float(line.evaluate_scalar(base_s)[2])
    anchor = _Anchor(0, 0, base_s, heading, chains[0].offset_m)
    frame = ReferenceLineFrame(_window_line(corridor, anchor, lo, hi), FRAME_ID)
    window = _assemble(corridor, chains, anchor, None, lo, hi, (base_s, base_d), frame)
    return RouteRoad(
        frame,
        window.road,
        window.mission,
        tuple(int(i) for i in route_ids),
        window.lane_lanelet_ids,
        window.ego_s_m,
        window.ego_d_m,
    )
