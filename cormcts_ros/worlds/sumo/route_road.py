"""The planner's road along a route through any SUMO network (read with sumolib).

Given a network and the ego's route (a list of edge ids), :func:`route_road` builds what
the planner plans on:

- the **modelled road**: the route up to where it leaves the main road (the *decision
  edge*; the whole route when it never does), plus the main road's continuation past
  that point (``CONTINUATION_M``), so vehicles that drive on are still seen;
- **bands**: every lane of a modelled edge is a band, numbered from the right over the
  whole road. Consecutive edges are matched through their connections (the connection
  whose lanes meet most closely fixes the shift), so a lane added on the right (an
  on-ramp's acceleration lane) becomes band 0 and the through lanes keep their bands;
- the **reference line**: the centre of band 0, taken from the lane shapes of the edges
  and the junction (internal) lanes between them, shifted to band 0 where the rightmost
  lane of an edge is a higher band; a straight line gives the exact
  :class:`~cormcts_ros.planner.road.StraightRoadFrame`, anything else a
  :class:`~cormcts_ros.planner.reference_line.ReferenceLineFrame` from the polyline;
- **lanes**: a run of a band starts where its first lane starts (``-inf`` on the first
  edge) and ends where its lane has no connection onward to the same band on the next
  modelled edge (``+inf`` on the last): lane drops, acceleration lanes, deceleration
  lanes that only lead off the route and turn lanes at a stop line all end there. A band
  can have several runs (an acceleration lane, later a deceleration lane);
- **windows**: the planner's :class:`~cormcts_ros.planner.road.Road` has one
  ``[start_s_m, end_s_m]``, one width and one limit per lane, so the road is cut into
  windows at every lane start and run end (:meth:`RouteRoad.road_at`): in each, a band
  is its run there (or the next one ahead), with the width and the speed limit of its
  lane there, from the network;
- the **mission** from the route: ``drive_on`` when it stays on the main road (goal: the
  end of the goal edge); ``take_exit`` when it leaves through a branch (an
  :class:`~cormcts_ros.planner.road.ExitRamp` from the lane that connects to the branch,
  window ``EXIT_WINDOW_M`` before the split); ``turn_left`` when the branch is a left
  turn (SUMO direction ``l``: an :class:`~cormcts_ros.planner.road.Intersection` at the
  end of the turn lane).

Not read: traffic lights and right of way (the harness drives with right of way off),
lane permissions (all lanes are taken as open to cars), elevation, lane-change
prohibitions, width changes inside an edge. Only the first departure from the main road
is a decision; what follows it is SUMO's to drive.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.reference_line import ReferenceLine, ReferenceLineFrame
from cormcts_ros.planner.road import ExitRamp, Intersection, Lane, Road, StraightRoadFrame
from cormcts_ros.planner.scene import Mission

EXIT_WINDOW_M = 60.0  # [m] diverge window before the split (scenario files: exit length_m 60)
TURN_WINDOW_M = 5.0  # [m] mission.turn_left window before the stop line (scenario default)
CONTINUATION_M = 300.0  # [m] main road modelled past the decision edge (or the route's end)
GOAL_BEFORE_EDGE_END_M = 10.0  # [m] a drive-on goal: this far before the goal edge's end
STRAIGHT_TOLERANCE_M = 1e-6  # [m] a reference polyline this close to a line is straight
POINT_MERGE_M = 0.5  # [m] reference points closer than this to the previous one are dropped
# [m] a curved reference polyline is resampled this evenly before the spline fit: net.xml
# keeps 0.01 m, and unevenly spaced points (junction lanes) would show as curvature noise
REFERENCE_SPACING_M = 5.0
TABLE_STEP_M = 2.0  # [m] lane shapes resampled this finely for station <-> lane position
SPEED_HINT_TOLERANCE_MPS = 0.006  # [m/s] net.xml keeps speeds to 0.01 m/s
MAX_VIA_LANES = 8  # [-] internal lanes followed through one junction
WINDOW_PROBE_M = 1e-6  # [m] a window's road is read this far past its start
TURN_LEFT_DIRECTIONS = frozenset({"l"})  # SUMO link directions of a left turn at a junction
LEFT_EXIT_DIRECTIONS = frozenset({"L"})  # partly left: a branch off the left side

Points = np.ndarray  # N x 2 world points [m]


@dataclass(frozen=True)
class EdgeRoles:
    """What the edges of a route are to the harness (routes, outcomes, perception)."""

    route: tuple[str, ...]  # the ego's route, up to the goal edge
    main_edges: tuple[str, ...]  # the modelled road, in driving order
    approach_edge: str  # decision edge (the route leaves the main road at its end), or route[0]
    mission_edges: tuple[str, ...] = ()  # reaching one completes the mission
    miss_edges: tuple[str, ...] = ()  # reaching one fails it (main road past the exit...)
    # per SUMO lane of the approach edge: the route that follows that lane at the split
    lane_routes: tuple[tuple[str, ...], ...] = ()
    mission_route: tuple[str, ...] = ()  # route to the goal (SUMO's driver, traffic "to the goal")
    other_routes: tuple[tuple[str, ...], ...] = ()  # the other ways out at the split
    # where traffic enters the modelled road: (edge id, lanes): the route's start, on-ramps
    entries: tuple[tuple[str, int], ...] = ()
    decision_node: str = ""  # the junction where the route leaves the main road

    def in_decision_junction(self, edge_id: str) -> bool:
        """True on the internal lanes of the split's junction (SUMO ids ``:<node>_<n>``)."""
        return bool(self.decision_node) and edge_id.startswith(f":{self.decision_node}_")


@dataclass(frozen=True, eq=False)
class LanePiece:
    """One SUMO lane of a modelled edge, as a piece of a band (stations along the road)."""

    edge_id: str
    lane_index: int  # SUMO index on its edge (0 = rightmost)
    band: int  # the planner's lane (0 = rightmost band of the road)
    width_m: float
    speed_limit_mps: float
    start_s_m: float  # [m] station of the lane's first shape point
    end_s_m: float  # [m] station of its last shape point
    table_s_m: np.ndarray  # [m] stations of resampled shape points (increasing)
    table_pos_m: np.ndarray  # [m] SUMO lane positions of those points
    exact_straight: bool = False  # straight road, lane length = shape length: pos = s - start

    def station_m(self, lane_position_m: float) -> float:
        """Station of a SUMO lane position on this lane."""
        if self.exact_straight:
            return self.start_s_m + lane_position_m
        return float(np.interp(lane_position_m, self.table_pos_m, self.table_s_m))

    def lane_position_m(self, s_m: float) -> float:
        """SUMO lane position of station ``s_m`` (clamped to the lane)."""
        if self.exact_straight:
            return min(max(s_m - self.start_s_m, 0.0), float(self.table_pos_m[-1]))
        return float(np.interp(s_m, self.table_s_m, self.table_pos_m))


@dataclass(frozen=True, eq=False)
class RouteRoad:
    """The planner's road along a route, and what the harness needs to map it to SUMO."""

    frame: Any  # RoadFrame: StraightRoadFrame or ReferenceLineFrame
    roles: EdgeRoles
    mission: Mission
    goal_s_m: float  # [m] drive on: success past this station; exit/turn: the split/stop line
    band_offsets: dict[str, int]  # band of lane 0 of each modelled edge
    pieces: tuple[LanePiece, ...]
    lane_offset_error_m: float  # [m] worst |d - band centre| of the modelled lane shapes
    window_starts_m: tuple[float, ...]  # [m] where each window after the first begins
    window_roads: tuple[Road, ...]  # one per window (equal roads are one object)

    @property
    def road(self) -> Road:
        """The road of the first window (the only one when widths and limits never change)."""
        return self.window_roads[0]

    @property
    def has_decision_point(self) -> bool:
        return bool(self.roles.mission_edges)

    @property
    def decision_s_m(self) -> float:
        """Station of the split / stop line (nan on a drive-on route)."""
        return self.goal_s_m if self.has_decision_point else math.nan

    def road_at(self, s_m: float) -> Road:
        """The road of the window containing station ``s_m``."""
        return self.window_roads[bisect.bisect_right(self.window_starts_m, s_m)]

    def band_offset(self, edge_id: str) -> int | None:
        """Band of lane 0 of ``edge_id`` (None off the modelled road and on junctions)."""
        return self.band_offsets.get(edge_id)

    def piece(self, edge_id: str, lane_index: int) -> LanePiece | None:
        """The piece of a SUMO lane of the modelled road."""
        for piece in self.pieces:
            if piece.edge_id == edge_id and piece.lane_index == lane_index:
                return piece
        return None

    def locate(self, band: int, s_m: float) -> LanePiece | None:
        """The lane of ``band`` that covers station ``s_m`` (None where the band is absent)."""
        for piece in self.pieces:
            if piece.band == band and piece.start_s_m <= s_m <= piece.end_s_m:
                return piece
        return None


# --- reading the network -----------------------------------------------------------------


def read_net(net_file: Path) -> Any:
    """The sumolib network with its junction (internal) lanes."""
    import sumolib  # deferred: the SUMO extra is optional

    return sumolib.net.readNet(str(net_file), withInternal=True)


def _check_route(net: Any, route: Sequence[str]) -> None:
    if not route:
        raise ConfigError("route: at least one edge is required")
    for edge_id in route:
        if not net.hasEdge(edge_id) or edge_id.startswith(":"):
            raise ConfigError(f"route: {edge_id!r} is not an edge of the network")
    for a, b in zip(route[:-1], route[1:]):
        if net.getEdge(b) not in net.getEdge(a).getOutgoing():
            raise ConfigError(f"route: no connection from edge {a!r} to {b!r}")


def _direction_rad(points: Sequence[tuple[float, float]], at_end: bool) -> float:
    (x0, y0), (x1, y1) = (points[-2], points[-1]) if at_end else (points[0], points[1])
    return math.atan2(y1 - y0, x1 - x0)


def _turn_rad(edge: Any, successor: Any) -> float:
    """Heading change from the end of ``edge`` to the start of ``successor``."""
    change = _direction_rad(successor.getShape(), False) - _direction_rad(edge.getShape(), True)
    return abs((change + math.pi) % (2.0 * math.pi) - math.pi)


def main_successor(edge: Any) -> Any | None:
    """The edge the main road continues on: straight links first, then most lanes, least turn."""
    outgoing = edge.getOutgoing()
    if not outgoing:
        return None

    def rank(item: tuple[Any, list]) -> tuple[bool, int, float, str]:
        successor, connections = item
        straight = any(c.getDirection() == "s" for c in connections)
        return (not straight, -len(connections), _turn_rad(edge, successor), successor.getID())

    return min(outgoing.items(), key=rank)[0]


def _continuation(edge: Any, route: Sequence[str]) -> list[Any]:
    """Main-road edges after ``edge`` (not on the route), up to CONTINUATION_M."""
    edges, length_m = [], 0.0
    current = main_successor(edge)
    while current is not None and length_m < CONTINUATION_M and current.getID() not in route:
        if current in edges:
            break
        edges.append(current)
        length_m += current.getLength()
        current = main_successor(current)
    return edges


def _decision_index(net: Any, route: Sequence[str]) -> int | None:
    """Index of the route edge after which the route leaves the main road (None: never)."""
    for i, (a, b) in enumerate(zip(route[:-1], route[1:])):
        if main_successor(net.getEdge(a)).getID() != b:
            return i
    return None


# --- bands -------------------------------------------------------------------------------


def _gap_m(connection: Any) -> float:
    (x0, y0), (x1, y1) = (
        connection.getFromLane().getShape()[-1],
        connection.getToLane().getShape()[0],
    )
    return math.hypot(x1 - x0, y1 - y0)


def _band_shift(edge: Any, successor: Any) -> int:
    """Band of successor lane 0 minus band of edge lane 0, from the closest-meeting connection."""
    connections = edge.getOutgoing()[successor]
    best = min(connections, key=lambda c: (_gap_m(c), c.getFromLane().getIndex()))
    return best.getFromLane().getIndex() - best.getToLane().getIndex()


def _band_offsets(edges: Sequence[Any]) -> dict[str, int]:
    offsets = {edges[0].getID(): 0}
    for a, b in zip(edges[:-1], edges[1:]):
        offsets[b.getID()] = offsets[a.getID()] + _band_shift(a, b)
    low = min(offsets.values())
    return {edge_id: offset - low for edge_id, offset in offsets.items()}


def _nominal_widths(edges: Sequence[Any], offsets: dict[str, int], bands: int) -> list[float]:
    """Each band's width where it first appears."""
    widths: list[float | None] = [None] * bands
    for edge in edges:
        for lane in edge.getLanes():
            band = offsets[edge.getID()] + lane.getIndex()
            if widths[band] is None:
                widths[band] = float(lane.getWidth())
    return [float(w) for w in widths]  # every band appears on some edge


def band_centres_d_m(widths_m: Sequence[float]) -> list[float]:
    """Lateral positions of the band centres for these widths (band 0 at d = 0), as Road does."""
    centres = [0.0]
    for right, left in zip(widths_m[:-1], widths_m[1:]):
        centres.append(centres[-1] + 0.5 * (right + left))
    return centres


def _edge_widths(edge: Any, offset: int, nominal: Sequence[float]) -> list[float]:
    widths = list(nominal)
    for lane in edge.getLanes():
        widths[offset + lane.getIndex()] = float(lane.getWidth())
    return widths


# --- the reference line ------------------------------------------------------------------


def _shift_right(points: Points, d_m: float) -> Points:
    """A polyline moved ``d_m`` to its right (normals from central differences)."""
    if d_m == 0.0 or len(points) < 2:
        return points
    tangent = np.gradient(points, axis=0)
    tangent /= np.hypot(tangent[:, 0], tangent[:, 1])[:, None]
    left = np.column_stack((-tangent[:, 1], tangent[:, 0]))
    return points - d_m * left


def _via_shape(net: Any, connection: Any) -> list[tuple[float, float]]:
    """Shape of the junction lanes a connection drives through."""
    points: list[tuple[float, float]] = []
    via = connection.getViaLaneID()
    for _ in range(MAX_VIA_LANES):
        if not via:
            break
        lane = net.getLane(via)
        points.extend(lane.getShape())
        onward = lane.getOutgoing()  # a junction lane has one successor
        via = onward[0].getViaLaneID() if onward else ""
    return points


def _junction_points(
    net: Any, edge: Any, successor: Any, offsets: dict[str, int], centres: Sequence[float]
) -> Points:
    """Band-0 points through the junction between two modelled edges (lowest shared band)."""
    shared = [
        c
        for c in edge.getOutgoing()[successor]
        if offsets[edge.getID()] + c.getFromLane().getIndex()
        == offsets[successor.getID()] + c.getToLane().getIndex()
    ]
    if not shared:
        return np.zeros((0, 2))
    connection = min(shared, key=lambda c: c.getFromLane().getIndex())
    band = offsets[edge.getID()] + connection.getFromLane().getIndex()
    shape = np.asarray(_via_shape(net, connection), dtype=float).reshape(-1, 2)
    return _shift_right(shape, centres[band])


def _merged(points: Points) -> Points:
    """Consecutive points closer than POINT_MERGE_M dropped (the last one is kept)."""
    kept = [points[0]]
    for point in points[1:-1]:
        if math.hypot(*(point - kept[-1])) >= POINT_MERGE_M:
            kept.append(point)
    if math.hypot(*(points[-1] - kept[-1])) >= POINT_MERGE_M or len(kept) == 1:
        kept.append(points[-1])
    else:
        kept[-1] = points[-1]
    return np.asarray(kept)


def _reference_points(
    net: Any, edges: Sequence[Any], offsets: dict[str, int], nominal: Sequence[float]
) -> Points:
    parts: list[Points] = []
    for i, edge in enumerate(edges):
        offset = offsets[edge.getID()]
        centres = band_centres_d_m(_edge_widths(edge, offset, nominal))
        shape = np.asarray(edge.getLane(0).getShape(), dtype=float)
        parts.append(_shift_right(shape, centres[offset]))
        if i + 1 < len(edges):
            parts.append(_junction_points(net, edge, edges[i + 1], offsets, centres))
    return _merged(np.concatenate([p for p in parts if len(p)]))


def _is_straight(points: Points) -> bool:
    start, end = points[0], points[-1]
    chord = end - start
    length = math.hypot(*chord)
    if length <= 0.0:
        return False
    rel = points - start
    lateral = np.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0]) / length
    forward = (rel @ chord) / length
    return bool(lateral.max() <= STRAIGHT_TOLERANCE_M and np.all(np.diff(forward) > 0.0))


def reference_frame(points: Points, start_s_m: float) -> Any:
    """The road frame of a band-0 polyline whose first point is at station ``start_s_m``.

    A straight polyline gives the exact straight frame (so straight networks keep s = x);
    anything else the spline reference line through it.
    """
    if _is_straight(points):
        heading = math.atan2(points[-1][1] - points[0][1], points[-1][0] - points[0][0]) + 0.0
        origin_x = float(points[0][0]) - start_s_m * math.cos(heading)
        origin_y = float(points[0][1]) - start_s_m * math.sin(heading)
        return StraightRoadFrame(origin_x, origin_y, heading, "map")
    even = _evenly_spaced(points, REFERENCE_SPACING_M)
    return ReferenceLineFrame(ReferenceLine.from_polyline(even, s_offset_m=start_s_m), "map")


def _evenly_spaced(points: Points, spacing_m: float) -> Points:
    """Points along a polyline at equal arc-length steps of about ``spacing_m`` (ends kept)."""
    along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))))
    at = np.linspace(0.0, along[-1], max(2, round(along[-1] / spacing_m) + 1))
    return np.column_stack(
        (np.interp(at, along, points[:, 0]), np.interp(at, along, points[:, 1]))
    )


# --- lanes -------------------------------------------------------------------------------


def _resampled(shape: Points) -> tuple[Points, np.ndarray]:
    """Shape points at most TABLE_STEP_M apart, and their distances along the shape."""
    steps = np.hypot(*np.diff(shape, axis=0).T)
    along = np.concatenate(([0.0], np.cumsum(steps)))
    count = max(2, math.ceil(along[-1] / TABLE_STEP_M) + 1)
    fine = np.linspace(0.0, along[-1], count)
    return np.column_stack(
        (np.interp(fine, along, shape[:, 0]), np.interp(fine, along, shape[:, 1]))
    ), fine


def _speed_mps(lane: Any, hints: Sequence[float]) -> float:
    """The lane's limit; a hint (the exact value a generator asked for) replaces its rounding."""
    speed = float(lane.getSpeed())
    for hint in hints:
        if abs(speed - hint) <= SPEED_HINT_TOLERANCE_MPS:
            return hint
    return speed


def _piece(frame: Any, edge: Any, lane: Any, band: int, hints: Sequence[float]) -> LanePiece:
    shape = np.asarray(lane.getShape(), dtype=float)
    points, along = _resampled(shape)
    s, _ = frame.to_road_array(points[:, 0], points[:, 1])
    s = np.maximum.accumulate(s)  # a lane runs forward along the road
    scale = float(lane.getLength()) / along[-1] if along[-1] > 0.0 else 1.0
    start_s = float(frame.to_road(float(shape[0][0]), float(shape[0][1]))[0])
    end_s = float(frame.to_road(float(shape[-1][0]), float(shape[-1][1]))[0])
    exact = isinstance(frame, StraightRoadFrame) and abs(scale - 1.0) < 1e-9
    return LanePiece(
        edge.getID(),
        lane.getIndex(),
        band,
        float(lane.getWidth()),
        _speed_mps(lane, hints),
        start_s,
        end_s,
        s,
        along * scale,
        exact,
    )


def _continues(edge: Any, successor: Any, lane_index: int, offsets: dict[str, int]) -> bool:
    """True when the lane connects to the same band on the next modelled edge."""
    band = offsets[edge.getID()] + lane_index
    return any(
        c.getFromLane().getIndex() == lane_index
        and offsets[successor.getID()] + c.getToLane().getIndex() == band
        for c in edge.getOutgoing()[successor]
    )


Run = tuple[float, float]  # [m] (start, end) stations of one stretch of a band


def _band_runs(
    edges: Sequence[Any], offsets: dict[str, int], pieces: Sequence[LanePiece], bands: int
) -> list[list[Run]]:
    """Each band's runs: stretches of lanes joined by same-band connections.

    A run starting on the first modelled edge starts at -inf, one reaching the last ends
    at inf (the road goes on beyond what is modelled).
    """
    by_key = {(p.edge_id, p.lane_index): p for p in pieces}
    runs: list[list[Run]] = []
    for band in range(bands):
        own: list[Run] = []
        start = None
        for i, edge in enumerate(edges):
            index = band - offsets[edge.getID()]
            if not 0 <= index < edge.getLaneNumber():
                continue
            piece = by_key[(edge.getID(), index)]
            if start is None:
                start = -math.inf if i == 0 else piece.start_s_m
            last = i + 1 == len(edges)
            if last or not _continues(edge, edges[i + 1], index, offsets):
                own.append((float(start), math.inf if last else piece.end_s_m))
                start = None
        runs.append(own)
    return runs


def _run_at(runs: Sequence[Run], s_m: float) -> Run:
    """The run containing ``s_m``; else the next one ahead; else the last one (ended)."""
    for run in runs:
        if run[0] <= s_m <= run[1]:
            return run
    ahead = [run for run in runs if run[0] > s_m]
    return min(ahead) if ahead else runs[-1]


def _band_piece(band: int, s_m: float, pieces: Sequence[LanePiece]) -> LanePiece | None:
    """The band's lane covering ``s_m``; else the next one ahead; else the last one behind."""
    own = [p for p in pieces if p.band == band]
    covering = [p for p in own if p.start_s_m <= s_m <= p.end_s_m]
    if covering:
        return covering[0]
    ahead = [p for p in own if p.start_s_m > s_m]
    if ahead:
        return min(ahead, key=lambda p: p.start_s_m)
    return max(own, key=lambda p: p.end_s_m) if own else None


def _road_at(
    s_m: float,
    pieces: Sequence[LanePiece],
    runs: Sequence[Sequence[Run]],
    nominal: Sequence[float],
    exits: tuple[ExitRamp, ...],
    intersection: Intersection | None,
) -> Road:
    """The road at ``s_m``: each band's run there (or the next one), its width and limit
    there (the nominal width where it is absent)."""
    lanes = []
    for band, own in enumerate(runs):
        start, end = _run_at(own, s_m)
        piece = _band_piece(band, s_m, pieces)
        covers = piece is not None and piece.start_s_m <= s_m <= piece.end_s_m
        width = piece.width_m if covers else nominal[band]
        lanes.append(Lane(width, piece.speed_limit_mps, start, end))
    return Road(tuple(lanes), exits, intersection)


def _windows(
    pieces: Sequence[LanePiece],
    runs: Sequence[Sequence[Run]],
    nominal: Sequence[float],
    exits: tuple[ExitRamp, ...],
    intersection: Intersection | None,
) -> tuple[tuple[float, ...], tuple[Road, ...]]:
    """Window boundaries (where a lane begins, where a run ends) and one Road per window
    (equal roads are one object)."""
    first = min(p.start_s_m for p in pieces)
    run_ends = {end for own in runs for _, end in own if math.isfinite(end)}
    breaks = sorted(({p.start_s_m for p in pieces} | run_ends) - {first})
    roads: list[Road] = []
    for probe in [first - 1.0] + [b + WINDOW_PROBE_M for b in breaks]:
        road = _road_at(probe, pieces, runs, nominal, exits, intersection)
        roads.append(next((r for r in roads if r == road), road))
    return tuple(breaks), tuple(roads)


# --- mission -----------------------------------------------------------------------------


def _branch_features(
    decision: Any,
    branch: Any,
    offsets: dict[str, int],
    pieces: Sequence[LanePiece],
    runs: Sequence[Sequence[Run]],
) -> tuple[tuple[ExitRamp, ...], Intersection | None, Mission, float]:
    """Exit or intersection where the route leaves the main road, the mission, the split s."""
    connections = decision.getOutgoing()[branch]
    offset = offsets[decision.getID()]
    lanes = sorted({c.getFromLane().getIndex() for c in connections})
    direction = connections[0].getDirection()
    by_key = {(p.edge_id, p.lane_index): p for p in pieces}
    if direction in TURN_LEFT_DIRECTIONS:
        lane = lanes[0]  # the rightmost lane that turns left
        stop = by_key[(decision.getID(), lane)].end_s_m
        intersection = Intersection(stop, offset + lane, decision.getToNode().getID())
        return (), intersection, Mission.turn_left(intersection, TURN_WINDOW_M), stop
    lane = lanes[0] if direction in LEFT_EXIT_DIRECTIONS else lanes[-1]  # nearest the main road
    band = offset + lane
    split = by_key[(decision.getID(), lane)].end_s_m
    start = max(split - EXIT_WINDOW_M, _run_at(runs[band], split)[0])
    ramp = ExitRamp(band, start, split, branch.getID())
    return (ramp,), None, Mission.take_exit(ramp), split


def _lane_route(
    decision: Any, lane_index: int, route: tuple[str, ...], k: int, others: list[tuple[str, ...]]
) -> tuple[str, ...]:
    """The ego's route when it is in ``lane_index`` of the decision edge at the split."""
    reached = {c.getTo().getID() for c in decision.getLane(lane_index).getOutgoing()}
    if route[k + 1] in reached:
        return route
    for other in others:
        if other[k + 1] in reached:
            return other
    return route


def _entries(modelled: Sequence[Any]) -> tuple[tuple[str, int], ...]:
    """The first modelled edge and every other edge that feeds into the modelled road."""
    ids = {e.getID() for e in modelled}
    entries = [(modelled[0].getID(), modelled[0].getLaneNumber())]
    for edge in modelled:
        for feeder in edge.getIncoming():
            if feeder.getID() not in ids and feeder.getFunction() != "internal":
                entries.append((feeder.getID(), feeder.getLaneNumber()))
    return tuple(dict.fromkeys(entries))


def _roles(net: Any, route: tuple[str, ...], k: int | None, modelled: Sequence[Any]) -> EdgeRoles:
    main = tuple(e.getID() for e in modelled)
    if k is None:
        return EdgeRoles(route, main, route[0], mission_route=route, entries=_entries(modelled))
    decision = net.getEdge(route[k])
    prefix = route[: k + 1]
    continuation = tuple(e.getID() for e in modelled[k + 1 :])
    others = [prefix + continuation] if continuation else []
    for successor in decision.getOutgoing():
        if successor.getID() not in (route[k + 1],) + continuation[:1]:
            others.append(prefix + (successor.getID(),))
    lane_routes = tuple(
        _lane_route(decision, i, route, k, others) for i in range(decision.getLaneNumber())
    )
    return EdgeRoles(
        route,
        main,
        route[k],
        mission_edges=(route[-1],),
        miss_edges=tuple(o[k + 1] for o in others),
        lane_routes=lane_routes,
        mission_route=route,
        other_routes=tuple(others),
        entries=_entries(modelled),
        decision_node=decision.getToNode().getID(),
    )


def _lane_offset_error_m(
    frame: Any, edges: Sequence[Any], offsets: dict[str, int], nominal: Sequence[float]
) -> float:
    """Worst distance of a modelled lane's shape points from its band centre."""
    worst = 0.0
    for edge in edges:
        offset = offsets[edge.getID()]
        centres = band_centres_d_m(_edge_widths(edge, offset, nominal))
        for lane in edge.getLanes():
            shape = np.asarray(lane.getShape(), dtype=float)
            _, d = frame.to_road_array(shape[:, 0], shape[:, 1])
            worst = max(worst, float(np.abs(d - centres[offset + lane.getIndex()]).max()))
    return worst


def route_road(
    net: Any,
    route: Sequence[str],
    goal_edge: str | None = None,
    start_s_m: float = 0.0,
    speed_hints_mps: Sequence[float] = (),
) -> RouteRoad:
    """The planner's road along ``route`` (edge ids) through a sumolib network ``net``.

    ``goal_edge`` (default: the last route edge) truncates the route; ``start_s_m`` is
    the station of the route's start; ``speed_hints_mps`` are exact limits that the
    network file stores rounded (generated networks).
    """
    _check_route(net, route)
    route = tuple(route)
    if goal_edge is not None:
        if goal_edge not in route:
            raise ConfigError(f"goal_edge: {goal_edge!r} is not on the route")
        route = route[: route.index(goal_edge) + 1]
    k = _decision_index(net, route)
    main_part = [net.getEdge(e) for e in (route if k is None else route[: k + 1])]
    modelled = main_part + _continuation(main_part[-1], route)
    offsets = _band_offsets(modelled)
    bands = max(offsets[e.getID()] + e.getLaneNumber() for e in modelled)
    nominal = _nominal_widths(modelled, offsets, bands)
    frame = reference_frame(_reference_points(net, modelled, offsets, nominal), start_s_m)
    pieces = tuple(
        _piece(frame, edge, lane, offsets[edge.getID()] + lane.getIndex(), speed_hints_mps)
        for edge in modelled
        for lane in edge.getLanes()
    )
    runs = _band_runs(modelled, offsets, pieces, bands)
    if k is None:
        exits, intersection, mission = (), None, Mission.drive_on()
        goal_x, goal_y = net.getEdge(route[-1]).getLane(0).getShape()[-1]
        goal = float(frame.to_road(float(goal_x), float(goal_y))[0]) - GOAL_BEFORE_EDGE_END_M
    else:
        decision, branch = net.getEdge(route[k]), net.getEdge(route[k + 1])
        exits, intersection, mission, goal = _branch_features(
            decision, branch, offsets, pieces, runs
        )
    breaks, roads = _windows(pieces, runs, nominal, exits, intersection)
    mission.validate(roads[0])
    return RouteRoad(
        frame,
        _roles(net, route, k, modelled),
        mission,
        float(goal),
        offsets,
        pieces,
        _lane_offset_error_m(frame, modelled, offsets, nominal),
        breaks,
        roads,
    )
