"""The planner's road around the ego from a Lanelet2 map and a route: a rolling window.

``RoadWindowBuilder(map, route_lanelet_ids=[...])`` or ``(map, goal_xy_m=(x, y))`` (routed
with the map's routing graph from the ego's first position), then every cycle
``builder.window(ego_x_m, ego_y_m)`` -> :class:`RoadWindow`: a
:class:`~cormcts_ros.planner.reference_line.ReferenceLineFrame`, a
:class:`~cormcts_ros.planner.road.Road`, the :class:`~cormcts_ros.planner.scene.Mission`
and the lanelet ids of each lane, covering ``behind_m`` behind to ``ahead_m`` ahead.

**Read from the map.** Lanelets (``type=lanelet``) a vehicle may use under Lanelet2's
traffic rules for Germany (so ``subtype`` road/highway/..., ``one_way``, ``participant:*``
tags decide passability and direction); their bounds (centre line = mean of the bounds;
width = mean distance between them); the routing graph's successors and neighbours, where
the bounds' line types (``type``/``subtype``, e.g. ``line_thin`` + ``dashed`` vs
``solid``) decide whether a lane change is allowed; ``speed_limit`` through the traffic
rules' ``speedLimit`` (with its defaults by ``location`` / ``subtype``, and speed-limit
regulatory elements); ``turn_direction`` (left / right / straight) to tell turns from
the road that keeps going; ``local_x`` / ``local_y`` on points (else a projector:
:mod:`cormcts_ros.maps.lanelet2_map`).

**Ignored.** Traffic lights, stop signs and right-of-way elements (only the stop line at
the end of a left turn's approach lanelet is used), crosswalks, areas, parking, other
participants' lanelets, elevation, neighbours that do not share a bound, and bidirectional
lanelets (``one_way=no``) where the route would use them against their drawn direction.

**The road.** Built along the route's leg (:mod:`cormcts_ros.maps.corridor`):

- lanes: the route lanelet and its neighbours reachable by allowed lane changes; a lane
  beyond a line that forbids the change is not a lane (its lanelets are listed as
  ``blocked_lanelet_ids``); lane 0 is the rightmost lane in the window; lanes that ended
  behind the ego are left out;
- each lane's width is the **mean** over its part inside the window (length-weighted);
  its speed limit is that of its lanelet at the ego's station;
- lanes begin / end where their lanelets do (inside the window; otherwise they are open);
- an exit branching off to the right is an :class:`ExitRamp` (a deceleration lanelet's
  extent, or FORK_WINDOW_M before a fork); the route leaving through it -> ``take_exit``;
  a route turning left (``turn_direction=left``) -> :class:`Intersection` with its stop
  line at the end of the lanelet before the turn and ``turn_left``; a right turn is a
  ``take_exit`` of a window before it; a route that stays on the road -> ``drive_on``.

**Stations.** The window's reference line is the centre of lane 0; ``s`` is its arc length
from the **anchor**, a station near the ego. Windows with the same ``anchor_id`` share
stations. The builder re-anchors at the ego when the ego is ``reanchor_after_m`` past the
anchor, when lane 0 changes or when the ego moves to the next leg; the new window's
``station_shift_m`` is what to add to the previous window's stations (``None``: not a
shift; drop what holds stations, e.g. a kept search tree).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import lanelet2.geometry
import numpy as np
from lanelet2.core import BasicPoint2d

from cormcts_ros.maps.corridor import (
    EXIT,
    LEFT_TURN,
    RIGHT_TURN,
    Branch,
    Chain,
    Corridor,
    build_corridor,
    refine_station_scalar,
)
from cormcts_ros.maps.lanelet2_map import (
    LoadedMap,
    MapError,
    MapProjection,
    load_lanelet2_map,
    route_to_goal,
    validate_route,
)
from cormcts_ros.planner.reference_line import ReferenceLine, ReferenceLineFrame
from cormcts_ros.planner.road import INF_M, ExitRamp, Intersection, Lane, Road
from cormcts_ros.planner.scene import Mission

DEFAULT_BEHIND_M = 100.0  # [m] road kept behind the ego
DEFAULT_AHEAD_M = 300.0  # [m] road ahead of the ego (the planning horizon and more)
DEFAULT_REANCHOR_AFTER_M = 500.0  # [m] re-anchor once the ego is this far past the anchor
DEFAULT_MARGIN_M = 600.0  # [m] a leg's road is built this far past its ends
EDGE_TOLERANCE_M = 0.5  # [m] a lane reaching this close to the window's edge is open there
MIN_OFFSET_FACTOR = 0.2  # [-] lane 0 may not lie closer than this to a centre of curvature
MAX_LOCAL_JUMP_M = 50.0  # [m] farther from the last station: locate on the whole leg
MAX_LOCAL_OFFSET_M = 30.0  # [m] farther off the road: locate on the whole leg
NEXT_LEG_PROBE = 3  # [-] route lanelets of the next leg checked for the ego
WINDOW_QUANTUM_M = 10.0  # [m] window ends are rounded out to multiples of this
_anchor_ids = itertools.count(1)


@dataclass(frozen=True)
class WindowConfig:
    """How far the road is built and when stations are re-anchored."""

    reanchor_after_m: float = DEFAULT_REANCHOR_AFTER_M  # [m]
    margin_m: float = DEFAULT_MARGIN_M  # [m] must cover ahead_m (and behind_m)
    frame_id: str = "map"

    def __post_init__(self) -> None:
        for name in ("reanchor_after_m", "margin_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise MapError(f"road_window.{name}: must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class RoadWindow:
    """The road around the ego, in the stations of ``anchor_id`` (module docstring)."""

    frame: ReferenceLineFrame
    road: Road
    mission: Mission
    lane_lanelet_ids: tuple[tuple[int, ...], ...]  # per lane index: its lanelets in the window
    blocked_lanelet_ids: tuple[int, ...]  # neighbours across a line that forbids changing
    s_offset_m: float  # [m] station of s = 0 along the leg's base line (the anchor)
    anchor_id: int  # windows with the same id share stations
    station_shift_m: float | None  # add to the previous window's stations; None: drop them
    leg_index: int  # which part of the route (a new leg after each exit or turn)
    start_s_m: float  # [m] stations the window covers
    end_s_m: float  # [m]
    ego_s_m: float  # [m]
    ego_d_m: float  # [m]
    ego_off_road_m: float  # [m] distance of the ego outside the lanes' outer edges (0: on it)

    def lane_of_lanelet(self, lanelet_id: int) -> int | None:
        """Lane index of a lanelet in this window, if it is one of its lanes."""
        for lane, ids in enumerate(self.lane_lanelet_ids):
            if lanelet_id in ids:
                return lane
        return None


@dataclass(frozen=True)
class _Anchor:
    anchor_id: int
    leg_index: int
    base_s_m: float  # [m] station of the anchor on the leg's base line
    heading_rad: float  # [rad] base heading there (unwrapped)
    offset_m: float  # [m] lane 0's offset from the base line


class RoadWindowBuilder:
    """Rolling road windows along a route on a Lanelet2 map (module docstring).

    The per-leg geometry (cross-sections, lanes, base line) is built once; a window only
    slices it, so a rebuild every cycle is cheap.
    """

    def __init__(
        self,
        lanelet_map: str | Path | LoadedMap,
        route_lanelet_ids: Sequence[int] | None = None,
        goal_xy_m: tuple[float, float] | None = None,
        projection: MapProjection = MapProjection(),
        config: WindowConfig = WindowConfig(),
    ) -> None:
        if (route_lanelet_ids is None) == (goal_xy_m is None):
            raise MapError("road_window: give either route_lanelet_ids or goal_xy_m")
        self.map = (
            lanelet_map
            if isinstance(lanelet_map, LoadedMap)
            else load_lanelet2_map(lanelet_map, projection)
        )
        self.config = config
        self._goal = goal_xy_m
        self._route: list[int] | None = None
        self._legs: list[Corridor] = []
        self._leg = 0
        self._anchor: _Anchor | None = None
        self._last_s_m: float | None = None
        self._frame: ReferenceLineFrame | None = None
        self._frame_key: tuple[int, float, float] | None = None
        if route_lanelet_ids is not None:
            self._set_route(validate_route(self.map, route_lanelet_ids))

    # --- route ------------------------------------------------------------------------

    @property
    def route_lanelet_ids(self) -> tuple[int, ...]:
        """The route (empty until a goal has been routed from the ego's position)."""
        return tuple(self._route or ())

    def set_route(self, route_lanelet_ids: Sequence[int]) -> None:
        """Plan on a new route from the next window on (stations are re-anchored)."""
        self._goal = None
        self._set_route(validate_route(self.map, route_lanelet_ids))

    def set_goal(self, goal_xy_m: tuple[float, float]) -> None:
        """Route to a new goal from the ego's position at the next window (e.g. a goal pose
        arrived, or the ego missed the route's exit)."""
        self._goal = (float(goal_xy_m[0]), float(goal_xy_m[1]))
        self._route = None

    def _set_route(self, route: list[int]) -> None:
        self._route = route
        self._legs = [build_corridor(self.map, route, 0, self.config.margin_m)]
        self._leg = 0
        self._anchor = None
        self._last_s_m = None

    def leg(self, index: int) -> Corridor:
        """The corridor of a leg of the route (built on first use)."""
        while len(self._legs) <= index:
            start = self._legs[-1].next_route_index
            if start is None:
                raise MapError(f"road_window: the route has {len(self._legs)} legs")
            self._legs.append(build_corridor(self.map, self._route, start, self.config.margin_m))
        return self._legs[index]

    def reanchor(self) -> None:
        """Anchor the next window's stations at the ego (its station_shift_m tells how)."""
        if self._anchor is not None:
            self._anchor = replace(self._anchor, anchor_id=-self._anchor.anchor_id)

    # --- the window -------------------------------------------------------------------

    def window(
        self,
        ego_x_m: float,
        ego_y_m: float,
        behind_m: float = DEFAULT_BEHIND_M,
        ahead_m: float = DEFAULT_AHEAD_M,
        ego_yaw_rad: float | None = None,
    ) -> RoadWindow:
        """The road from ``behind_m`` behind the ego to ``ahead_m`` ahead of it
        (``ego_yaw_rad`` only picks the start lanelet when a goal is routed)."""
        if not (math.isfinite(ego_x_m) and math.isfinite(ego_y_m)):
            raise MapError("road_window: the ego position must be finite")
        if not (0.0 <= behind_m <= self.config.margin_m and 0.0 < ahead_m <= self.config.margin_m):
            raise MapError(
                f"road_window: behind_m/ahead_m must lie in [0, margin_m={self.config.margin_m}]"
            )
        if self._route is None:
            self._set_route(route_to_goal(self.map, (ego_x_m, ego_y_m), self._goal, ego_yaw_rad))
        self._advance_leg(ego_x_m, ego_y_m)
        corridor = self.leg(self._leg)
        ego_s, ego_d = self._locate(corridor, ego_x_m, ego_y_m)
        lo, hi = _window_range(corridor.line, ego_s, behind_m, ahead_m)
        chains = _window_chains(corridor, lo, hi, ego_s)
        if not chains:
            raise MapError(f"road_window: no lane of the route near s={ego_s:.1f} m")
        previous = self._anchor
        anchor = self._anchor_for(corridor, ego_s, chains[0].offset_m)
        key = (anchor.anchor_id, lo, hi)
        if self._frame_key != key:  # the window moved by a quantum: a new line
            line = _window_line(corridor, anchor, lo, hi)
            self._frame = ReferenceLineFrame(line, self.config.frame_id)
            self._frame_key = key
        return _assemble(
            corridor, chains, anchor, _shift(previous, anchor), lo, hi, (ego_s, ego_d), self._frame
        )

    def _advance_leg(self, x_m: float, y_m: float) -> None:
        """Move to the next leg once the ego is inside one of its first route lanelets."""
        corridor = self.leg(self._leg)
        if corridor.next_route_index is None:
            return
        probe = self._route[corridor.next_route_index :][:NEXT_LEG_PROBE]
        point = BasicPoint2d(float(x_m), float(y_m))
        if any(lanelet2.geometry.inside(self.map.lanelet(i), point) for i in probe):
            self._leg += 1
            self._last_s_m = None

    def _locate(self, corridor: Corridor, x_m: float, y_m: float) -> tuple[float, float]:
        """The ego's (S, d) on the leg's base line: Newton steps from the last station, or
        a search of the whole leg."""
        x_m, y_m = float(x_m), float(y_m)
        if self._last_s_m is not None:
            s, d = refine_station_scalar(corridor.line, x_m, y_m, self._last_s_m)
            if abs(s - self._last_s_m) <= MAX_LOCAL_JUMP_M and abs(d) <= MAX_LOCAL_OFFSET_M:
                self._last_s_m = s
                return s, d
        s, d = corridor.line.project_scalar(x_m, y_m)
        self._last_s_m = s
        return s, d

    def _anchor_for(self, corridor: Corridor, ego_s_m: float, offset_m: float) -> _Anchor:
        """Keep the anchor unless the ego is far past it, lane 0 or the leg changed."""
        anchor = self._anchor
        if (
            anchor is None
            or anchor.anchor_id < 0
            or anchor.leg_index != self._leg
            or anchor.offset_m != offset_m
            or abs(ego_s_m - anchor.base_s_m) > self.config.reanchor_after_m
        ):
            heading = float(corridor.line.evaluate_scalar(ego_s_m)[2])
            anchor = _Anchor(next(_anchor_ids), self._leg, ego_s_m, heading, offset_m)
            self._anchor = anchor
        return anchor


# --- window assembly (pure functions of a corridor) -------------------------------------


def _window_range(
    line: ReferenceLine, ego_s: float, behind_m: float, ahead_m: float
) -> tuple[float, float]:
    """Base stations of the window: at least behind_m / ahead_m around the ego, rounded
    out to WINDOW_QUANTUM_M (so the line is rebuilt only every quantum), within the leg."""
    lo = math.floor((ego_s - behind_m) / WINDOW_QUANTUM_M) * WINDOW_QUANTUM_M
    hi = math.ceil((ego_s + ahead_m) / WINDOW_QUANTUM_M) * WINDOW_QUANTUM_M
    return max(lo, line.start_s_m), min(hi, line.end_s_m)


def _window_chains(corridor: Corridor, lo: float, hi: float, ego_s: float) -> list[Chain]:
    """Lanes in [lo, hi], right to left: not exit lanes, not ended behind the ego, one per
    lateral band (the one nearest the ego where two never meet)."""
    first, last = corridor.section_index(lo), corridor.section_index(hi)
    candidates = []
    for chain in corridor.chains:
        if chain.is_exit_lane or chain.last_section < first or chain.first_section > last:
            continue
        if corridor.sections[chain.last_section].end_s_m < ego_s:
            continue
        candidates.append(chain)
    kept: list[Chain] = []
    for chain in sorted(candidates, key=lambda c: _gap_to_ego(corridor, c, ego_s)):
        width = _mean_width_m(corridor, chain, first, last, lo, hi)
        if all(abs(chain.offset_m - other.offset_m) >= 0.5 * width for other in kept):
            kept.append(chain)
    return sorted(kept, key=lambda c: c.offset_m)


def _gap_to_ego(corridor: Corridor, chain: Chain, ego_s: float) -> float:
    start = corridor.sections[chain.first_section].start_s_m
    end = corridor.sections[chain.last_section].end_s_m
    return max(start - ego_s, ego_s - end, 0.0)


def _overlap_m(corridor: Corridor, k: int, lo: float, hi: float) -> float:
    section = corridor.sections[k]
    return max(0.0, min(hi, section.end_s_m) - max(lo, section.start_s_m))


def _mean_width_m(
    corridor: Corridor, chain: Chain, first: int, last: int, lo: float, hi: float
) -> float:
    """Length-weighted mean width of the chain's lanelets inside [lo, hi]."""
    total = weighted = 0.0
    widths = []
    for k in range(max(first, chain.first_section), min(last, chain.last_section) + 1):
        width = chain.widths_m[k - chain.first_section]
        widths.append(width)
        overlap = _overlap_m(corridor, k, lo, hi)
        total += overlap
        weighted += overlap * width
    return weighted / total if total > 0.0 else float(np.mean(widths))


def _speed_limit_mps(corridor: Corridor, chain: Chain, ego_s: float) -> float:
    """The limit of the chain's lanelet at the ego's station (else its nearest one)."""
    k = int(np.clip(corridor.section_index(ego_s), chain.first_section, chain.last_section))
    return chain.speed_limits_mps[k - chain.first_section]


def _stations(anchor: _Anchor, corridor: Corridor, base_s: Sequence[float]) -> np.ndarray:
    """Window stations of base stations: lane 0's arc length from the anchor,
    s = (S - A) - offset * (heading(S) - heading(A))."""
    s = np.asarray(base_s, dtype=float)
    heading = corridor.line.evaluate(s)[2]
    return (s - anchor.base_s_m) - anchor.offset_m * (heading - anchor.heading_rad)


def _window_line(corridor: Corridor, anchor: _Anchor, lo: float, hi: float) -> ReferenceLine:
    """Lane 0's centre line over [lo, hi]: the base line's samples shifted by lane 0's
    offset (resampled to a uniform spacing when the offset is not zero)."""
    line = corridor.line
    h = line.spacing_m
    n = line.sample_count
    first = int(np.clip(math.floor((lo - line.s_offset_m) / h), 0, n - 2))
    last = int(np.clip(math.ceil((hi - line.s_offset_m) / h), first + 1, n - 1))
    part = slice(first, last + 1)
    x, y = line.x_m[part], line.y_m[part]
    heading, curvature = line.heading_rad[part], line.curvature_per_m[part]
    base_start = line.s_offset_m + first * h
    if anchor.offset_m == 0.0:
        return ReferenceLine(base_start - anchor.base_s_m, h, x, y, heading, curvature)
    delta = anchor.offset_m
    factor = 1.0 - curvature * delta
    if factor.min() < MIN_OFFSET_FACTOR:
        raise MapError(
            f"road_window: lane 0 lies {delta:.1f} m off a bend of radius "
            f"{1.0 / np.abs(curvature).max():.1f} m: too tight to build its centre line"
        )
    stations = (base_start + np.arange(x.size) * h - anchor.base_s_m) - delta * (
        heading - anchor.heading_rad
    )
    ox, oy = x - delta * np.sin(heading), y + delta * np.cos(heading)
    grid = np.linspace(stations[0], stations[-1], x.size)
    return ReferenceLine(
        float(grid[0]),
        float(grid[1] - grid[0]),
        np.interp(grid, stations, ox),
        np.interp(grid, stations, oy),
        np.interp(grid, stations, heading),
        np.interp(grid, stations, curvature / factor),
    )


def _shift(previous: _Anchor | None, anchor: _Anchor) -> float | None:
    """What to add to the previous window's stations to get this window's."""
    if previous is None:
        return None
    if previous.anchor_id == anchor.anchor_id:
        return 0.0
    if previous.leg_index != anchor.leg_index or previous.offset_m != anchor.offset_m:
        return None
    return (previous.base_s_m - anchor.base_s_m) - anchor.offset_m * (
        previous.heading_rad - anchor.heading_rad
    )


def _assemble(
    corridor: Corridor,
    chains: list[Chain],
    anchor: _Anchor,
    shift: float | None,
    lo: float,
    hi: float,
    ego_s_d: tuple[float, float],
    frame: ReferenceLineFrame,
) -> RoadWindow:
    """The window's road and mission from the chains it keeps, on its frame."""
    ego_s, ego_d = ego_s_d
    first, last = corridor.section_index(lo), corridor.section_index(hi)
    index = {chain.chain_id: i for i, chain in enumerate(chains)}
    ends = _stations(
        anchor,
        corridor,
        [corridor.sections[c.first_section].start_s_m for c in chains]
        + [corridor.sections[c.last_section].end_s_m for c in chains]
        + [lo, hi, ego_s],
    )
    count = len(chains)
    lanes = []
    for i, chain in enumerate(chains):
        start_base = corridor.sections[chain.first_section].start_s_m
        end_base = corridor.sections[chain.last_section].end_s_m
        open_start = start_base <= lo + EDGE_TOLERANCE_M
        map_ends = corridor.closed_end and chain.last_section == len(corridor.sections) - 1
        open_end = end_base > hi + EDGE_TOLERANCE_M or (
            end_base >= hi - EDGE_TOLERANCE_M and not map_ends
        )
        lanes.append(
            Lane(
                width_m=_mean_width_m(corridor, chain, first, last, lo, hi),
                speed_limit_mps=_speed_limit_mps(corridor, chain, ego_s),
                start_s_m=-INF_M if open_start else float(ends[i]),
                end_s_m=INF_M if open_end else float(ends[count + i]),
            )
        )
    exits, intersection, mission_exit = _events(corridor, anchor, index, hi)
    road = Road(tuple(lanes), tuple(exits), intersection)
    mission = _mission(mission_exit, intersection)
    mission.validate(road)
    return RoadWindow(
        frame=frame,
        road=road,
        mission=mission,
        lane_lanelet_ids=tuple(
            tuple(
                c.lanelet_ids[k - c.first_section]
                for k in range(max(first, c.first_section), min(last, c.last_section) + 1)
            )
            for c in chains
        ),
        blocked_lanelet_ids=tuple(
            i for k in range(first, last + 1) for i in corridor.sections[k].blocked_ids
        ),
        s_offset_m=anchor.base_s_m,
        anchor_id=anchor.anchor_id,
        station_shift_m=shift,
        leg_index=anchor.leg_index,
        start_s_m=float(ends[2 * count]),
        end_s_m=float(ends[2 * count + 1]),
        ego_s_m=float(ends[2 * count + 2]),
        ego_d_m=ego_d - anchor.offset_m,
        ego_off_road_m=road.outside_m(ego_d - anchor.offset_m),
    )


def _events(
    corridor: Corridor, anchor: _Anchor, index: dict[int, int], hi: float
) -> tuple[list[ExitRamp], Intersection | None, ExitRamp | None]:
    """Exits in the window, the route's left turn, and the exit the route takes."""
    exits: list[ExitRamp] = []
    intersection = None
    taken = None
    departure = corridor.departure
    for branch in corridor.branches:
        if branch.window_start_s_m > hi or branch.from_chain_id not in index:
            continue
        is_departure = departure is not None and branch == departure
        if branch.kind == LEFT_TURN and is_departure:
            stop = float(_stations(anchor, corridor, [branch.fork_s_m])[0])
            intersection = Intersection(stop, index[branch.chain_id], f"turn_{branch.to_id}")
        elif branch.kind in (EXIT, RIGHT_TURN) or (is_departure and branch.kind != LEFT_TURN):
            ramp = _ramp(corridor, anchor, branch, index)
            if ramp is not None:
                exits.append(ramp)
                taken = ramp if is_departure else taken
    return exits, intersection, taken


def _ramp(
    corridor: Corridor, anchor: _Anchor, branch: Branch, index: dict[int, int]
) -> ExitRamp | None:
    start, end = _stations(anchor, corridor, [branch.window_start_s_m, branch.window_end_s_m])
    if not end > start:
        return None
    return ExitRamp(
        index[branch.from_chain_id], float(start), float(end), f"{branch.kind}_{branch.to_id}"
    )


def _mission(taken: ExitRamp | None, intersection: Intersection | None) -> Mission:
    if intersection is not None:
        return Mission.turn_left(intersection)
    if taken is not None:
        return Mission.take_exit(taken)
    return Mission.drive_on()
