"""SUMO road networks: the generated scenario networks, curved variants, and users' own.

Generated networks are built straight along +x so that the planner's straight road frame
applies exactly: station ``s = x`` (the ego starts at x = 0) and lateral offset ``d = y``
with the centre of lane 0 (the rightmost lane) on ``y = 0``. Each edge of the main road
gets an explicit shape whose left border lies at ``y = (lanes - 0.5) * width``
(netconvert spreads lanes to the right of an edge's shape), so lanes stay aligned from
the right across lane drops and splits. A curved variant (``<name>_curved``) is the same
plain XML bent along a reference line (:data:`CURVES`: 300 m arcs and S-curves): every
node and every shape point (densified every ``CURVE_SHAPE_STEP_M``) at (x, y) moves to
the world point at station x, offset y, of that line.

Networks are written as plain XML (nodes, edges, connections), converted with the
``netconvert`` binary of the ``eclipse-sumo`` wheel, and cached in
``$CORMCTS_SUMO_CACHE`` (default ``~/.cache/cormcts_ros/worlds/sumo``) under a name that hashes
the XML and the SUMO version, so a changed generator never reuses a stale network.

The road the planner is told about is read back from the network file with sumolib by
the same code for every network, generated or not (:func:`.route_road.route_road`): lane
ends, the diverge point of the exit and the stop line are where netconvert put them
(junction shapes pull lane ends a few metres before the node), not where we asked for
them. The exit ramp splits off at one point (the end of lane 0 of the approach edge);
the planner's exit window is the ``EXIT_WINDOW_M`` before it, as in the scenario files.
The harness gives the ego to SUMO's own driver once the planner's mission is done (in
lane 0 inside the window), and SUMO follows lane 0 onto the ramp: the core's "the exit is
taken when the ego is in the exit lane inside the diverge window" holds in SUMO too.

A user's network (:class:`RouteNetworkParams`: a ``.net.xml`` and a route) is read the
same way, with the route's start at station 0 (:func:`build_route_network`).
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.reference_line import ReferenceLine, ReferenceLineFrame
from cormcts_ros.planner.road import Road
from cormcts_ros.planner.road_geometry import Placement, arc_line, s_curve_line
from cormcts_ros.planner.scene import Mission
from cormcts_ros.worlds.sumo.route_road import (
    EXIT_WINDOW_M,  # re-exported: the scenarios' and tests' diverge window
    EdgeRoles,
    RouteRoad,
    read_net,
    route_road,
)

SUMO_SCENARIO_NAMES: tuple[str, ...] = (
    "lane_end",
    "exit",
    "intersection_left_turn",
    "lane_end_3to2",
    "open_road",
    "open_road_3lane",
)
CURVED_SUFFIX = "_curved"
SUMO_CURVED_SCENARIO_NAMES: tuple[str, ...] = tuple(
    f"{n}{CURVED_SUFFIX}" for n in SUMO_SCENARIO_NAMES
)

LANE_WIDTH_M = 3.5  # [m] as in the shipped scenario files
SPEED_LIMIT_MPS = 50.0 / 3.6  # [m/s] the paper's 50 km/h
UPSTREAM_M = 250.0  # [m] road behind the ego's start, where background traffic enters
DOWNSTREAM_M = 400.0  # [m] road after the scenario feature, so nobody arrives early
OPEN_ROAD_LENGTH_M = 900.0  # [m] open road ahead of the ego's start
RAMP_LENGTH_M = 200.0  # [m] exit ramp length
RAMP_DROP_M = 40.0  # [m] how far the ramp has moved to the right at its end
TURN_EDGE_LENGTH_M = 200.0  # [m] edges leaving the intersection
# [m] node centre past the requested stop line (junction half size)
INTERSECTION_NODE_OFFSET_M = 8.0
CURVE_SHAPE_STEP_M = 4.0  # [m] shape points of bent edges (sagitta 7 mm on a 300 m arc)
CURVE_LINE_START_S_M = -UPSTREAM_M - 50.0  # [m] the bending line covers every generated node
CURVE_LINE_LENGTH_M = 1400.0  # [m]
ALIGNMENT_TOLERANCE_M = 0.05  # [m] generated lanes must lie this close to their band centres
NETCONVERT_TIMEOUT_S = 60.0  # [s]
CACHE_ENV = "CORMCTS_SUMO_CACHE"


# Layouts of the generated families (worlds/road_layout.py): NetworkParams.layout
LAYOUTS: tuple[str, ...] = ("open_road", "lane_drop", "exit_right", "exit_left")
MAX_LAYOUT_LANES = 6  # [-]


@dataclass(frozen=True)
class NetworkParams:
    """What a network is generated from: the scenario kind and where its feature is.

    ``feature_s_m`` is the requested station of the lane end (lane_end, lane_end_3to2),
    of the diverge start (exit) or of the stop line (intersection_left_turn); unused on
    the open roads. A generated family's network (``layout`` set: one of
    :data:`LAYOUTS`, with ``lanes``) is named by its family (``scenario``) and built from
    the instance's road: ``lanes`` lanes, the leftmost ending at ``feature_s_m``
    (``lane_drop``) or an exit ramp off the rightmost / leftmost lane whose diverge window
    starts there (``exit_right`` / ``exit_left``).
    """

    scenario: str
    feature_s_m: float = 160.0  # [m]
    lane_width_m: float = LANE_WIDTH_M  # [m]
    speed_limit_mps: float = SPEED_LIMIT_MPS  # [m/s]
    layout: str = ""  # "": the scenario's own network (PLAIN_BUILDERS)
    lanes: int = 0  # with a layout: the number of lanes

    def __post_init__(self) -> None:
        if self.layout:
            if self.layout not in LAYOUTS:
                raise ConfigError(
                    f"layout: unknown layout {self.layout!r} (known: {', '.join(LAYOUTS)})"
                )
            low = 2 if self.layout == "lane_drop" else 1
            if not (isinstance(self.lanes, int) and low <= self.lanes <= MAX_LAYOUT_LANES):
                raise ConfigError(
                    f"lanes: must be an integer in [{low}, {MAX_LAYOUT_LANES}] for layout "
                    f"{self.layout}, got {self.lanes!r}"
                )
            if not self.scenario or "/" in self.scenario:
                raise ConfigError(f"scenario: a family name is required, got {self.scenario!r}")
        elif self.scenario not in SUMO_SCENARIO_NAMES + SUMO_CURVED_SCENARIO_NAMES:
            raise ConfigError(
                f"scenario: unknown SUMO scenario {self.scenario!r} "
                f"(known: {', '.join(SUMO_SCENARIO_NAMES)}, each also as <name>{CURVED_SUFFIX})"
            )
        if not (math.isfinite(self.feature_s_m) and 30.0 <= self.feature_s_m <= 2000.0):
            raise ConfigError(f"feature_s_m: must be in [30, 2000] m, got {self.feature_s_m!r}")
        if not (math.isfinite(self.lane_width_m) and 2.5 <= self.lane_width_m <= 5.0):
            raise ConfigError(f"lane_width_m: must be in [2.5, 5] m, got {self.lane_width_m!r}")
        if not (math.isfinite(self.speed_limit_mps) and 1.0 <= self.speed_limit_mps <= 40.0):
            raise ConfigError(
                f"speed_limit_mps: must be in [1, 40] m/s, got {self.speed_limit_mps!r}"
            )

    @property
    def kind(self) -> str:
        """The straight scenario this network is (or is the curved variant of)."""
        return base_scenario(self.scenario)

    @property
    def curved(self) -> bool:
        return not self.layout and self.scenario.endswith(CURVED_SUFFIX)


def base_scenario(name: str) -> str:
    """``exit_curved`` -> ``exit``; a straight name is its own base."""
    return name[: -len(CURVED_SUFFIX)] if name.endswith(CURVED_SUFFIX) else name


@dataclass(frozen=True)
class PlainNetwork:
    """The plain-XML description of a generated network and the ego's route through it."""

    nodes_xml: str
    edges_xml: str
    connections_xml: str
    route: tuple[str, ...]  # the mission route (the roles of the edges follow from it)


@dataclass(frozen=True)
class SumoNetwork:
    """A network with everything the harness and the perception need to know."""

    name: str
    net_file: Path
    route_road: RouteRoad
    goal_s_m: float  # [m] drive-on routes succeed when the ego passes this station
    params: NetworkParams | None = None  # generated networks: what they were generated from
    plain: PlainNetwork | None = None

    @property
    def road(self) -> Road:
        """The road of the first window (the whole road when widths and limits are uniform)."""
        return self.route_road.road

    def road_at(self, s_m: float) -> Road:
        """The road of the window that contains station ``s_m``."""
        return self.route_road.road_at(s_m)

    @property
    def mission(self) -> Mission:
        return self.route_road.mission

    @property
    def frame(self) -> Any:
        """The road frame (StraightRoadFrame on straight roads, else ReferenceLineFrame)."""
        return self.route_road.frame

    @property
    def roles(self) -> EdgeRoles:
        return self.route_road.roles

    @property
    def lane_end_s_m(self) -> tuple[float, ...]:
        """[m] per road lane (inf when it continues)."""
        return tuple(lane.end_s_m for lane in self.road.lanes)

    @property
    def feature_s_m(self) -> float:
        """[m] requested feature station (generated), else the split / stop line / goal."""
        return self.params.feature_s_m if self.params is not None else self.route_road.goal_s_m

    @property
    def has_decision_point(self) -> bool:
        """True when the episode ends at a split (exit or intersection)."""
        return self.route_road.has_decision_point


# --- plain XML --------------------------------------------------------------------------


def _left_border_y(lanes: int, width_m: float) -> float:
    """y of an edge shape whose rightmost lane centre lies on y = 0."""
    return (lanes - 0.5) * width_m


def _node(node_id: str, x_m: float, y_m: float, kind: str = "priority") -> str:
    return f'  <node id="{node_id}" x="{x_m:.2f}" y="{y_m:.2f}" type="{kind}"/>'


def _edge(
    edge_id: str,
    src: str,
    dst: str,
    lanes: int,
    p: NetworkParams,
    points: list[tuple[float, float]] | None = None,
) -> str:
    shape = ""
    if points:
        shape = ' shape="' + " ".join(f"{x:.2f},{y:.2f}" for x, y in points) + '"'
    return (
        f'  <edge id="{edge_id}" from="{src}" to="{dst}" numLanes="{lanes}" '
        f'speed="{p.speed_limit_mps:.4f}" width="{p.lane_width_m:.2f}"{shape}/>'
    )


def _straight_edge(
    edge_id: str, src: str, dst: str, lanes: int, x0_m: float, x1_m: float, p: NetworkParams
) -> str:
    y = _left_border_y(lanes, p.lane_width_m)
    return _edge(edge_id, src, dst, lanes, p, [(x0_m, y), (x1_m, y)])


def _conn(src: str, dst: str, from_lane: int, to_lane: int) -> str:
    return f'  <connection from="{src}" to="{dst}" fromLane="{from_lane}" toLane="{to_lane}"/>'


def _wrap(tag: str, lines: list[str]) -> str:
    return f"<{tag}>\n" + "\n".join(lines) + f"\n</{tag}>\n"


def plain_open_road(p: NetworkParams, lanes: int) -> PlainNetwork:
    """A straight road of ``lanes`` lanes, nothing ends within reach."""
    x0, x1 = -UPSTREAM_M, OPEN_ROAD_LENGTH_M
    nodes = [_node("start", x0, 0.0), _node("end", x1, 0.0)]
    edges = [_straight_edge("road", "start", "end", lanes, x0, x1, p)]
    return PlainNetwork(
        _wrap("nodes", nodes), _wrap("edges", edges), _wrap("connections", []), ("road",)
    )


def plain_lane_drop(p: NetworkParams, lanes: int) -> PlainNetwork:
    """``lanes`` lanes narrowing to ``lanes - 1``: the leftmost lane ends at the node.

    The explicit connection file is what makes it a lane drop: lanes 0..n-2 continue
    straight, the leftmost lane has no successor (netconvert would otherwise guess).
    """
    x0, xd, x1 = -UPSTREAM_M, p.feature_s_m, p.feature_s_m + DOWNSTREAM_M
    nodes = [_node("start", x0, 0.0), _node("drop", xd, 0.0), _node("end", x1, 0.0)]
    edges = [
        _straight_edge("approach", "start", "drop", lanes, x0, xd, p),
        _straight_edge("after", "drop", "end", lanes - 1, xd, x1, p),
    ]
    conns = [_conn("approach", "after", i, i) for i in range(lanes - 1)]
    return PlainNetwork(
        _wrap("nodes", nodes),
        _wrap("edges", edges),
        _wrap("connections", conns),
        ("approach", "after"),
    )


def plain_exit(p: NetworkParams, lanes: int = 2, side: str = "right") -> PlainNetwork:
    """``lanes`` lanes; an exit ramp leaves the rightmost lane to the right (``side``
    right) or the leftmost lane to the left (``left``) at the split node.

    The split is at the end of the diverge window (``feature_s_m + EXIT_WINDOW_M``):
    the exit lane connects to the ramp and to the main road, the others to the main road.
    """
    w = p.lane_width_m
    x0, xs = -UPSTREAM_M, p.feature_s_m + EXIT_WINDOW_M
    x1 = xs + DOWNSTREAM_M
    sign = -1.0 if side == "right" else 1.0  # the ramp moves away from the road
    exit_lane = 0 if side == "right" else lanes - 1
    lane_y = exit_lane * w  # centre of the exit lane
    ramp_end = (xs + RAMP_LENGTH_M, lane_y + sign * RAMP_DROP_M)
    nodes = [
        _node("start", x0, 0.0),
        _node("split", xs, 0.0),
        _node("end", x1, 0.0),
        _node("ramp_end", ramp_end[0], ramp_end[1]),
    ]
    ramp_y = lane_y + _left_border_y(1, w)  # left border of a one-lane ramp on that lane
    edges = [
        _straight_edge("approach", "start", "split", lanes, x0, xs, p),
        _straight_edge("main", "split", "end", lanes, xs, x1, p),
        _edge(
            "ramp",
            "split",
            "ramp_end",
            1,
            p,
            [
                (xs, ramp_y),
                (xs + 20.0, ramp_y + sign * 8.0),
                (ramp_end[0], ramp_end[1] + _left_border_y(1, w)),
            ],
        ),
    ]
    conns = [_conn("approach", "ramp", exit_lane, 0)] + [
        _conn("approach", "main", i, i) for i in range(lanes)
    ]
    return PlainNetwork(
        _wrap("nodes", nodes),
        _wrap("edges", edges),
        _wrap("connections", conns),
        ("approach", "ramp"),
    )


def plain_intersection(p: NetworkParams) -> PlainNetwork:
    """Two lanes to an intersection: lane 1 is the left-turn lane, lane 0 goes straight or
    right."""
    w = p.lane_width_m
    x0, xi = -UPSTREAM_M, p.feature_s_m + INTERSECTION_NODE_OFFSET_M
    nodes = [
        _node("start", x0, 0.0),
        _node("inter", xi, w),
        _node("east", xi + TURN_EDGE_LENGTH_M, w),
        _node("north", xi, w + TURN_EDGE_LENGTH_M),
        _node("south", xi, w - TURN_EDGE_LENGTH_M),
    ]
    edges = [
        _straight_edge("approach", "start", "inter", 2, x0, xi, p),
        _straight_edge("straight", "inter", "east", 1, xi, xi + TURN_EDGE_LENGTH_M, p),
        _edge("left", "inter", "north", 1, p),
        _edge("right", "inter", "south", 1, p),
    ]
    conns = [
        _conn("approach", "straight", 0, 0),
        _conn("approach", "right", 0, 0),
        _conn("approach", "left", 1, 0),
    ]
    return PlainNetwork(
        _wrap("nodes", nodes),
        _wrap("edges", edges),
        _wrap("connections", conns),
        ("approach", "left"),
    )


LAYOUT_BUILDERS: dict[str, Callable[[NetworkParams], PlainNetwork]] = {
    "open_road": lambda p: plain_open_road(p, p.lanes),
    "lane_drop": lambda p: plain_lane_drop(p, p.lanes),
    "exit_right": lambda p: plain_exit(p, p.lanes, "right"),
    "exit_left": lambda p: plain_exit(p, p.lanes, "left"),
}
PLAIN_BUILDERS: dict[str, Callable[[NetworkParams], PlainNetwork]] = {
    "lane_end": lambda p: plain_lane_drop(p, 2),
    "lane_end_3to2": lambda p: plain_lane_drop(p, 3),
    "exit": plain_exit,
    "intersection_left_turn": plain_intersection,
    "open_road": lambda p: plain_open_road(p, 2),
    "open_road_3lane": lambda p: plain_open_road(p, 3),
}


# --- curved variants ----------------------------------------------------------------------


def _placement() -> Placement:
    return Placement(start_s_m=CURVE_LINE_START_S_M, length_m=CURVE_LINE_LENGTH_M)


# The line each curved variant is bent along (as config/scenarios/<name>_curved.yaml):
# 300 m arcs (lane drops left, the exit right) and S-curves (intersection, open roads).
CURVES: dict[str, Callable[[], ReferenceLine]] = {
    "lane_end": lambda: arc_line(300.0, _placement()),
    "lane_end_3to2": lambda: arc_line(300.0, _placement()),
    "exit": lambda: arc_line(-300.0, _placement()),
    "intersection_left_turn": lambda: s_curve_line(
        300.0, _placement(), curve_start_s_m=0.0, arc_length_m=120.0, transition_m=40.0
    ),
    "open_road": lambda: s_curve_line(
        -300.0, _placement(), curve_start_s_m=50.0, arc_length_m=150.0, transition_m=50.0
    ),
    "open_road_3lane": lambda: s_curve_line(
        -300.0, _placement(), curve_start_s_m=50.0, arc_length_m=150.0, transition_m=50.0
    ),
}


def _densified(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Straight-plan shape points at most CURVE_SHAPE_STEP_M apart."""
    dense = [points[0]]
    for (x0, y0), (x1, y1) in zip(points[:-1], points[1:]):
        steps = max(1, math.ceil(math.hypot(x1 - x0, y1 - y0) / CURVE_SHAPE_STEP_M))
        dense += [
            (x0 + (x1 - x0) * k / steps, y0 + (y1 - y0) * k / steps) for k in range(1, steps + 1)
        ]
    return dense


def _bent_points(frame: ReferenceLineFrame, points: list[tuple[float, float]]) -> str:
    """Straight-plan points (x = station, y = offset) in the world, as a SUMO shape."""
    xs = np.array([p[0] for p in points])
    ys = np.array([p[1] for p in points])
    wx, wy, _ = frame.to_world_array(xs, ys)
    return " ".join(f"{x:.2f},{y:.2f}" for x, y in zip(wx, wy))


def _parse_shape(text: str) -> list[tuple[float, float]]:
    return [(float(a), float(b)) for a, b in (p.split(",") for p in text.split())]


def bend_plain(plain: PlainNetwork, line: ReferenceLine) -> PlainNetwork:
    """The same network laid along ``line``: (x, y) -> the point at station x, offset y."""
    frame = ReferenceLineFrame(line)
    nodes = ET.fromstring(plain.nodes_xml)
    for node in nodes:
        x, y = _bent_points(frame, [(float(node.get("x")), float(node.get("y")))]).split(",")
        node.set("x", x)
        node.set("y", y)
    edges = ET.fromstring(plain.edges_xml)
    for edge in edges:
        if edge.get("shape"):
            edge.set("shape", _bent_points(frame, _densified(_parse_shape(edge.get("shape")))))
    return PlainNetwork(
        ET.tostring(nodes, encoding="unicode") + "\n",
        ET.tostring(edges, encoding="unicode") + "\n",
        plain.connections_xml,
        plain.route,
    )


def plain_network(params: NetworkParams) -> PlainNetwork:
    """The plain XML of a scenario network (bent along its curve for ``*_curved``)."""
    if params.layout:
        return LAYOUT_BUILDERS[params.layout](params)
    plain = PLAIN_BUILDERS[params.kind](params)
    return bend_plain(plain, CURVES[params.kind]()) if params.curved else plain


# --- netconvert and cache ---------------------------------------------------------------


def cache_dir() -> Path:
    """Where generated networks are kept: $CORMCTS_SUMO_CACHE or
    ~/.cache/cormcts_ros/worlds/sumo."""
    env = os.environ.get(CACHE_ENV)
    return Path(env) if env else Path.home() / ".cache" / "cormcts_ros" / "sumo"


def sumo_version() -> str:
    """Version of the installed SUMO wheel (part of the cache key)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("eclipse-sumo")
    except PackageNotFoundError:  # pragma: no cover - SUMO from elsewhere
        return "unknown"


def netconvert_binary() -> str:
    """Path of netconvert (from the eclipse-sumo wheel, found by sumolib)."""
    import sumolib  # deferred: the SUMO extra is optional

    return sumolib.checkBinary("netconvert")


def _run_netconvert(plain: PlainNetwork, out_file: Path) -> None:
    """Write the plain XML next to ``out_file`` and convert it; atomic replace of the result."""
    out_file.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out_file.parent, prefix=".gen_") as tmp:
        tmp_dir = Path(tmp)
        files = {"nod": plain.nodes_xml, "edg": plain.edges_xml, "con": plain.connections_xml}
        for ext, text in files.items():
            (tmp_dir / f"net.{ext}.xml").write_text(text, encoding="utf-8")
        tmp_out = tmp_dir / "net.net.xml"
        cmd = [
            netconvert_binary(),
            "--node-files",
            str(tmp_dir / "net.nod.xml"),
            "--edge-files",
            str(tmp_dir / "net.edg.xml"),
            "--connection-files",
            str(tmp_dir / "net.con.xml"),
            "--output-file",
            str(tmp_out),
            "--offset.disable-normalization",
            "true",
            "--no-turnarounds",
            "true",
            "--no-warnings",
            "true",
            "--xml-validation",
            "never",
        ]
        proc = subprocess.run(
            cmd, capture_output=True, text=True, timeout=NETCONVERT_TIMEOUT_S, check=False
        )
        if proc.returncode != 0 or not tmp_out.is_file():
            raise RuntimeError(
                f"netconvert failed ({proc.returncode}): {proc.stderr.strip()[-2000:]}"
            )
        os.replace(tmp_out, out_file)


def _cache_key(plain: PlainNetwork) -> str:
    text = "\n".join((sumo_version(), plain.nodes_xml, plain.edges_xml, plain.connections_xml))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def network_file(
    params: NetworkParams, directory: Path | None = None
) -> tuple[Path, PlainNetwork]:
    """Generate (or reuse from the cache) the network file of ``params``."""
    plain = plain_network(params)
    directory = directory or cache_dir()
    out = directory / f"{params.scenario}_{_cache_key(plain)}.net.xml"
    if not out.is_file():
        _run_netconvert(plain, out)
    return out, plain


# --- reading the road back --------------------------------------------------------------


# [m] a lane-drop episode is won this far past the lane end, in a lane that goes on
GOAL_PAST_LANE_END_M = 50.0
# [m] an open-road episode is won at this station (scenario file: goal_s_m 500)
OPEN_ROAD_GOAL_M = 500.0


def _generated_goal_s_m(kind: str, road_of_route: RouteRoad) -> float:
    """The scenario's goal: 50 m past the lane end; 500 m on open roads; else the split."""
    road = road_of_route.road
    if kind in ("lane_end", "lane_end_3to2", "lane_drop"):
        return road.lane_end_s_m(road.lane_count - 1) + GOAL_PAST_LANE_END_M
    if kind.startswith("open_road"):
        return OPEN_ROAD_GOAL_M
    return road_of_route.goal_s_m


def build_network(params: NetworkParams, directory: Path | None = None) -> SumoNetwork:
    """Generate (cached) and describe the network of ``params`` (the ego starts at s = 0)."""
    net_file, plain = network_file(params, directory)
    road_of_route = route_road(
        read_net(net_file),
        plain.route,
        start_s_m=-UPSTREAM_M,
        speed_hints_mps=(params.speed_limit_mps,),
    )
    if road_of_route.lane_offset_error_m > ALIGNMENT_TOLERANCE_M:
        raise RuntimeError(
            f"network {params.scenario}: a lane lies {road_of_route.lane_offset_error_m:.3f} m "
            "off its band centre"
        )
    goal = _generated_goal_s_m(params.layout or params.kind, road_of_route)
    return SumoNetwork(params.scenario, net_file, road_of_route, goal, params, plain)


# --- users' networks -----------------------------------------------------------------------


@dataclass(frozen=True)
class RouteNetworkParams:
    """A user's network and the ego's route through it (``--net`` / ``--route``)."""

    net_file: str  # a SUMO .net.xml
    route: tuple[str, ...]  # edge ids, in driving order
    goal_edge: str | None = None  # default: the route's last edge
    demand_vph_per_lane: float = 300.0  # [veh/h] per lane of each entry edge
    ego_lane: int = 0  # SUMO lane index on the route's first edge
    ego_depart_pos_m: float = 20.0  # [m] SUMO departPos (front bumper) on the first edge

    def __post_init__(self) -> None:
        if not Path(self.net_file).is_file():
            raise ConfigError(f"net: no such network file {self.net_file!r}")
        if not self.route:
            raise ConfigError("route: at least one edge is required")
        if not (
            math.isfinite(self.demand_vph_per_lane) and 0.0 <= self.demand_vph_per_lane <= 3000.0
        ):
            raise ConfigError(
                "demand_vph: must be in [0, 3000] veh/h per lane, "
                f"got {self.demand_vph_per_lane!r}"
            )
        if self.ego_lane < 0:
            raise ConfigError(f"ego_depart_lane: must be >= 0, got {self.ego_lane}")
        if not (math.isfinite(self.ego_depart_pos_m) and self.ego_depart_pos_m >= 0.0):
            raise ConfigError(f"ego_depart_pos: must be >= 0 m, got {self.ego_depart_pos_m!r}")

    @property
    def label(self) -> str:
        """Scenario name in result tables: the network file's stem."""
        return Path(self.net_file).name.removesuffix(".xml").removesuffix(".net")


@functools.lru_cache(maxsize=16)
def _cached_route_network(params: RouteNetworkParams, mtime_ns: int) -> SumoNetwork:
    net_file = Path(params.net_file).resolve()
    road_of_route = route_road(read_net(net_file), params.route, params.goal_edge)
    return SumoNetwork(params.label, net_file, road_of_route, road_of_route.goal_s_m)


def build_route_network(params: RouteNetworkParams) -> SumoNetwork:
    """Read a user's network and derive the road along the route (cached per file version)."""
    return _cached_route_network(params, Path(params.net_file).stat().st_mtime_ns)


def network_for(params: NetworkParams | RouteNetworkParams) -> SumoNetwork:
    """The network an episode runs on: generated, or the user's."""
    if isinstance(params, RouteNetworkParams):
        return build_route_network(params)
    return build_network(params)
