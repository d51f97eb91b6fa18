"""Setting up a SUMO episode: the command line, vehicle types, routes, insertion.

Honest settings (docs/sumo.md): ``--collision.action warn``,
``--collision.mingap-factor 0``, junction collisions checked, ``--time-to-teleport``
kept (an ego teleport is a failure), deterministic ``--seed``, continuous lane changes
of the core's duration. Vehicles are inserted downstream first with
``--eager-insert``; initial background vehicles SUMO still refuses are removed and
counted, the ego and the lead must be inserted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from cormcts_ros.planner import PlannerConfig
from cormcts_ros.planner.config import ConfigError
from cormcts_ros.worlds.outcome import STUCK_SPEED_MPS, STUCK_WINDOW_S
from cormcts_ros.worlds.sumo.networks import SumoNetwork
from cormcts_ros.worlds.sumo.perception import PerceptionConfig
from cormcts_ros.worlds.sumo.scenarios import (
    EGO_PLACEMENT_ID,
    VEHICLE_ACCEL_MPS2,
    VEHICLE_DECEL_MPS2,
    VEHICLE_EMERGENCY_DECEL_MPS2,
    VEHICLE_LENGTH_M,
    VEHICLE_MIN_GAP_M,
    VEHICLE_TAU_S,
    VEHICLE_WIDTH_M,
    EpisodeSpec,
    VehiclePlacement,
)

EGO_ID = EGO_PLACEMENT_ID
LEAD_ID = "lead"
MIN_TYPE_SPEED_MPS = 0.1  # [m/s] SUMO needs a positive top speed (stalled vehicles: a stop)
STALLED_STOP_S = 1.0e6  # [s] a stalled vehicle's stop outlasts every episode


@dataclass(frozen=True)
class HarnessConfig:
    """Simulation and judging settings (documented in docs/sumo.md)."""

    step_length_s: float = 0.1  # [s] SUMO step
    decision_period_s: float = 0.5  # [s] the policy is asked this often
    # [m/s] mean speed below this over stuck_time_s = stuck
    stuck_speed_mps: float = STUCK_SPEED_MPS
    # [s] window of the stuck test; <= 0 disables our detection
    stuck_time_s: float = STUCK_WINDOW_S
    time_to_teleport_s: float = 60.0  # [s] SUMO teleports vehicles jammed this long (ego: failure)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    sumo_warnings: bool = False  # let SUMO print its warnings (emergency stops, collisions)
    duration_s: float | None = None  # [s] overrides the episode's time limit (tests)

    def __post_init__(self) -> None:
        for name in (
            "step_length_s",
            "decision_period_s",
            "stuck_speed_mps",
            "time_to_teleport_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"harness.{name}: must be > 0, got {value!r}")
        ratio = self.decision_period_s / self.step_length_s
        if abs(ratio - round(ratio)) > 1e-6:
            raise ConfigError("harness.decision_period_s: must be a whole number of steps")
        if self.duration_s is not None and not (
            math.isfinite(self.duration_s) and self.duration_s > 0
        ):
            raise ConfigError(f"harness.duration_s: must be > 0, got {self.duration_s!r}")


def sumo_command(network: SumoNetwork, seed: int, config: HarnessConfig) -> list[str]:
    """The SUMO command line of an episode (honest collision and teleport settings)."""
    import sumolib  # deferred: the SUMO extra is optional

    cmd = [
        sumolib.checkBinary("sumo"),
        "--net-file",
        str(network.net_file),
        "--step-length",
        f"{config.step_length_s}",
        "--seed",
        str(int(seed) % (2**31)),
        "--collision.action",
        "warn",
        "--collision.mingap-factor",
        "0",
        "--collision.check-junctions",
        "true",
        "--lanechange.duration",
        f"{config.planner.maneuver.lane_change_duration_s}",
        "--time-to-teleport",
        f"{config.time_to_teleport_s}",
        "--eager-insert",
        "true",
        "--no-step-log",
        "true",
        "--duration-log.disable",
        "true",
        "--xml-validation",
        "never",
    ]
    if not config.sumo_warnings:
        cmd += ["--no-warnings", "true"]
    return cmd


def define_types(sim: Any, spec: EpisodeSpec, ego_sigma: float) -> None:
    vt = sim.vehicletype
    for type_id, sigma, dev in (
        ("bg", spec.sigma, spec.speed_factor_dev),
        ("lead", 0.0, 0.0),
        ("ego", ego_sigma, 0.0),
    ):
        vt.copy("DEFAULT_VEHTYPE", type_id)
        vt.setLength(type_id, VEHICLE_LENGTH_M)
        vt.setWidth(type_id, VEHICLE_WIDTH_M)
        vt.setTau(type_id, VEHICLE_TAU_S)
        vt.setMinGap(type_id, VEHICLE_MIN_GAP_M)
        vt.setAccel(type_id, VEHICLE_ACCEL_MPS2)
        vt.setDecel(type_id, VEHICLE_DECEL_MPS2)
        vt.setEmergencyDecel(type_id, VEHICLE_EMERGENCY_DECEL_MPS2)
        vt.setImperfection(type_id, sigma)
        vt.setSpeedFactor(type_id, 1.0)
        vt.setSpeedDeviation(type_id, dev)
    if spec.lead is not None:
        vt.setMaxSpeed("lead", spec.lead.speed_mps)


def define_routes(sim: Any, network: SumoNetwork) -> dict[str, str]:
    """The named routes of the network's roles; returns the ids of "mission" and "other"."""
    roles = network.roles
    routes = {"mission": roles.mission_route}
    for i, edges in enumerate(roles.other_routes):
        routes[f"other{i}"] = edges
    for i, edges in enumerate(roles.lane_routes):
        routes[f"lane{i}"] = edges
    for route_id, edges in routes.items():
        sim.route.add(route_id, list(edges))
    return {"mission": "mission", "other": "other0" if roles.other_routes else "mission"}


def _route_from(sim: Any, network: SumoNetwork, edge_id: str, route_id: str, name: str) -> str:
    """``route_id`` when it starts at ``edge_id``; else its rest from there, or SUMO's route
    from there to its last edge (added under ``name``)."""
    edges = list(sim.route.getEdges(route_id))
    if edges[0] == edge_id:
        return route_id
    if edge_id in edges:
        rest = edges[edges.index(edge_id) :]
    else:
        rest = list(sim.simulation.findRoute(edge_id, edges[-1]).edges)
        if not rest:
            rest = list(sim.simulation.findRoute(edge_id, network.roles.main_edges[-1]).edges)
    if not rest:
        raise RuntimeError(f"no route from {edge_id!r} to {edges[-1]!r}")
    sim.route.add(name, rest)
    return name


def _own_type(sim: Any, vehicle: VehiclePlacement, base_type: str) -> str:
    """``base_type``, or a copy with the vehicle's length, width and top speed when they
    differ from it (the generated families' trucks and queues)."""
    if (
        vehicle.length_m == VEHICLE_LENGTH_M
        and vehicle.width_m == VEHICLE_WIDTH_M
        and vehicle.max_speed_mps is None
    ):
        return base_type
    type_id = f"{base_type}_{vehicle.vehicle_id}"
    vt = sim.vehicletype
    vt.copy(base_type, type_id)
    vt.setLength(type_id, vehicle.length_m)
    vt.setWidth(type_id, vehicle.width_m)
    if vehicle.max_speed_mps is not None:
        vt.setMaxSpeed(type_id, max(vehicle.max_speed_mps, MIN_TYPE_SPEED_MPS))
    return type_id


def hold_fixed_vehicles(sim: Any, spec: EpisodeSpec) -> None:
    """After insertion: vehicles that keep their lane get lane-change mode 0, stalled ones
    a stop where they stand (a stop, not speed 0, so SUMO does not teleport them)."""
    present = set(sim.vehicle.getIDList())
    for vehicle in spec.background:
        if vehicle.vehicle_id not in present:
            continue
        if vehicle.keeps_lane:
            sim.vehicle.setLaneChangeMode(vehicle.vehicle_id, 0)
        if vehicle.stalled:
            sim.vehicle.setStop(
                vehicle.vehicle_id,
                sim.vehicle.getRoadID(vehicle.vehicle_id),
                pos=sim.vehicle.getLanePosition(vehicle.vehicle_id),
                laneIndex=sim.vehicle.getLaneIndex(vehicle.vehicle_id),
                duration=STALLED_STOP_S,
            )


def _add_placed(
    sim: Any, network: SumoNetwork, vehicle: VehiclePlacement, route_id: str, type_id: str
) -> None:
    """Insert a vehicle present at t = 0 at its station and band (front bumper = departPos)."""
    type_id = _own_type(sim, vehicle, type_id)
    piece = network.route_road.locate(vehicle.lane, vehicle.s_m)
    if piece is None:
        raise RuntimeError(
            f"{vehicle.vehicle_id}: no lane {vehicle.lane} at s={vehicle.s_m:.1f} m"
        )
    route = _route_from(sim, network, piece.edge_id, route_id, f"r_{vehicle.vehicle_id}")
    sim.vehicle.add(
        vehicle.vehicle_id,
        route,
        typeID=type_id,
        depart="0",
        departLane=str(piece.lane_index),
        departPos=f"{piece.lane_position_m(vehicle.s_m + 0.5 * vehicle.length_m):.2f}",
        departSpeed=f"{vehicle.speed_mps:.3f}",
    )


def insert_vehicles(
    sim: Any, spec: EpisodeSpec, network: SumoNetwork, ego_route: str, routes: dict[str, str]
) -> None:
    """Initial vehicles downstream first (ego included), then the upstream arrivals."""
    placed: list[tuple[VehiclePlacement, str, str]] = []
    if spec.lead is not None:
        placed.append((spec.lead, routes["mission"], "lead"))
    placed += [
        (v, routes["mission"] if v.to_mission else routes["other"], "bg") for v in spec.background
    ]
    ego = VehiclePlacement(EGO_ID, spec.ego_s_m, spec.ego_lane, spec.ego_speed_mps)
    placed.append((ego, ego_route, "ego"))
    for vehicle, route, type_id in sorted(placed, key=lambda item: -item[0].s_m):
        _add_placed(sim, network, vehicle, route, type_id)
    for arrival in spec.arrivals:
        route = routes["mission"] if arrival.to_mission else routes["other"]
        if arrival.edge_id:
            route = _route_from(sim, network, arrival.edge_id, route, f"r_{arrival.vehicle_id}")
        sim.vehicle.add(
            arrival.vehicle_id,
            route,
            typeID="bg",
            depart=f"{arrival.depart_s:.1f}",
            departLane=str(arrival.lane),
            departPos="base",
            departSpeed="max",
        )


def remove_uninserted(sim: Any, spec: EpisodeSpec) -> int:
    """Remove initial vehicles SUMO could not insert at t = 0; the ego and lead must be in."""
    pending = set(sim.simulation.getPendingVehicles())
    for required in (EGO_ID, LEAD_ID) if spec.lead is not None else (EGO_ID,):
        if required in pending:
            raise RuntimeError(
                f"episode {spec.scenario}/{spec.seed}: SUMO could not insert {required!r}"
            )
    initial = {v.vehicle_id for v in spec.background}
    failed = sorted(pending & initial)
    for vehicle_id in failed:
        sim.vehicle.remove(vehicle_id)
    return len(failed)
