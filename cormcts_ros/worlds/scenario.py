"""Scenario files: a road, a mission, the ego's start, the other vehicles, and a family.

A scenario file (YAML, see ``config/scenarios/``) describes the nominal case of a paper
scenario; its ``family`` section lists ranges that :func:`sample_instance` draws from,
with a seeded generator, to build randomised episodes. An optional ``geometry`` section
lays the road's reference line (the centre of lane 0) in the world: straight (the
default), an arc, a clothoid or an S-curve; it gives the instance its ``frame``. The same
file feeds the closed-loop evaluation, the fake perception node and the tests, so the road
the planner is told about is the road the world drives on.

Pure Python (no rclpy); speeds in files are in km/h (``*_kph``) for readability and are
converted to m/s here.
"""

from __future__ import annotations

import copy
import functools
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.reference_line import ReferenceLineFrame
from cormcts_ros.planner.road import (
    INF_M,
    ExitRamp,
    Intersection,
    Lane,
    Road,
    RoadFrame,
    StraightRoadFrame,
)
from cormcts_ros.planner.road_geometry import (
    Placement,
    arc_line,
    clothoid_line,
    s_curve_line,
)
from cormcts_ros.planner.scene import Agent, EgoState, Mission, MissionKind
from cormcts_ros.worlds.road_layout import RoadLayout, check_known_keys, resolve_lane
from cormcts_ros.worlds.traffic_mix import (
    EGO_LENGTH_M,
    VEHICLE_ROLES,
    TrafficMix,
    capped_start_speed_mps,
    generate_traffic,
)

KPH_PER_MPS = 3.6  # [km/h per m/s]
SCENARIO_NAMES: tuple[str, ...] = ("lane_end", "exit", "intersection_left_turn", "open_road")
CURVED_SUFFIX = "_curved"  # <name>_curved.yaml: the same scenario on a curved road
CURVED_SCENARIO_NAMES: tuple[str, ...] = tuple(f"{n}{CURVED_SUFFIX}" for n in SCENARIO_NAMES)
# the generated families of multi-lane roads (``layout`` and ``traffic`` sections; also SUMO)
FAMILY_SCENARIO_NAMES: tuple[str, ...] = (
    "forced_merge_queue",
    "lane_drop_traffic",
    "exit_right",
    "exit_left",
    "stalled_vehicle",
    "open_highway",
)
GEOMETRY_KINDS: tuple[str, ...] = ("straight", "arc", "clothoid", "s_curve")
GEOMETRY_START_S_M = -100.0  # [m] a curved line starts this far behind s = 0 by default
GEOMETRY_LENGTH_M = 1200.0  # [m] default length: past every shipped scenario's goal
MIN_GEOMETRY_RADIUS_M = 30.0  # [m] tighter bends would fold lanes 10 m off the line
DEFAULT_SCENARIO = "lane_end"
EXTRA_TRAFFIC_MIN_SPACING_M = 25.0  # [m] minimum distance between inserted vehicles in a lane
EXTRA_TRAFFIC_EGO_CLEARANCE_M = 15.0  # [m] inserted vehicles keep at least this from the ego
GOAL_PAST_LANE_END_M = 100.0  # [m] a lane-end episode is won this far past the lane end
OPEN_ROAD_GOAL_M = 500.0  # [m] an open-road episode is won this far ahead of the start
NOMINAL_TRAFFIC_SEED = 0  # the nominal case of a file with ``traffic`` draws it from this seed


@dataclass(frozen=True)
class VehicleSpec:
    """A vehicle of a scenario (not the ego)."""

    vehicle_id: int
    s_m: float
    lane: int
    speed_mps: float
    length_m: float = 4.5
    width_m: float = 1.8
    role: str = "traffic"  # "lead" marks the interacting slow vehicle of the paper
    desired_speed_mps: float | None = None  # [m/s] None: its start speed (traffic_mix.py)


@dataclass(frozen=True)
class ScenarioInstance:
    """One concrete episode: everything a world or a fake perception needs to start."""

    name: str
    road: Road
    mission: Mission
    ego_s_m: float
    ego_lane: int
    ego_speed_mps: float
    vehicles: tuple[VehicleSpec, ...]
    goal_s_m: float  # [m] the episode succeeds when the ego passes this (mission done)
    duration_s: float  # [s] episode time limit
    seed: int | None = None  # None for the nominal case
    frame: RoadFrame = field(default_factory=StraightRoadFrame)  # world placement of the road
    layout: RoadLayout | None = None  # the generated road's layout (files with ``layout``)
    traffic: TrafficMix | None = None  # the traffic it was generated from (``traffic``)

    def ego_state(self) -> EgoState:
        return EgoState(self.ego_s_m, self.road.lane_center_d_m(self.ego_lane), self.ego_speed_mps)

    def agents(self) -> list[Agent]:
        """The vehicles at the start, as the planner's Agents: on their lane centres, so
        with heading and lateral speed 0 (the Agent defaults; files do not give them)."""
        return [
            Agent(
                v.vehicle_id,
                v.s_m,
                self.road.lane_center_d_m(v.lane),
                v.speed_mps,
                v.length_m,
                v.width_m,
            )
            for v in self.vehicles
        ]


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file: its nominal data and its family ranges."""

    name: str
    description: str
    data: Mapping[str, Any]  # the nominal case, as in the file
    family: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""
    frame: RoadFrame = field(default_factory=StraightRoadFrame)  # the nominal case's frame

    def nominal(self) -> ScenarioInstance:
        return build_instance(self.name, self.data, seed=None)


SOURCE_TREE_SCENARIO_DIR = (
    Path(__file__).resolve().parents[2] / "config" / "scenarios"
)  # a source checkout


def scenario_dirs() -> list[Path]:
    """Where scenario files are looked up: $CORMCTS_SCENARIO_DIR, the ament share, the source
    tree."""
    dirs: list[Path] = []
    env = os.environ.get("CORMCTS_SCENARIO_DIR")
    if env:
        dirs.append(Path(env))
    try:  # installed with colcon: share/cormcts_ros/config/scenarios
        from ament_index_python.packages import get_package_share_directory  # type: ignore

        dirs.append(Path(get_package_share_directory("cormcts_ros")) / "config" / "scenarios")
    except Exception:  # noqa: BLE001 - not installed with ament, or no AMENT_PREFIX_PATH
        pass
    dirs.append(SOURCE_TREE_SCENARIO_DIR)
    return dirs


def scenario_path(name_or_path: str) -> Path:
    """Resolve a shipped scenario name or a path to a scenario file."""
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") and candidate.is_file():
        return candidate
    for directory in scenario_dirs():
        path = directory / f"{name_or_path}.yaml"
        if path.is_file():
            return path
    raise ConfigError(
        f"scenario: {name_or_path!r} is neither a file nor a shipped scenario "
        f"(shipped: {', '.join(SCENARIO_NAMES + CURVED_SCENARIO_NAMES + FAMILY_SCENARIO_NAMES)})"
    )


def load_scenario(name_or_path: str) -> Scenario:
    """Load and validate a scenario file (by shipped name or path)."""
    path = scenario_path(name_or_path)
    with open(path, encoding="utf-8") as stream:
        data = yaml.safe_load(stream) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"scenario {path}: top level must be a mapping")
    family = data.pop("family", {}) or {}
    name = str(data.get("name", path.stem))
    scenario = Scenario(name, str(data.get("description", "")), data, family, str(path))
    return replace(scenario, frame=scenario.nominal().frame)  # nominal() validates the file


# --- building instances -----------------------------------------------------------------


def road_from_dict(data: Mapping[str, Any]) -> Road:
    """Build a :class:`Road` from the ``road`` mapping of a scenario file or ROS parameters."""
    lanes_data = data.get("lanes")
    if not isinstance(lanes_data, list) or not lanes_data:
        raise ConfigError("road.lanes: a non-empty list of lanes is required")
    lanes = tuple(_lane(item, i) for i, item in enumerate(lanes_data))
    exits = tuple(_exit(item, i) for i, item in enumerate(data.get("exits") or []))
    inter = data.get("intersection")
    intersection = None
    if inter:
        _known_keys(inter, {"stop_line_s_m", "left_turn_lane", "name"}, "road.intersection")
        intersection = Intersection(
            float(inter["stop_line_s_m"]),
            int(inter["left_turn_lane"]),
            str(inter.get("name", "intersection")),
        )
    return Road(lanes, exits, intersection)


_known_keys = check_known_keys


def _opt_float(data: Mapping[str, Any], key: str, default: float) -> float:
    value = data.get(key)
    return default if value is None else float(value)


def _lane(data: Mapping[str, Any], index: int) -> Lane:
    _known_keys(
        data, {"width_m", "speed_limit_kph", "start_s_m", "end_s_m"}, f"road.lanes[{index}]"
    )
    return Lane(
        width_m=float(data.get("width_m", 3.5)),
        speed_limit_mps=float(data.get("speed_limit_kph", 50.0)) / KPH_PER_MPS,
        start_s_m=_opt_float(data, "start_s_m", -INF_M),
        end_s_m=_opt_float(data, "end_s_m", INF_M),
    )


def _exit(data: Mapping[str, Any], index: int) -> ExitRamp:
    _known_keys(
        data, {"from_lane", "diverge_start_s_m", "length_m", "name"}, f"road.exits[{index}]"
    )
    start = float(data["diverge_start_s_m"])
    return ExitRamp(
        int(data.get("from_lane", 0)),
        start,
        start + float(data.get("length_m", 60.0)),
        str(data.get("name", f"exit{index}")),
    )


_GEOMETRY_PLACEMENT_KEYS = {
    "kind",
    "origin_x_m",
    "origin_y_m",
    "heading_rad",
    "start_s_m",
    "length_m",
}
_GEOMETRY_SHAPE_KEYS: dict[str, set[str]] = {
    "straight": set(),
    "arc": {"radius_m", "curve_start_s_m", "transition_m"},
    "clothoid": {"start_curvature_per_m", "end_curvature_per_m"},
    "s_curve": {"radius_m", "curve_start_s_m", "arc_length_m", "transition_m"},
}


def frame_from_geometry(data: Mapping[str, Any] | None) -> RoadFrame:
    """The road frame of a scenario's ``geometry`` section (straight at the origin if none).

    ``origin_x_m``, ``origin_y_m``, ``heading_rad``: pose of the reference line at s = 0;
    ``start_s_m``, ``length_m``: the stations it spans (a curved line continues straight
    past its ends). ``arc``: ``radius_m`` (left positive), ``curve_start_s_m``,
    ``transition_m``; ``clothoid``: ``start_curvature_per_m``, ``end_curvature_per_m``;
    ``s_curve``: ``radius_m`` of the first bend, ``curve_start_s_m``, ``arc_length_m``,
    ``transition_m``.
    """
    if data is None:
        return StraightRoadFrame()
    if not isinstance(data, Mapping):
        raise ConfigError("geometry: must be a mapping")
    kind = str(data.get("kind", "straight"))
    if kind not in _GEOMETRY_SHAPE_KEYS:
        raise ConfigError(
            f"geometry.kind: unknown kind {kind!r} (known: {', '.join(GEOMETRY_KINDS)})"
        )
    _known_keys(data, _GEOMETRY_PLACEMENT_KEYS | _GEOMETRY_SHAPE_KEYS[kind], "geometry")
    numbers = {key: _geometry_number(data, key) for key in data if key != "kind"}
    return _geometry_frame(kind, tuple(sorted(numbers.items())))


def _geometry_number(data: Mapping[str, Any], key: str) -> float:
    try:
        value = float(data[key])
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"geometry.{key}: must be a number, got {data[key]!r}") from exc
    if not math.isfinite(value):
        raise ConfigError(f"geometry.{key}: must be finite, got {value!r}")
    return value


@functools.lru_cache(maxsize=64)
def _geometry_frame(kind: str, items: tuple[tuple[str, float], ...]) -> RoadFrame:
    """Build (once per distinct geometry: episodes of one family share it) the frame."""
    g = dict(items)
    x0, y0, yaw0 = g.get("origin_x_m", 0.0), g.get("origin_y_m", 0.0), g.get("heading_rad", 0.0)
    if kind == "straight":
        return StraightRoadFrame(x0, y0, yaw0)
    placement = Placement(
        x0, y0, yaw0, g.get("start_s_m", GEOMETRY_START_S_M), g.get("length_m", GEOMETRY_LENGTH_M)
    )
    if kind == "clothoid":
        curvatures = (g.get("start_curvature_per_m", 0.0), g.get("end_curvature_per_m", 0.0))
        for key, kappa in zip(("start_curvature_per_m", "end_curvature_per_m"), curvatures):
            _require_geometry(abs(kappa) <= 1.0 / MIN_GEOMETRY_RADIUS_M, key, kappa)
        return ReferenceLineFrame(clothoid_line(curvatures[0], curvatures[1], placement))
    if "radius_m" not in g:
        raise ConfigError(f"geometry.radius_m: required for kind {kind}")
    radius = g["radius_m"]
    _require_geometry(abs(radius) >= MIN_GEOMETRY_RADIUS_M, "radius_m", radius)
    if kind == "arc":
        line = arc_line(radius, placement, g.get("curve_start_s_m"), g.get("transition_m", 0.0))
    else:
        line = s_curve_line(
            radius,
            placement,
            g.get("curve_start_s_m", 0.0),
            g.get("arc_length_m", 150.0),
            g.get("transition_m", 50.0),
        )
    return ReferenceLineFrame(line)


def _require_geometry(condition: bool, key: str, value: float) -> None:
    if not condition:
        raise ConfigError(
            f"geometry.{key}: {value!r} bends tighter than a {MIN_GEOMETRY_RADIUS_M:g} m radius"
        )


def mission_from_dict(data: Mapping[str, Any] | None, road: Road) -> Mission:
    """Build the mission: ``drive_on``, ``take_exit`` (``exit``: index) or ``turn_left``."""
    data = data or {"kind": "drive_on"}
    _known_keys(data, {"kind", "exit", "window_m"}, "mission")
    kind = str(data.get("kind", "drive_on"))
    if kind == MissionKind.DRIVE_ON.value:
        return Mission.drive_on()
    if kind == MissionKind.TAKE_EXIT.value:
        index = int(data.get("exit", 0))
        if not 0 <= index < len(road.exits):
            raise ConfigError(f"mission.exit: road has no exit {index}")
        return Mission.take_exit(road.exits[index])
    if kind == MissionKind.TURN_LEFT.value:
        if road.intersection is None:
            raise ConfigError("mission.kind: turn_left needs road.intersection")
        return Mission.turn_left(road.intersection, float(data.get("window_m", 5.0)))
    raise ConfigError(
        f"mission.kind: unknown kind {kind!r} (known: drive_on, take_exit, turn_left)"
    )


def build_instance(
    name: str,
    data: Mapping[str, Any],
    seed: int | None,
    rng: np.random.Generator | None = None,
    extra_traffic: int = 0,
) -> ScenarioInstance:
    """Build a concrete instance from scenario data (already sampled, if from a family).

    A ``layout`` section (:class:`~cormcts_ros.worlds.road_layout.RoadLayout`) replaces
    ``road`` and ``mission``; lanes may then be named (``ego.lane: ending``); ``ego.
    speed_fraction`` gives the ego's speed as a fraction of its lane's limit; a
    ``traffic`` section (:class:`~cormcts_ros.worlds.traffic_mix.TrafficMix`) adds the
    vehicles it generates with ``rng`` (the nominal case: its own generator, seed 0).
    """
    layout = None
    if data.get("layout") is not None:
        if data.get("road") is not None or data.get("mission") is not None:
            raise ConfigError("layout: replaces road and mission; give one or the other")
        layout = RoadLayout.from_dict(data["layout"])
        data = {**data, "road": layout.road_dict(), "mission": layout.mission_dict()}
    road = road_from_dict(data.get("road") or {})
    mission = mission_from_dict(data.get("mission"), road)
    mission.validate(road)
    ego = data.get("ego") or {}
    _known_keys(ego, {"s_m", "lane", "speed_kph", "speed_fraction"}, "ego")
    ego_lane = resolve_lane(ego.get("lane", 0), layout, road.lane_count, rng)
    vehicles = [_vehicle(v, i, road) for i, v in enumerate(data.get("vehicles") or [])]
    ego_s = float(ego.get("s_m", 0.0))
    if rng is not None and extra_traffic > 0:
        vehicles.extend(_extra_traffic(road, ego_s, vehicles, extra_traffic, rng, data))
    traffic = None
    if data.get("traffic") is not None:
        traffic = TrafficMix.from_dict(data["traffic"])
        first_id = max([v.vehicle_id for v in vehicles], default=0) + 1
        generated = generate_traffic(
            traffic,
            road,
            layout,
            ego_s,
            ego_lane,
            rng if rng is not None else np.random.default_rng(NOMINAL_TRAFFIC_SEED),
            first_id,
        )
        vehicles.extend(_vehicle(v, len(vehicles) + i, road) for i, v in enumerate(generated))
    if "speed_fraction" in ego and "speed_kph" in ego:
        raise ConfigError("ego: give speed_kph or speed_fraction, not both")
    ego_speed_mps = (
        float(ego["speed_fraction"]) * road.speed_limit_mps(ego_lane)
        if "speed_fraction" in ego
        else float(ego.get("speed_kph", 20.0)) / KPH_PER_MPS
    )
    if traffic is not None:  # generated traffic: the ego, too, can stop behind its leader
        ego_speed_mps = capped_start_speed_mps(
            ego_s, ego_lane, EGO_LENGTH_M, ego_speed_mps, vehicles, road.lane_end_s_m(ego_lane)
        )
    goal = data.get("goal_s_m")
    goal_s_m = float(goal) if goal is not None else default_goal_s_m(road, mission, ego_s)
    frame = frame_from_geometry(data.get("geometry"))
    return ScenarioInstance(
        name,
        road,
        mission,
        ego_s,
        ego_lane,
        ego_speed_mps,
        tuple(vehicles),
        goal_s_m,
        float(data.get("duration_s", 60.0)),
        seed,
        frame,
        layout,
        traffic,
    )


def default_goal_s_m(road: Road, mission: Mission, ego_s_m: float) -> float:
    """Where an episode is won when the file gives no ``goal_s_m``.

    A mission: its window opens (exit entered, stop line reached). Otherwise: past the
    last lane end by GOAL_PAST_LANE_END_M, or OPEN_ROAD_GOAL_M ahead of the ego.
    """
    if mission.kind is not MissionKind.DRIVE_ON:
        return mission.open_s_m
    ends = [lane.end_s_m for lane in road.lanes if math.isfinite(lane.end_s_m)]
    if ends:
        return max(ends) + GOAL_PAST_LANE_END_M
    return ego_s_m + OPEN_ROAD_GOAL_M


def _vehicle(data: Mapping[str, Any], index: int, road: Road) -> VehicleSpec:
    _known_keys(
        data,
        {"id", "s_m", "lane", "speed_kph", "length_m", "width_m", "role", "desired_speed_kph"},
        f"vehicles[{index}]",
    )
    lane = int(data.get("lane", 0))
    if not 0 <= lane < road.lane_count:
        raise ConfigError(f"vehicles[{index}].lane: lane {lane} does not exist")
    desired = data.get("desired_speed_kph")
    role = str(data.get("role", "traffic"))
    if role not in VEHICLE_ROLES:
        raise ConfigError(
            f"vehicles[{index}].role: unknown role {role!r} (known: {', '.join(VEHICLE_ROLES)})"
        )
    return VehicleSpec(
        int(data.get("id", index + 1)),
        float(data["s_m"]),
        lane,
        float(data.get("speed_kph", 20.0)) / KPH_PER_MPS,
        float(data.get("length_m", 4.5)),
        float(data.get("width_m", 1.8)),
        role,
        None if desired is None else float(desired) / KPH_PER_MPS,
    )


def _extra_traffic(
    road: Road,
    ego_s_m: float,
    existing: list[VehicleSpec],
    count: int,
    rng: np.random.Generator,
    data: Mapping[str, Any],
) -> list[VehicleSpec]:
    """Insert up to ``count`` vehicles at free spots, near the limit, none overlapping."""
    span = data.get("traffic_span_m", [-80.0, 300.0])
    placed: list[VehicleSpec] = []
    next_id = max([v.vehicle_id for v in existing], default=0) + 1
    attempts = 0
    while len(placed) < count and attempts < 50 * count:
        attempts += 1
        lane = int(rng.integers(0, road.lane_count))
        s = float(ego_s_m + rng.uniform(span[0], span[1]))
        if not road.lane_exists(lane, s + 30.0) or not road.lane_exists(lane, s):
            continue
        if abs(s - ego_s_m) < EXTRA_TRAFFIC_EGO_CLEARANCE_M:
            continue
        if any(
            v.lane == lane and abs(v.s_m - s) < EXTRA_TRAFFIC_MIN_SPACING_M
            for v in existing + placed
        ):
            continue
        limit_mps = road.speed_limit_mps(lane)
        speed = float(rng.uniform(0.6, 1.0)) * limit_mps
        placed.append(VehicleSpec(next_id, s, lane, speed))
        next_id += 1
    return placed


def sample_instance(scenario: Scenario, seed: int) -> ScenarioInstance:
    """A randomised instance of the scenario's family, reproducible from ``seed``.

    ``family`` maps dotted paths into the scenario data (``road.lanes.1.end_s_m``,
    ``vehicles.0.speed_kph``, ``layout.lanes``, ``traffic.queue.mean_gap_m``...) to
    ``[low, high]`` uniform ranges, ``[low, high, step]`` ranges on a grid (integers when
    all three are), or ``{choice: [a, b, ...]}`` (one of the items, uniformly); ``a|b``
    gives several fields one draw; ``extra_traffic`` is an integer range of additional
    vehicles. Every draw comes from one numpy Generator seeded with ``seed``, in the
    sorted order of the paths, then the lanes named ``random`` and the ``traffic``.
    """
    rng = np.random.default_rng(seed)
    data = copy.deepcopy(dict(scenario.data))
    extra = 0
    for path, spec in sorted(scenario.family.items()):
        if path == "extra_traffic":
            low, high = _range(path, spec)[:2]
            extra = int(rng.integers(int(low), int(high) + 1))
            continue
        value = _draw(path, spec, rng)
        for one_path in path.split("|"):  # "a|b" sets several fields to the same draw
            _set_path(data, one_path, value)
    return build_instance(scenario.name, data, seed=seed, rng=rng, extra_traffic=extra)


def _range(path: str, spec: Any) -> tuple[float, float, float | None]:
    if not (isinstance(spec, list) and len(spec) in (2, 3)):
        raise ConfigError(
            f"family.{path}: must be [low, high], [low, high, step] or {{choice: [...]}}"
        )
    low, high = float(spec[0]), float(spec[1])
    step = float(spec[2]) if len(spec) == 3 else None
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise ConfigError(f"family.{path}: needs finite low <= high, got {spec!r}")
    if step is not None and not (math.isfinite(step) and step > 0.0):
        raise ConfigError(f"family.{path}: the step must be > 0, got {spec[2]!r}")
    return low, high, step


def _draw(path: str, spec: Any, rng: np.random.Generator) -> Any:
    """One draw of a family entry (see :func:`sample_instance`)."""
    if isinstance(spec, Mapping):
        _known_keys(spec, {"choice"}, f"family.{path}")
        items = spec["choice"]
        if not (isinstance(items, list) and items):
            raise ConfigError(f"family.{path}.choice: must be a non-empty list")
        return copy.deepcopy(items[int(rng.integers(0, len(items)))])
    low, high, step = _range(path, spec)
    if step is None:
        return float(rng.uniform(low, high))
    value = low + step * int(rng.integers(0, int(math.floor((high - low) / step + 1e-9)) + 1))
    integral = all(isinstance(x, int) and not isinstance(x, bool) for x in spec)
    return int(round(value)) if integral else float(value)


def _set_path(data: Any, path: str, value: float) -> None:
    keys = path.split(".")
    node = data
    for key in keys[:-1]:
        node = node[int(key)] if isinstance(node, list) else node[key]
    last = keys[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
