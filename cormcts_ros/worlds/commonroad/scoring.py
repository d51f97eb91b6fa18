"""Scoring a CommonRoad episode the way the benchmark does, plus who was at fault.

- **Solution**: the executed ego trajectory as a CommonRoad solution file (commonroad-io's
  ``CommonRoadSolutionWriter``; kinematic single-track states, position = box centre,
  vehicle type BMW 320i, cost function WX1). Episodes from a recorded vehicle carry its
  id as the planning-problem id.
- **Collisions** by the drivability checker (``commonroad_dc.pycrcc``): the ego's boxes
  over time as one time-variant object against every other vehicle's executed boxes (the
  recording in replay mode, what they did in reactive mode); the first colliding step.
- **Goal**: commonroad-io's ``PlanningProblem.goal_reached`` on the executed trajectory
  (position, time, velocity and orientation intervals of any goal state).
- **At fault** (at the world's first collision): every world's rule,
  :mod:`cormcts_ros.worlds.fault` (the world classifies, this module reports).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import commonroad_dc.pycrcc as pycrcc
import numpy as np
from commonroad.common.solution import (
    CommonRoadSolutionWriter,
    CostFunction,
    PlanningProblemSolution,
    Solution,
    VehicleModel,
    VehicleType,
)
from commonroad.planning.planning_problem import PlanningProblem
from commonroad.scenario.scenario import ScenarioID
from commonroad.scenario.state import KSState
from commonroad.scenario.trajectory import Trajectory

from cormcts_ros.worlds.commonroad.world import EgoPose, PoseLog


def ego_trajectory(poses: list[EgoPose]) -> Trajectory:
    """The executed ego trajectory (KS states; steering angle not modelled: 0)."""
    states = [
        KSState(
            position=np.array([p.x_m, p.y_m]),
            steering_angle=0.0,
            velocity=p.speed_mps,
            orientation=p.yaw_rad,
            time_step=p.time_step,
        )
        for p in poses
    ]
    return Trajectory(poses[0].time_step, states)


def write_solution(
    out_dir: str | Path, scenario_id: str, problem_id: int, trajectory: Trajectory
) -> Path:
    """The solution file of one planning problem (module docstring)."""
    solution = Solution(
        ScenarioID.from_benchmark_id(scenario_id, "2020a"),
        [
            PlanningProblemSolution(
                planning_problem_id=problem_id,
                vehicle_type=VehicleType.BMW_320i,
                vehicle_model=VehicleModel.KS,
                cost_function=CostFunction.WX1,
                trajectory=trajectory,
            )
        ],
    )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = f"solution_{scenario_id}_{problem_id}.xml"
    CommonRoadSolutionWriter(solution).write_to_file(str(out), name, overwrite=True)
    return out / name


def _boxes(poses: list[tuple[float, ...]], first_step: int) -> pycrcc.TimeVariantCollisionObject:
    obstacle = pycrcc.TimeVariantCollisionObject(first_step)
    for x, y, yaw, length, width in poses:
        obstacle.append_obstacle(pycrcc.RectOBB(0.5 * length, 0.5 * width, yaw, x, y))
    return obstacle


def dc_first_collision_step(log: PoseLog, ego_length_m: float, ego_width_m: float) -> int | None:
    """The first time step at which the drivability checker finds the ego in a collision."""
    tracks: dict[int, list[tuple[int, tuple[float, ...]]]] = {}
    for step_vehicles, ego in zip(log.vehicles, log.ego):
        for vehicle_id, pose in step_vehicles.items():
            tracks.setdefault(vehicle_id, []).append((ego.time_step, pose[:5]))
    checker = pycrcc.CollisionChecker()
    for track in tracks.values():
        for run in _consecutive(track):
            checker.add_collision_object(_boxes([pose for _, pose in run], run[0][0]))
    ego_boxes = [(p.x_m, p.y_m, p.yaw_rad, ego_length_m, ego_width_m) for p in log.ego]
    if not checker.collide(_boxes(ego_boxes, log.ego[0].time_step)):
        return None
    for pose, box in zip(log.ego, ego_boxes):
        if checker.time_slice(pose.time_step).collide(_boxes([box], pose.time_step)):
            return pose.time_step
    return None


def _consecutive(track: list[tuple[int, tuple[float, ...]]]) -> list[list]:
    """A vehicle's poses split where time steps are missing (it left and came back)."""
    runs: list[list] = [[track[0]]]
    for item in track[1:]:
        if item[0] == runs[-1][-1][0] + 1:
            runs[-1].append(item)
        else:
            runs.append([item])
    return runs


def goal_reached(problem: PlanningProblem | None, poses: list[EgoPose]) -> bool | None:
    """commonroad-io's verdict on the planning problem's goal (None: no planning problem)."""
    if problem is None:
        return None
    reached, _ = problem.goal_reached(ego_trajectory(poses))
    return bool(reached)


def score(
    log: PoseLog,
    problem: PlanningProblem | None,
    scenario_id: str,
    problem_id: int | None,
    replaced_vehicle_id: int | None,
    collided_with: int | None,
    collision_fault: tuple[str, bool] | None,
    ego_size_m: tuple[float, float],
    solutions_dir: str | None,
) -> dict[str, Any]:
    """The CommonRoad part of an episode record (module docstring)."""
    step = dc_first_collision_step(log, *ego_size_m)
    kind, at_fault = collision_fault if collision_fault is not None else (None, None)
    solution_file = None
    solution_id = problem_id if problem_id is not None else replaced_vehicle_id
    if solutions_dir and solution_id is not None:
        solution_file = str(
            write_solution(solutions_dir, scenario_id, solution_id, ego_trajectory(log.ego))
        )
    return {
        "dc_collision": step is not None,
        "dc_collision_step": step,
        "cr_goal_reached": goal_reached(problem, log.ego),
        "collision_with": collided_with,
        "collision_kind": kind,
        "at_fault": at_fault,
        "solution_file": solution_file,
    }
