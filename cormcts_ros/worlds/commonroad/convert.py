"""Our scenario files -> CommonRoad XML files: the project's own CommonRoad test data.

``python -m cormcts_ros.scenario_to_commonroad SCENARIO OUT_DIR [--episodes N] [--seed S]``
writes the nominal case (``<name>__nominal.xml``) and ``N`` family instances
(``<name>__0000.xml`` ...; the seeds of the evaluation's family episodes,
:func:`cormcts_ros.tools.evaluate.tasks.episode_seed`) of a scenario file.

- **Road**: the Lanelet2 layout of :mod:`cormcts_ros.maps.scenario_to_lanelet2` (lanelets
  along the scenario's reference line, split at every lane start/end, exit window and stop
  line; a deceleration lanelet and a ramp for an exit; a left-turn lanelet at the stop
  line), translated lanelet by lanelet: shared bounds become ``adjacent_left/right`` (same
  direction; ``dashed`` / ``solid`` line markings), shared end points successors, the
  ``speed_limit`` tag a ``MAX_SPEED`` traffic sign (m/s), ``turn_direction`` an
  intersection incoming.
- **Traffic**: each vehicle's trajectory is recorded by running the own world's traffic
  (IDM + MOBIL, :class:`cormcts_ros.worlds.sim.traffic.Traffic`, seeded as the own world
  seeds it) **without the ego**, every world step for the scenario's duration. Replayed,
  this is the own world minus the reactions to the ego; the reactive mode adds those back
  with IDM (docs/commonroad.md).
- **Planning problem**: the ego's start; goal states, one of which must be reached within
  the duration: ``drive_on`` -> the road's cross-section from the goal station over
  GOAL_DEPTH_M; ``take_exit`` -> the ramp lanelet (the route the world builds leaves the
  road there) or the exit lane over the exit window; ``turn_left`` -> the turn lanelet or
  the turn lane over the last ``window`` metres before the stop line.
- The scenario's ``source`` records ``cormcts_ros:<name>:<nominal|family>:<episode>:<seed>``
  so an evaluation groups the files by scenario and seeds the planner as the own world does.
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from commonroad.common.common_lanelet import LaneletType, LineMarking
from commonroad.common.util import Interval
from commonroad.geometry.shape import Polygon, Rectangle
from commonroad.planning.goal import GoalRegion
from commonroad.planning.planning_problem import PlanningProblem, PlanningProblemSet
from commonroad.prediction.prediction import TrajectoryPrediction
from commonroad.scenario.intersection import Intersection, IntersectionIncomingElement
from commonroad.scenario.lanelet import Lanelet, LaneletNetwork
from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType
from commonroad.scenario.scenario import Scenario, ScenarioID, Tag
from commonroad.scenario.state import CustomState, ExtendedPMState, InitialState
from commonroad.scenario.traffic_sign import (
    TrafficSign,
    TrafficSignElement,
    TrafficSignIDZamunda,
)
from commonroad.scenario.trajectory import Trajectory

from cormcts_ros.maps.scenario_to_lanelet2 import scenario_map
from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.scene import MissionKind
from cormcts_ros.worlds.commonroad.files import write_commonroad
from cormcts_ros.worlds.scenario import (
    KPH_PER_MPS,
    ScenarioInstance,
    load_scenario,
    sample_instance,
)
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.traffic import Body, Traffic

SOURCE_PREFIX = "cormcts_ros"
SOURCE_PATTERN = re.compile(r"^cormcts_ros:([^:]+):(nominal|family):(\d+):(\d+)$")
GOAL_DEPTH_M = 20.0  # [m] depth of a drive-on goal's cross-section
GOAL_EDGE_POINTS = 5  # [-] points per long side of a goal polygon (curved roads)
URBAN_MAX_SPEED_KPH = 60.0  # [km/h] lanelet type urban up to this limit, else country
HIGHWAY_MIN_SPEED_KPH = 80.0  # [km/h] lanelet type highway from this limit
GHOST_FAR_M = 1e9  # [m] the absent ego of a recording: far behind and off the road
COUNTRY_ID = "ZAM"  # CommonRoad's country code of artificial scenarios


@dataclass(frozen=True)
class Converted:
    """A scenario instance as CommonRoad objects."""

    scenario: Scenario
    problems: PlanningProblemSet


@dataclass(frozen=True)
class SourceTag:
    """What a converted file's ``source`` says about its origin (module docstring)."""

    scenario: str
    nominal: bool
    episode: int
    seed: int

    def text(self) -> str:
        kind = "nominal" if self.nominal else "family"
        return f"{SOURCE_PREFIX}:{self.scenario}:{kind}:{self.episode}:{self.seed}"

    @staticmethod
    def parse(source: str | None) -> "SourceTag | None":
        match = SOURCE_PATTERN.match(source or "")
        if match is None:
            return None
        name, kind, episode, seed = match.groups()
        return SourceTag(name, kind == "nominal", int(episode), int(seed))


# --- road -------------------------------------------------------------------------------


class _Ids:
    """Fresh CommonRoad ids after the Lanelet2 ids (all ids of a scenario are unique)."""

    def __init__(self, first: int) -> None:
        self.next_id = first

    def new(self) -> int:
        self.next_id += 1
        return self.next_id - 1


def _marking(line) -> LineMarking:  # noqa: ANN001 - a lanelet2 LineString3d
    subtype = line.attributes["subtype"] if "subtype" in line.attributes else ""
    return LineMarking.DASHED if subtype == "dashed" else LineMarking.SOLID


def _lanelet_types(speed_limit_kph: float) -> set[LaneletType]:
    if speed_limit_kph >= HIGHWAY_MIN_SPEED_KPH:
        return {LaneletType.HIGHWAY}
    return {LaneletType.URBAN if speed_limit_kph <= URBAN_MAX_SPEED_KPH else LaneletType.COUNTRY}


def _points(line) -> np.ndarray:  # noqa: ANN001 - a lanelet2 LineString3d
    return np.array([(p.x, p.y) for p in line], dtype=float)


def network_from_lanelet2(lanelet_map, ids: _Ids) -> LaneletNetwork:  # noqa: ANN001
    """The CommonRoad lanelets of a Lanelet2 map built by the scenario converter."""
    layer = list(lanelet_map.laneletLayer)
    starts = {(ll.leftBound[0].id, ll.rightBound[0].id): ll.id for ll in layer}
    by_right = {ll.rightBound.id: ll.id for ll in layer}
    by_left = {ll.leftBound.id: ll.id for ll in layer}
    successors: dict[int, list[int]] = {ll.id: [] for ll in layer}
    predecessors: dict[int, list[int]] = {ll.id: [] for ll in layer}
    for ll in layer:
        key = (ll.leftBound[len(ll.leftBound) - 1].id, ll.rightBound[len(ll.rightBound) - 1].id)
        if key in starts:
            successors[ll.id].append(starts[key])
            predecessors[starts[key]].append(ll.id)
    network = LaneletNetwork()
    limits: dict[float, set[int]] = {}
    turns: dict[str, set[int]] = {}
    for ll in layer:
        left, right = _points(ll.leftBound), _points(ll.rightBound)
        kph = float(ll.attributes["speed_limit"])
        left_of = by_right.get(ll.leftBound.id)
        right_of = by_left.get(ll.rightBound.id)
        network.add_lanelet(
            Lanelet(
                left,
                0.5 * (left + right),
                right,
                int(ll.id),
                predecessor=predecessors[ll.id],
                successor=successors[ll.id],
                adjacent_left=left_of,
                adjacent_left_same_direction=True if left_of is not None else None,
                adjacent_right=right_of,
                adjacent_right_same_direction=True if right_of is not None else None,
                line_marking_left_vertices=_marking(ll.leftBound),
                line_marking_right_vertices=_marking(ll.rightBound),
                lanelet_type=_lanelet_types(kph),
            )
        )
        limits.setdefault(round(kph / KPH_PER_MPS, 4), set()).add(int(ll.id))
        if "turn_direction" in ll.attributes:
            turns.setdefault(ll.attributes["turn_direction"], set()).add(int(ll.id))
    _add_speed_signs(network, limits, ids)
    _add_intersection(network, turns, predecessors, ids)
    return network


def _add_speed_signs(network: LaneletNetwork, limits: dict[float, set[int]], ids: _Ids) -> None:
    """One MAX_SPEED sign (value in m/s) per distinct limit, referenced by its lanelets."""
    for limit_mps, lanelet_ids in sorted(limits.items()):
        first = min(lanelet_ids)
        position = network.find_lanelet_by_id(first).right_vertices[0]
        element = TrafficSignElement(TrafficSignIDZamunda.MAX_SPEED, [f"{limit_mps:g}"])
        sign = TrafficSign(ids.new(), [element], {first}, np.array(position))
        network.add_traffic_sign(sign, set(lanelet_ids))


def _add_intersection(
    network: LaneletNetwork,
    turns: dict[str, set[int]],
    predecessors: dict[int, list[int]],
    ids: _Ids,
) -> None:
    """An intersection whose incoming lanelets lead into the tagged turn lanelets."""
    if not turns:
        return
    successors = {key: turns.get(key, set()) for key in ("left", "right", "straight")}
    incoming = {p for group in successors.values() for i in group for p in predecessors[i]}
    element = IntersectionIncomingElement(
        ids.new(),
        incoming_lanelets=incoming,
        successors_right=successors["right"],
        successors_straight=successors["straight"],
        successors_left=successors["left"],
    )
    network.add_intersection(Intersection(ids.new(), [element]))


# --- traffic ----------------------------------------------------------------------------


def record_traffic(
    instance: ScenarioInstance, config: WorldConfig, steps: int
) -> dict[int, list[tuple[float, float, float]]]:
    """Per vehicle id, its (s, d, speed) at every world step it exists (module docstring)."""
    seed = instance.seed if instance.seed is not None else 0
    traffic = Traffic(instance.road, instance.vehicles, config, np.random.default_rng(seed))
    ghost = Body(-GHOST_FAR_M, GHOST_FAR_M, 0.0, config.ego_length_m, config.ego_width_m, -1)
    tracks: dict[int, list[tuple[float, float, float]]] = {int(i): [] for i in traffic.ids}
    for k in range(steps + 1):
        for i, vehicle_id in enumerate(traffic.ids):
            tracks[int(vehicle_id)].append(
                (float(traffic.s_m[i]), float(traffic.d_m[i]), float(traffic.speed_mps[i]))
            )
        if k < steps:
            traffic.step(k * config.dt_s, config.dt_s, ghost)
    return tracks


def _obstacle(
    instance: ScenarioInstance,
    vehicle_id: int,
    obstacle_id: int,
    track: list[tuple[float, float, float]],
    dt_s: float,
) -> DynamicObstacle:
    """A recorded vehicle: world pose from (s, d), yaw from the road and d's rate."""
    spec = next(v for v in instance.vehicles if v.vehicle_id == vehicle_id)
    s, d, v = (np.array(column) for column in zip(*track))
    d_rate = np.gradient(d, dt_s) if len(d) > 1 else np.zeros_like(d)
    x, y, road_yaw = instance.frame.to_world_array(s, d)
    yaw = road_yaw + np.arctan2(d_rate, np.maximum(v, 1e-3))
    speed = np.hypot(v, d_rate)
    shape = Rectangle(spec.length_m, spec.width_m)
    initial = InitialState(
        position=np.array([x[0], y[0]]),
        orientation=float(yaw[0]),
        velocity=float(speed[0]),
        acceleration=0.0,
        yaw_rate=0.0,
        slip_angle=0.0,
        time_step=0,
    )
    states = [
        ExtendedPMState(
            position=np.array([x[k], y[k]]),
            velocity=float(speed[k]),
            orientation=float(yaw[k]),
            acceleration=float((speed[k] - speed[k - 1]) / dt_s),
            time_step=k,
        )
        for k in range(1, len(s))
    ]
    prediction = TrajectoryPrediction(Trajectory(1, states), shape) if states else None
    return DynamicObstacle(obstacle_id, ObstacleType.CAR, shape, initial, prediction)


# --- planning problem -------------------------------------------------------------------


def _band_polygon(
    instance: ScenarioInstance, s_from: float, s_to: float, d_right: float, d_left: float
) -> Polygon:
    """The world polygon of the road band [s_from, s_to] x [d_right, d_left]."""
    stations = np.linspace(s_from, s_to, GOAL_EDGE_POINTS)
    xr, yr, _ = instance.frame.to_world_array(stations, np.full_like(stations, d_right))
    xl, yl, _ = instance.frame.to_world_array(stations[::-1], np.full_like(stations, d_left))
    return Polygon(np.column_stack((np.concatenate((xr, xl)), np.concatenate((yr, yl)))))


def _lane_band(instance: ScenarioInstance, lane: int, s_from: float, s_to: float) -> Polygon:
    center = instance.road.lane_center_d_m(lane)
    half = 0.5 * instance.road.lanes[lane].width_m
    return _band_polygon(instance, s_from, s_to, center - half, center + half)


def goal_region(
    instance: ScenarioInstance, network: LaneletNetwork, route_ids: Sequence[int], steps: int
) -> GoalRegion:
    """The goal states of the instance's mission (module docstring)."""
    window = Interval(0, steps)
    mission = instance.mission
    if mission.kind is MissionKind.DRIVE_ON:
        right, left = instance.road.edges_d_m
        band = _band_polygon(
            instance, instance.goal_s_m, instance.goal_s_m + GOAL_DEPTH_M, right, left
        )
        return GoalRegion([CustomState(position=band, time_step=window)])
    if mission.kind is MissionKind.TAKE_EXIT:
        target = int(route_ids[-1])  # the ramp
        open_s, close_s = mission.open_s_m, mission.close_s_m
    else:
        target = next(  # the turn lanelet: the route's lanelet after the stop line
            i for i in route_ids if i in _turn_lanelets(network)
        )
        open_s, close_s = mission.open_s_m, mission.close_s_m
    target_shape = network.find_lanelet_by_id(target).polygon
    band = _lane_band(instance, int(mission.target_lane), open_s, close_s)
    return GoalRegion(
        [
            CustomState(position=target_shape, time_step=window),
            CustomState(position=band, time_step=window),
        ],
        {0: [target]},
    )


def _turn_lanelets(network: LaneletNetwork) -> set[int]:
    return {
        int(i)
        for intersection in network.intersections
        for incoming in intersection.incomings
        for i in incoming.successors_left
    }


def planning_problem(
    instance: ScenarioInstance,
    network: LaneletNetwork,
    route_ids: Sequence[int],
    steps: int,
    problem_id: int,
) -> PlanningProblem:
    """The ego's start (centre of its lane, road heading) and the mission's goal region."""
    ego = instance.ego_state()
    x, y, yaw = instance.frame.to_world(ego.s_m, ego.d_m)
    initial = InitialState(
        position=np.array([x, y]),
        orientation=float(yaw),
        velocity=float(ego.speed_mps),
        acceleration=0.0,
        yaw_rate=0.0,
        slip_angle=0.0,
        time_step=0,
    )
    return PlanningProblem(problem_id, initial, goal_region(instance, network, route_ids, steps))


# --- the whole file ---------------------------------------------------------------------


def convert_instance(
    instance: ScenarioInstance, tag: SourceTag, config: WorldConfig | None = None
) -> Converted:
    """A scenario instance as a CommonRoad scenario and planning problem (module docstring)."""
    config = config or WorldConfig()
    converted = scenario_map(instance)
    layer_ids = [ll.id for ll in converted.lanelet_map.laneletLayer]
    ids = _Ids(max(layer_ids) + 1)
    network = network_from_lanelet2(converted.lanelet_map, ids)
    steps = int(round(instance.duration_s / config.dt_s))
    scenario_id = ScenarioID(
        country_id=COUNTRY_ID,
        map_name=_camel(tag.scenario),
        map_id=1,
        configuration_id=tag.episode + 1,
        obstacle_behavior="T",
        prediction_id=1,
    )
    scenario = Scenario(
        config.dt_s,
        scenario_id,
        author=SOURCE_PREFIX,
        affiliation=SOURCE_PREFIX,
        source=tag.text(),
    )
    scenario.add_objects(network)
    for vehicle_id, track in record_traffic(instance, config, steps).items():
        # obstacle ids follow the road's (every id of a scenario is unique)
        scenario.add_objects(_obstacle(instance, vehicle_id, ids.new(), track, config.dt_s))
    problem = planning_problem(instance, network, converted.route_ids, steps, ids.new())
    return Converted(scenario, PlanningProblemSet([problem]))


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in re.split(r"[^A-Za-z0-9]+", name) if part)


def write_scenario_files(
    scenario: str, out_dir: str | Path, episodes: int = 0, base_seed: int = 0
) -> list[Path]:
    """The nominal case and ``episodes`` family instances of a scenario file, as CommonRoad
    files in ``out_dir``; returns their paths."""
    from cormcts_ros.tools.evaluate.tasks import episode_seed

    loaded = load_scenario(scenario)
    out = Path(out_dir)
    cases = [(SourceTag(loaded.name, True, 0, base_seed), loaded.nominal())]
    for k in range(episodes):
        seed = episode_seed(base_seed, loaded.name, k)
        cases.append((SourceTag(loaded.name, False, k, seed), sample_instance(loaded, seed)))
    paths = []
    for tag, instance in cases:
        converted = convert_instance(instance, tag)
        stem = f"{loaded.name}__nominal" if tag.nominal else f"{loaded.name}__{tag.episode:04d}"
        paths.append(
            write_commonroad(
                out / f"{stem}.xml", converted.scenario, converted.problems, {Tag.SIMULATED}
            )
        )
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m cormcts_ros.scenario_to_commonroad",
        description="Write a scenario's nominal case (and family instances) as CommonRoad XML.",
    )
    parser.add_argument("scenario", help="shipped scenario name (e.g. exit_curved) or a path")
    parser.add_argument("out_dir", help="output directory")
    parser.add_argument("--episodes", type=int, default=0, help="family instances to write too")
    parser.add_argument("--seed", type=int, default=0, help="base seed of the family instances")
    args = parser.parse_args(argv)
    if args.episodes < 0:
        print("error: --episodes must be >= 0", file=sys.stderr)
        return 2
    try:
        paths = write_scenario_files(args.scenario, args.out_dir, args.episodes, args.seed)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {len(paths)} CommonRoad files to {args.out_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
