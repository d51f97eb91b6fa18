"""An episode of a CommonRoad file: the road, the ego's start and mission, the traffic.

Two kinds (docs/commonroad.md):

- **a planning problem**: the ego starts at its initial state; the route goes from the
  lanelet there to the goal: the lanelets of the first goal state given as lanelets, else
  the lanelets containing the first goal state's shape. The road and mission come from
  :func:`.road.road_along_route`; a ``drive_on`` mission is won at the first station of
  that goal shape. The time limit is the end of the goal's time interval
  (:data:`DEFAULT_DURATION_S` without one).
- **a recorded vehicle** (``--ego-from-recorded``): the ego takes its place from its first
  state, the vehicle is removed, and the goal is its last recorded position (the lanelet
  there, and its station for a ``drive_on`` mission). The time limit is its recorded
  time times RECORDED_TIME_FACTOR (at least RECORDED_TIME_SLACK_S more).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from commonroad.planning.planning_problem import PlanningProblem, PlanningProblemSet
from commonroad.scenario.obstacle import DynamicObstacle, StaticObstacle
from commonroad.scenario.scenario import Scenario

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.scene import MissionKind
from cormcts_ros.worlds.commonroad.convert import SourceTag
from cormcts_ros.worlds.commonroad.files import read_commonroad
from cormcts_ros.worlds.commonroad.lanelets import CommonRoadLanes
from cormcts_ros.worlds.commonroad.road import RouteRoad, road_along_route
from cormcts_ros.worlds.scenario import ScenarioInstance

DEFAULT_DURATION_S = 60.0  # [s] episode limit of a goal without a time interval
RECORDED_TIME_FACTOR = 1.5  # [-] a replacing ego gets this much of the human's time...
RECORDED_TIME_SLACK_S = 10.0  # [s] ...and at least this much more
DEFAULT_VEHICLE_LENGTH_M = 4.5  # [m] obstacles whose shape is not a rectangle
DEFAULT_VEHICLE_WIDTH_M = 1.8  # [m]
ON_ROAD_SAMPLE_S = 1.0  # [s] recorded positions tested against the lanelets this often


@dataclass(frozen=True)
class RecordedVehicle:
    """One recorded road user: its box and its states at consecutive time steps."""

    vehicle_id: int
    length_m: float
    width_m: float
    first_step: int
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray  # unwrapped
    speed_mps: np.ndarray
    static: bool = False  # a static obstacle: its one state holds for ever

    @property
    def last_step(self) -> int:
        return self.first_step + len(self.x_m) - 1 if not self.static else 2**62

    @property
    def duration_s_steps(self) -> int:
        return len(self.x_m) - 1


@dataclass(frozen=True)
class CommonRoadEpisode:
    """Everything a CommonRoad world needs to start (see the module docstring)."""

    source: str  # the file
    scenario_id: str
    label: str  # the scenario name of its records
    nominal: bool
    seed: int
    dt_s: float
    route: RouteRoad
    instance: ScenarioInstance  # the own world's view: road, mission, goal, time limit
    ego_s_m: float
    ego_d_m: float
    ego_speed_mps: float
    start_step: int  # CommonRoad time step of the episode's t = 0
    vehicles: tuple[RecordedVehicle, ...]
    planning_problem_id: int | None = None
    replaced_vehicle_id: int | None = None
    recorded_progress_m: float | None = None  # [m] the replaced driver's progress along s
    recorded_time_s: float | None = None  # [s] the replaced driver's time
    planning_problem: PlanningProblem | None = None  # its goal scores the episode


def recorded_vehicles(scenario: Scenario) -> list[RecordedVehicle]:
    """Every dynamic obstacle with its trajectory, and every static obstacle."""
    dt_s = float(scenario.dt)
    vehicles = [_recorded(o, False, dt_s) for o in scenario.dynamic_obstacles]
    return vehicles + [_recorded(o, True, dt_s) for o in scenario.static_obstacles]


def _recorded(
    obstacle: DynamicObstacle | StaticObstacle, static: bool, dt_s: float
) -> RecordedVehicle:
    states = [obstacle.initial_state]
    if not static and obstacle.prediction is not None:
        trajectory = getattr(obstacle.prediction, "trajectory", None)
        states += list(trajectory.state_list) if trajectory is not None else []
    shape = obstacle.obstacle_shape
    length = float(getattr(shape, "length", DEFAULT_VEHICLE_LENGTH_M))
    width = float(getattr(shape, "width", DEFAULT_VEHICLE_WIDTH_M))
    xy = np.array([np.asarray(s.position, dtype=float) for s in states])
    yaw = np.unwrap([float(getattr(s, "orientation", 0.0) or 0.0) for s in states])
    speed = np.array([_speed(states, k, dt_s) for k in range(len(states))])
    return RecordedVehicle(
        int(obstacle.obstacle_id),
        length,
        width,
        int(states[0].time_step),
        xy[:, 0],
        xy[:, 1],
        yaw,
        np.zeros(len(states)) if static else speed,
        static,
    )


def _speed(states: list, k: int, dt_s: float) -> float:
    """The state's velocity, else the distance to the next (or from the previous) state."""
    velocity = getattr(states[k], "velocity", None)
    if velocity is not None:
        return float(velocity)
    j = min(k + 1, len(states) - 1)
    i = j - 1 if j > 0 else 0
    if i == j:
        return 0.0
    step = np.asarray(states[j].position) - np.asarray(states[i].position)
    return float(np.hypot(*step)) / dt_s


def _goal_target(lanes: CommonRoadLanes, problem: PlanningProblem) -> tuple[set[int], np.ndarray]:
    """(goal lanelets to route to, points of the first goal state's shape)."""
    goal = problem.goal
    states = goal.state_list
    if not states:
        raise ConfigError(f"planning problem {problem.planning_problem_id}: no goal state")
    by_lanelets = goal.lanelets_of_goal_position or {}
    for index in sorted(by_lanelets):
        ids = {int(i) for i in by_lanelets[index] if lanes.drivable(i)}
        if ids:
            return ids, _shape_points(states[index].position)
    points = _shape_points(getattr(states[0], "position", None))
    if points.size == 0:
        raise ConfigError(f"planning problem {problem.planning_problem_id}: no goal position")
    found = lanes.network.find_lanelet_by_position([p for p in points])
    ids = {int(i) for group in found for i in group if lanes.drivable(i)}
    centre = points.mean(axis=0)
    return ids or {lanes.lanelet_at(float(centre[0]), float(centre[1]))}, points


def _shape_points(shape) -> np.ndarray:  # noqa: ANN001 - a commonroad Shape or None
    """Vertices of a shape (a circle's centre; a shape group's members)."""
    if shape is None:
        return np.zeros((0, 2))
    members = getattr(shape, "shapes", None)
    if members is not None:
        return np.concatenate([_shape_points(s) for s in members])
    vertices = getattr(shape, "vertices", None)
    if vertices is not None:
        return np.asarray(vertices, dtype=float)
    return np.asarray(shape.center, dtype=float).reshape(1, 2)


def _duration_s(problem: PlanningProblem, dt_s: float) -> float:
    ends = [
        float(s.time_step.end)
        for s in problem.goal.state_list
        if s.time_step is not None and hasattr(s.time_step, "end")
    ]
    start = int(problem.initial_state.time_step or 0)
    return (max(ends) - start) * dt_s if ends else DEFAULT_DURATION_S


def _label(scenario: Scenario, path: Path) -> tuple[str, bool, int | None]:
    """(scenario name for records, nominal, seed) from a converted file's source, else the
    file's stem (nominal, no seed)."""
    tag = SourceTag.parse(scenario.source)
    if tag is not None:
        return tag.scenario, tag.nominal, tag.seed
    return path.stem, True, None


def _instance(label: str, route: RouteRoad, goal_s_m: float, duration_s: float, seed: int | None):
    lane = route.road.lane_at_d(route.start_d_m)
    return ScenarioInstance(
        label,
        route.road,
        route.mission,
        route.start_s_m,
        lane,
        0.0,
        (),
        goal_s_m,
        duration_s,
        seed,
        route.frame,
    )


def _goal_station_m(route: RouteRoad, points: np.ndarray) -> float:
    if route.mission.kind is not MissionKind.DRIVE_ON:
        return route.mission.open_s_m
    s, _ = route.frame.to_road_array(points[:, 0], points[:, 1])
    return float(np.min(s))


def problem_episode(
    path: str | Path, problem_id: int | None = None, base_seed: int = 0
) -> CommonRoadEpisode:
    """The episode of a planning problem of a file (its first one by default)."""
    path = Path(path)
    scenario, problems = read_commonroad(path)
    problem = _problem(problems, problem_id, path)
    lanes = CommonRoadLanes(scenario.lanelet_network)
    initial = problem.initial_state
    x, y = (float(v) for v in np.asarray(initial.position, dtype=float))
    yaw = float(initial.orientation or 0.0)
    goal_ids, goal_points = _goal_target(lanes, problem)
    route = road_along_route(lanes, lanes.route(lanes.lanelet_at(x, y, yaw), goal_ids), (x, y))
    label, nominal, seed = _label(scenario, path)
    duration = _duration_s(problem, scenario.dt)
    instance = _instance(label, route, _goal_station_m(route, goal_points), duration, seed)
    return CommonRoadEpisode(
        str(path),
        str(scenario.scenario_id),
        label,
        nominal,
        base_seed if seed is None else seed,
        float(scenario.dt),
        route,
        instance,
        route.start_s_m,
        route.start_d_m,
        float(initial.velocity or 0.0),
        int(initial.time_step or 0),
        tuple(recorded_vehicles(scenario)),
        planning_problem_id=int(problem.planning_problem_id),
        planning_problem=problem,
    )


def _problem(problems: PlanningProblemSet, problem_id: int | None, path: Path) -> PlanningProblem:
    found = problems.planning_problem_dict
    if not found:
        raise ConfigError(f"commonroad: {path} has no planning problem")
    if problem_id is None:
        return found[min(found)]
    if problem_id not in found:
        raise ConfigError(f"commonroad: {path} has no planning problem {problem_id}")
    return found[problem_id]


def recorded_episode(path: str | Path, vehicle_id: int, base_seed: int = 0) -> CommonRoadEpisode:
    """The episode in which the ego takes the place of a recorded vehicle."""
    path = Path(path)
    scenario, _ = read_commonroad(path)
    lanes = CommonRoadLanes(scenario.lanelet_network)
    vehicles = recorded_vehicles(scenario)
    human = next((v for v in vehicles if v.vehicle_id == vehicle_id and not v.static), None)
    if human is None:
        raise ConfigError(f"commonroad: {path} has no recorded vehicle {vehicle_id}")
    x0, y0, yaw0 = float(human.x_m[0]), float(human.y_m[0]), float(human.yaw_rad[0])
    x1, y1, yaw1 = float(human.x_m[-1]), float(human.y_m[-1]), float(human.yaw_rad[-1])
    route_ids = lanes.route(lanes.lanelet_at(x0, y0, yaw0), {lanes.lanelet_at(x1, y1, yaw1)})
    route = road_along_route(lanes, route_ids, (x0, y0))
    end_s, _ = route.frame.to_road(x1, y1)
    recorded_time = human.duration_s_steps * float(scenario.dt)
    duration = max(recorded_time * RECORDED_TIME_FACTOR, recorded_time + RECORDED_TIME_SLACK_S)
    label, _, seed = _label(scenario, path)
    seed = base_seed if seed is None else seed
    goal_s = _goal_station_m(route, np.array([[x1, y1]]))
    return CommonRoadEpisode(
        str(path),
        str(scenario.scenario_id),
        label,
        False,
        seed,
        float(scenario.dt),
        route,
        _instance(label, route, goal_s, duration, seed),
        route.start_s_m,
        route.start_d_m,
        float(human.speed_mps[0]),
        human.first_step,
        tuple(v for v in vehicles if v.vehicle_id != vehicle_id),
        replaced_vehicle_id=vehicle_id,
        recorded_progress_m=float(end_s - route.start_s_m),
        recorded_time_s=recorded_time,
    )


def replaceable_vehicles(path: str | Path, min_recorded_s: float) -> list[int]:
    """Recorded vehicles that are on a drivable lanelet for at least ``min_recorded_s``."""
    scenario, _ = read_commonroad(path)
    lanes = CommonRoadLanes(scenario.lanelet_network)
    every = max(1, int(round(ON_ROAD_SAMPLE_S / float(scenario.dt))))
    kept = []
    for vehicle in recorded_vehicles(scenario):
        if vehicle.static or len(vehicle.x_m) < 2:
            continue
        points = [np.array([x, y]) for x, y in zip(vehicle.x_m[::every], vehicle.y_m[::every])]
        found = scenario.lanelet_network.find_lanelet_by_position(points)
        on_road = sum(1 for ids in found if any(lanes.drivable(i) for i in ids))
        if on_road * every * float(scenario.dt) >= min_recorded_s - 1e-9 and math.isfinite(
            vehicle.x_m[-1]
        ):
            kept.append(vehicle.vehicle_id)
    return kept
