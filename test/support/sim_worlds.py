"""Shared builders for the closed-loop world tests: small hand-made scenario instances."""

from __future__ import annotations

from cormcts_ros.planner import ExitRamp, Intersection, Lane, Mission, Road
from cormcts_ros.worlds.scenario import ScenarioInstance, VehicleSpec

LIMIT_MPS = 50.0 / 3.6


def road(
    lanes: int = 2,
    ends: dict[int, float] | None = None,
    exits: tuple[ExitRamp, ...] = (),
    intersection: Intersection | None = None,
) -> Road:
    ends = ends or {}
    return Road(
        tuple(Lane(3.5, LIMIT_MPS, end_s_m=ends.get(i, float("inf"))) for i in range(lanes)),
        exits,
        intersection,
    )


def instance(
    road_: Road,
    vehicles: list[VehicleSpec],
    ego_s_m: float = 0.0,
    ego_lane: int = 0,
    ego_speed_mps: float = 5.0,
    mission: Mission | None = None,
    goal_s_m: float = 1e9,
    duration_s: float = 60.0,
) -> ScenarioInstance:
    return ScenarioInstance(
        "test",
        road_,
        mission or Mission.drive_on(),
        ego_s_m,
        ego_lane,
        ego_speed_mps,
        tuple(vehicles),
        goal_s_m,
        duration_s,
        seed=1,
    )
