"""SUMO road networks of the evaluation scenarios, generated from plain XML by netconvert.

Every network is built straight along +x so that the planner's straight road frame
applies exactly: station ``s = x - x0`` with ``x0 = 0`` (the ego starts at x = 0), and
lateral offset ``d = y`` with the centre of lane 0 (the rightmost lane) on ``y = 0``.
Each edge of the main road gets an explicit shape whose left border lies at
``y = (lanes - 0.5) * width`` (netconvert spreads lanes to the right of an edge's shape),
so lanes stay aligned from the right across lane drops and splits.

Networks are written as plain XML (nodes, edges, connections), converted with the
``netconvert`` binary of the ``eclipse-sumo`` wheel, and cached in
``$CORMCTS_SUMO_CACHE`` (default ``~/.cache/cormcts_ros/worlds/sumo``) under a name that hashes
the XML and the SUMO version, so a changed generator never reuses a stale network.

The road model the planner is told about (:class:`~cormcts_ros.planner.Road`) is read
back from the generated network file with sumolib: lane ends, the diverge point of the
exit and the stop line are where netconvert put them (junction shapes pull lane ends a
few metres before the node), not where we asked for them. The exit ramp splits off at
one point (the end of lane 0 of the approach edge); the planner's exit window is the
``EXIT_WINDOW_M`` before it, as in the scenario files. The harness gives the ego to
SUMO's own driver once the planner's mission is done (in lane 0 inside the window), and
SUMO follows lane 0 onto the ramp: the core's "the exit is taken when the ego is in the
exit lane inside the diverge window" holds in SUMO too.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.road import ExitRamp, Intersection, Lane, Road, StraightRoadFrame
from cormcts_ros.planner.scene import Mission

SUMO_SCENARIO_NAMES: tuple[str, ...] = (
    "lane_end",
    "exit",
    "intersection_left_turn",
    "lane_end_3to2",
    "open_road",
    "open_road_3lane",
)

LANE_WIDTH_M = 3.5  # [m] as in the shipped scenario files
SPEED_LIMIT_MPS = 50.0 / 3.6  # [m/s] the paper's 50 km/h
UPSTREAM_M = 250.0  # [m] road behind the ego's start, where background traffic enters
DOWNSTREAM_M = 400.0  # [m] road after the scenario feature, so nobody arrives early
OPEN_ROAD_LENGTH_M = 900.0  # [m] open road ahead of the ego's start
EXIT_WINDOW_M = 60.0  # [m] diverge window, ending at the split (scenario files: exit length_m 60)
RAMP_LENGTH_M = 200.0  # [m] exit ramp length
RAMP_DROP_M = 40.0  # [m] how far the ramp has moved to the right at its end
TURN_EDGE_LENGTH_M = 200.0  # [m] edges leaving the intersection
# [m] node centre past the requested stop line (junction half size)
INTERSECTION_NODE_OFFSET_M = 8.0
TURN_WINDOW_M = 5.0  # [m] mission.turn_left window before the stop line (scenario default)
NETCONVERT_TIMEOUT_S = 60.0  # [s]
CACHE_ENV = "CORMCTS_SUMO_CACHE"


@dataclass(frozen=True)
class NetworkParams:
    """What a network is generated from: the scenario kind and where its feature is.

    ``feature_s_m`` is the requested station of the lane end (lane_end, lane_end_3to2),
    of the diverge start (exit) or of the stop line (intersection_left_turn); unused on
    the open roads.
    """

    scenario: str
    feature_s_m: float = 160.0  # [m]
    lane_width_m: float = LANE_WIDTH_M  # [m]
    speed_limit_mps: float = SPEED_LIMIT_MPS  # [m/s]

    def __post_init__(self) -> None:
        if self.scenario not in SUMO_SCENARIO_NAMES:
            raise ConfigError(
                f"scenario: unknown SUMO scenario {self.scenario!r} "
                f"(known: {', '.join(SUMO_SCENARIO_NAMES)})"
            )
        if not (math.isfinite(self.feature_s_m) and 30.0 <= self.feature_s_m <= 2000.0):
            raise ConfigError(f"feature_s_m: must be in [30, 2000] m, got {self.feature_s_m!r}")
        if not (math.isfinite(self.lane_width_m) and 2.5 <= self.lane_width_m <= 5.0):
            raise ConfigError(f"lane_width_m: must be in [2.5, 5] m, got {self.lane_width_m!r}")
        if not (math.isfinite(self.speed_limit_mps) and 1.0 <= self.speed_limit_mps <= 40.0):
            raise ConfigError(
                f"speed_limit_mps: must be in [1, 40] m/s, got {self.speed_limit_mps!r}"
            )


@dataclass(frozen=True)
class PlainNetwork:
    """The plain-XML description of a network plus the roles of its edges."""

    nodes_xml: str
    edges_xml: str
    connections_xml: str
    approach_edge: str  # main-road edge on which the tactical decision is made
    main_edges: tuple[
        str, ...
    ]  # edges along the reference line (perception keeps vehicles on these)
    mission_edges: tuple[str, ...] = ()  # reaching one completes the mission (ramp, left turn)
    miss_edges: tuple[str, ...] = ()  # reaching one fails the mission (main road past the exit...)
    lane_routes: tuple[
        tuple[str, ...], ...
    ] = ()  # route that follows approach lane i at the decision point
    mission_route: tuple[
        str, ...
    ] = ()  # route of SUMO's own driver (and of background traffic "to the goal")
    other_routes: tuple[tuple[str, ...], ...] = ()  # further routes for background traffic


@dataclass(frozen=True)
class SumoNetwork:
    """A generated network with everything the harness and the perception need to know."""

    params: NetworkParams
    net_file: Path
    plain: PlainNetwork
    road: Road
    mission: Mission
    frame: StraightRoadFrame
    goal_s_m: float  # [m] drive-on scenarios succeed when the ego passes this station
    lane_end_s_m: tuple[float, ...] = field(
        default=()
    )  # [m] per road lane (inf when it continues)

    @property
    def name(self) -> str:
        return self.params.scenario

    @property
    def has_decision_point(self) -> bool:
        """True when the episode ends at a split (exit or intersection)."""
        return bool(self.plain.mission_edges)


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
        _wrap("nodes", nodes),
        _wrap("edges", edges),
        _wrap("connections", []),
        approach_edge="road",
        main_edges=("road",),
        mission_route=("road",),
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
    route = ("approach", "after")
    return PlainNetwork(
        _wrap("nodes", nodes),
        _wrap("edges", edges),
        _wrap("connections", conns),
        approach_edge="approach",
        main_edges=route,
        mission_route=route,
    )


def plain_exit(p: NetworkParams) -> PlainNetwork:
    """Two lanes; an exit ramp leaves lane 0 to the right at the split node.

    The split is at the end of the diverge window (``feature_s_m + EXIT_WINDOW_M``):
    lane 0 connects to the ramp and to the main road, lane 1 to the main road only.
    """
    w = p.lane_width_m
    x0, xs = -UPSTREAM_M, p.feature_s_m + EXIT_WINDOW_M
    x1 = xs + DOWNSTREAM_M
    ramp_end = (xs + RAMP_LENGTH_M, -RAMP_DROP_M)
    nodes = [
        _node("start", x0, 0.0),
        _node("split", xs, 0.0),
        _node("end", x1, 0.0),
        _node("ramp_end", ramp_end[0], ramp_end[1]),
    ]
    ramp_y = _left_border_y(1, w)
    edges = [
        _straight_edge("approach", "start", "split", 2, x0, xs, p),
        _straight_edge("main", "split", "end", 2, xs, x1, p),
        _edge(
            "ramp",
            "split",
            "ramp_end",
            1,
            p,
            [(xs, ramp_y), (xs + 20.0, ramp_y - 8.0), (ramp_end[0], ramp_end[1] + ramp_y)],
        ),
    ]
    conns = [
        _conn("approach", "ramp", 0, 0),
        _conn("approach", "main", 0, 0),
        _conn("approach", "main", 1, 1),
    ]
    return PlainNetwork(
        _wrap("nodes", nodes),
        _wrap("edges", edges),
        _wrap("connections", conns),
        approach_edge="approach",
        main_edges=("approach", "main"),
        mission_edges=("ramp",),
        miss_edges=("main",),
        lane_routes=(("approach", "ramp"), ("approach", "main")),
        mission_route=("approach", "ramp"),
        other_routes=(("approach", "main"),),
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
        approach_edge="approach",
        main_edges=("approach", "straight"),
        mission_edges=("left",),
        miss_edges=("straight", "right"),
        lane_routes=(("approach", "straight"), ("approach", "left")),
        mission_route=("approach", "left"),
        other_routes=(("approach", "straight"), ("approach", "right")),
    )


PLAIN_BUILDERS: dict[str, Callable[[NetworkParams], PlainNetwork]] = {
    "lane_end": lambda p: plain_lane_drop(p, 2),
    "lane_end_3to2": lambda p: plain_lane_drop(p, 3),
    "exit": plain_exit,
    "intersection_left_turn": plain_intersection,
    "open_road": lambda p: plain_open_road(p, 2),
    "open_road_3lane": lambda p: plain_open_road(p, 3),
}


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
    plain = PLAIN_BUILDERS[params.scenario](params)
    directory = directory or cache_dir()
    out = directory / f"{params.scenario}_{_cache_key(plain)}.net.xml"
    if not out.is_file():
        _run_netconvert(plain, out)
    return out, plain


# --- reading the road back --------------------------------------------------------------


def _lane_end_x(net, edge_id: str, lane: int) -> float:
    return float(net.getEdge(edge_id).getLane(lane).getShape()[-1][0])


def _check_alignment(net, plain: PlainNetwork, width_m: float) -> None:
    """Every main-road lane must be straight at y = index * width (the planner's frame)."""
    for edge_id in plain.main_edges:
        for lane in net.getEdge(edge_id).getLanes():
            expected = lane.getIndex() * width_m
            for _, y in lane.getShape():
                if abs(y - expected) > 0.05:
                    raise RuntimeError(
                        f"network: lane {lane.getID()} is at y={y:.2f}, expected {expected:.2f}"
                    )


def road_from_network(
    net_file: Path, params: NetworkParams, plain: PlainNetwork
) -> tuple[Road, Mission, float]:
    """The planner's road, mission and goal station, read from the generated network."""
    import sumolib  # deferred: the SUMO extra is optional

    net = sumolib.net.readNet(str(net_file))
    _check_alignment(net, plain, params.lane_width_m)
    approach = net.getEdge(plain.approach_edge)
    n_lanes = approach.getLaneNumber()
    limit = params.speed_limit_mps
    ends = [math.inf] * n_lanes
    exits: tuple[ExitRamp, ...] = ()
    intersection = None
    mission = Mission.drive_on()
    scenario = params.scenario
    if scenario in ("lane_end", "lane_end_3to2"):
        ends[n_lanes - 1] = _lane_end_x(net, plain.approach_edge, n_lanes - 1)
        goal = ends[n_lanes - 1] + GOAL_PAST_LANE_END_M
    elif scenario == "exit":
        split_s = _lane_end_x(net, plain.approach_edge, 0)
        ramp = ExitRamp(0, split_s - EXIT_WINDOW_M, split_s, "exit")
        exits = (ramp,)
        goal = split_s
    elif scenario == "intersection_left_turn":
        stop = _lane_end_x(net, plain.approach_edge, 1)
        ends[1] = stop
        intersection = Intersection(stop, 1, "intersection")
        goal = stop
    else:
        goal = OPEN_ROAD_GOAL_M
    lanes = tuple(Lane(params.lane_width_m, limit, end_s_m=end) for end in ends)
    road = Road(lanes, exits, intersection)
    if exits:
        mission = Mission.take_exit(exits[0])
    elif intersection is not None:
        mission = Mission.turn_left(intersection, TURN_WINDOW_M)
    return road, mission, goal


# [m] a lane-drop episode is won this far past the lane end, in a lane that goes on
GOAL_PAST_LANE_END_M = 50.0
# [m] an open-road episode is won at this station (scenario file: goal_s_m 500)
OPEN_ROAD_GOAL_M = 500.0


def build_network(params: NetworkParams, directory: Path | None = None) -> SumoNetwork:
    """Generate (cached) and describe the network of ``params``."""
    net_file, plain = network_file(params, directory)
    road, mission, goal = road_from_network(net_file, params, plain)
    ends = tuple(lane.end_s_m for lane in road.lanes)
    return SumoNetwork(
        params, net_file, plain, road, mission, StraightRoadFrame(0.0, 0.0, 0.0, "map"), goal, ends
    )
