"""CommonRoad lanelet networks and scenarios built in the tests (no third-party files).

Lanelets are bands around a centre polyline; :func:`band` builds one, :func:`link` and
:func:`beside` set successors and same-direction neighbours, :func:`scenario_with` puts a
network, recorded vehicles and a planning problem into a CommonRoad scenario.
"""

from __future__ import annotations

import math

import numpy as np
from commonroad.common.common_lanelet import LaneletType, LineMarking
from commonroad.common.util import Interval
from commonroad.geometry.shape import Rectangle
from commonroad.planning.goal import GoalRegion
from commonroad.planning.planning_problem import PlanningProblem, PlanningProblemSet
from commonroad.prediction.prediction import TrajectoryPrediction
from commonroad.scenario.lanelet import Lanelet, LaneletNetwork
from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType
from commonroad.scenario.scenario import Scenario, ScenarioID
from commonroad.scenario.state import CustomState, ExtendedPMState, InitialState
from commonroad.scenario.traffic_sign import TrafficSign, TrafficSignElement, TrafficSignIDZamunda
from commonroad.scenario.trajectory import Trajectory

WIDTH_M = 3.5  # [m]
POINT_SPACING_M = 2.0  # [m]


def straight(x0: float, y0: float, length_m: float, heading_rad: float = 0.0) -> np.ndarray:
    """Centre points of a straight piece."""
    t = np.linspace(0.0, length_m, max(2, int(length_m / POINT_SPACING_M) + 1))
    return np.column_stack((x0 + t * math.cos(heading_rad), y0 + t * math.sin(heading_rad)))


def arc(x0: float, y0: float, heading_rad: float, radius_m: float, length_m: float) -> np.ndarray:
    """Centre points of an arc (radius > 0: bends left) starting at a pose."""
    t = np.linspace(0.0, length_m, max(2, int(length_m / POINT_SPACING_M) + 1))
    theta = heading_rad + t / radius_m
    x = x0 + radius_m * (np.sin(theta) - math.sin(heading_rad))
    y = y0 - radius_m * (np.cos(theta) - math.cos(heading_rad))
    return np.column_stack((x, y))


def offset(points: np.ndarray, d_m: float) -> np.ndarray:
    """The polyline moved d_m to its left."""
    tangent = np.gradient(points, axis=0)
    tangent /= np.hypot(tangent[:, 0], tangent[:, 1])[:, None]
    return points + d_m * np.column_stack((-tangent[:, 1], tangent[:, 0]))


def band(
    lanelet_id: int,
    center: np.ndarray,
    width_m: float = WIDTH_M,
    types: set[LaneletType] | None = None,
    left_marking: LineMarking = LineMarking.DASHED,
    right_marking: LineMarking = LineMarking.DASHED,
) -> Lanelet:
    """A lanelet of constant width around a centre polyline."""
    return Lanelet(
        offset(center, 0.5 * width_m),
        center,
        offset(center, -0.5 * width_m),
        lanelet_id,
        line_marking_left_vertices=left_marking,
        line_marking_right_vertices=right_marking,
        lanelet_type=types or {LaneletType.URBAN},
    )


def link(first: Lanelet, second: Lanelet) -> None:
    """``second`` follows ``first``."""
    first.add_successor(second.lanelet_id)
    second.add_predecessor(first.lanelet_id)


def beside(right: Lanelet, left: Lanelet) -> None:
    """``left`` is the same-direction neighbour to the left of ``right``."""
    right.adj_left, right.adj_left_same_direction = left.lanelet_id, True
    left.adj_right, left.adj_right_same_direction = right.lanelet_id, True


def network(*lanelets: Lanelet) -> LaneletNetwork:
    net = LaneletNetwork()
    for lanelet in lanelets:
        net.add_lanelet(lanelet)
    return net


def speed_sign(net: LaneletNetwork, sign_id: int, limit_mps: float, lanelet_ids: set[int]) -> None:
    """A MAX_SPEED sign (m/s) referenced by the lanelets."""
    element = TrafficSignElement(TrafficSignIDZamunda.MAX_SPEED, [f"{limit_mps:g}"])
    first = min(lanelet_ids)
    position = np.array(net.find_lanelet_by_id(first).right_vertices[0])
    net.add_traffic_sign(TrafficSign(sign_id, [element], {first}, position), lanelet_ids)


def vehicle(
    obstacle_id: int,
    xy: np.ndarray,
    yaw_rad: np.ndarray,
    speed_mps: np.ndarray,
    first_step: int = 0,
    length_m: float = 4.5,
    width_m: float = 1.8,
) -> DynamicObstacle:
    """A recorded vehicle from arrays of positions, yaws and speeds at consecutive steps."""
    shape = Rectangle(length_m, width_m)
    initial = InitialState(
        position=np.array(xy[0]),
        orientation=float(yaw_rad[0]),
        velocity=float(speed_mps[0]),
        acceleration=0.0,
        yaw_rate=0.0,
        slip_angle=0.0,
        time_step=first_step,
    )
    states = [
        ExtendedPMState(
            position=np.array(xy[k]),
            velocity=float(speed_mps[k]),
            orientation=float(yaw_rad[k]),
            acceleration=0.0,
            time_step=first_step + k,
        )
        for k in range(1, len(xy))
    ]
    return DynamicObstacle(
        obstacle_id,
        ObstacleType.CAR,
        shape,
        initial,
        TrajectoryPrediction(Trajectory(first_step + 1, states), shape),
    )


def constant_speed_vehicle(
    obstacle_id: int, x0: float, y0: float, speed_mps: float, steps: int, dt_s: float
) -> DynamicObstacle:
    """A vehicle driving along +x at constant speed."""
    x = x0 + speed_mps * dt_s * np.arange(steps + 1)
    xy = np.column_stack((x, np.full_like(x, y0)))
    return vehicle(obstacle_id, xy, np.zeros(steps + 1), np.full(steps + 1, speed_mps))


def problem(
    problem_id: int,
    x: float,
    y: float,
    yaw_rad: float,
    speed_mps: float,
    goal: Rectangle,
    steps: int,
) -> PlanningProblem:
    """A planning problem: a start and one goal rectangle within ``steps`` time steps."""
    initial = InitialState(
        position=np.array([x, y]),
        orientation=yaw_rad,
        velocity=speed_mps,
        acceleration=0.0,
        yaw_rate=0.0,
        slip_angle=0.0,
        time_step=0,
    )
    goal_state = CustomState(position=goal, time_step=Interval(0, steps))
    return PlanningProblem(problem_id, initial, GoalRegion([goal_state]))


def scenario_with(
    net: LaneletNetwork,
    obstacles: list[DynamicObstacle],
    problems: list[PlanningProblem],
    dt_s: float = 0.1,
) -> tuple[Scenario, PlanningProblemSet]:
    scenario = Scenario(dt_s, ScenarioID(map_name="Crafted"), source="test")
    scenario.add_objects(net)
    for obstacle in obstacles:
        scenario.add_objects(obstacle)
    return scenario, PlanningProblemSet(problems)
