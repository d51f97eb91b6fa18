"""The one adapter from SUMO state to the planner core's types (road coordinates).

Frame: the networks of :mod:`.networks` are straight along +x with the centre of lane 0
on y = 0, so the planner's :class:`~cormcts_ros.planner.StraightRoadFrame` with origin
(0, 0) and heading 0 maps SUMO's world coordinates to road coordinates exactly:
``s = x``, ``d = y``. SUMO reports a vehicle's *front bumper* position; the core's
``s`` is the vehicle *centre*, so the position is moved back by half the length along
the vehicle's heading. SUMO angles are degrees clockwise from north; the core's headings
are radians counter-clockwise from the road direction (+x).

What the planner gets:
- the ego (:class:`EgoState`: s, d, speed along the road, acceleration, heading);
- the other vehicles within ``radius_m`` of the ego (one SUMO context subscription),
  as :class:`Agent` with stable integer ids, except those that have left the main road
  (on the ramp, on the turn edges, or laterally off the road by more than
  ``off_road_margin_m``): they can no longer interact with the ego;
- the road (lanes, lane ends, exit window, stop line) and the mission, read from the
  generated network once (:func:`.networks.road_from_network`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.scene import Agent, EgoState, Scene
from cormcts_ros.worlds.sumo.networks import SumoNetwork

DEFAULT_RADIUS_M = 200.0  # [m] context radius (the core considers 250 m ahead / 100 m behind)
OFF_ROAD_MARGIN_M = 1.0  # [m] vehicles whose centre is this far outside the road edges are dropped


@dataclass(frozen=True)
class PerceptionConfig:
    """How neighbours are selected."""

    radius_m: float = DEFAULT_RADIUS_M
    off_road_margin_m: float = OFF_ROAD_MARGIN_M

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius_m) and self.radius_m > 0.0):
            raise ConfigError(f"perception.radius_m: must be > 0, got {self.radius_m!r}")
        if not (math.isfinite(self.off_road_margin_m) and self.off_road_margin_m >= 0.0):
            raise ConfigError(
                f"perception.off_road_margin_m: must be >= 0, got {self.off_road_margin_m!r}"
            )


@dataclass(frozen=True)
class VehicleReading:
    """One vehicle as SUMO reports it, already in road coordinates (centre)."""

    sumo_id: str
    s_m: float
    d_m: float
    speed_mps: float  # [m/s] along the road
    heading_rad: float  # [rad] relative to the road direction, counter-clockwise
    length_m: float
    width_m: float
    edge_id: str
    lane_index: int
    raw_speed_mps: float = 0.0  # [m/s] SUMO's speed along the vehicle's own heading


def sumo_angle_to_yaw_rad(angle_deg: float) -> float:
    """SUMO angle (degrees, clockwise from north) -> yaw (radians, counter-clockwise from +x)."""
    return math.radians(90.0 - angle_deg)


def reading_from_values(
    sumo_id: str,
    network: SumoNetwork,
    x_m: float,
    y_m: float,
    angle_deg: float,
    speed_mps: float,
    length_m: float,
    width_m: float,
    edge_id: str,
    lane_index: int,
) -> VehicleReading:
    """Project one vehicle's SUMO values into road coordinates (front bumper -> centre)."""
    yaw = sumo_angle_to_yaw_rad(angle_deg)
    cx = x_m - 0.5 * length_m * math.cos(yaw)
    cy = y_m - 0.5 * length_m * math.sin(yaw)
    s_m, d_m = network.frame.to_road(cx, cy)
    heading = math.atan2(
        math.sin(yaw - network.frame.heading_rad), math.cos(yaw - network.frame.heading_rad)
    )
    return VehicleReading(
        sumo_id,
        s_m,
        d_m,
        speed_mps * math.cos(heading),
        heading,
        length_m,
        width_m,
        edge_id,
        lane_index,
        speed_mps,
    )


class SumoPerception:
    """Reads the ego and its neighbours from a running libsumo simulation each decision."""

    def __init__(
        self, sim: Any, network: SumoNetwork, ego_id: str, config: PerceptionConfig | None = None
    ) -> None:
        self.sim = sim
        self.network = network
        self.ego_id = ego_id
        self.config = config or PerceptionConfig()
        self._ids: dict[str, int] = {}
        plain = network.plain
        self._off_main_edges = frozenset(set(plain.mission_edges) | set(plain.miss_edges)) - set(
            plain.main_edges
        )
        self._subscribed = False
        self._vars = self._variable_ids()

    def _variable_ids(self) -> tuple[int, ...]:
        c = self.sim.constants
        return (
            c.VAR_POSITION,
            c.VAR_ANGLE,
            c.VAR_SPEED,
            c.VAR_LENGTH,
            c.VAR_WIDTH,
            c.VAR_ROAD_ID,
            c.VAR_LANE_INDEX,
        )

    def subscribe(self) -> None:
        """Subscribe to all vehicles within the radius of the ego (call once the ego exists)."""
        c = self.sim.constants
        self.sim.vehicle.subscribeContext(
            self.ego_id, c.CMD_GET_VEHICLE_VARIABLE, self.config.radius_m, list(self._vars)
        )
        self._subscribed = True

    def agent_id(self, sumo_id: str) -> int:
        """Stable integer id of a SUMO vehicle (the core's agents carry ints)."""
        if sumo_id not in self._ids:
            self._ids[sumo_id] = len(self._ids) + 1
        return self._ids[sumo_id]

    def _reading(self, sumo_id: str, values: dict[int, Any]) -> VehicleReading:
        c = self.sim.constants
        x, y = values[c.VAR_POSITION]
        return reading_from_values(
            sumo_id,
            self.network,
            float(x),
            float(y),
            float(values[c.VAR_ANGLE]),
            float(values[c.VAR_SPEED]),
            float(values[c.VAR_LENGTH]),
            float(values[c.VAR_WIDTH]),
            str(values[c.VAR_ROAD_ID]),
            int(values[c.VAR_LANE_INDEX]),
        )

    def ego_reading(self) -> VehicleReading:
        """The ego in road coordinates (direct queries: valid even without the subscription)."""
        v = self.sim.vehicle
        x, y = v.getPosition(self.ego_id)
        return reading_from_values(
            self.ego_id,
            self.network,
            float(x),
            float(y),
            float(v.getAngle(self.ego_id)),
            float(v.getSpeed(self.ego_id)),
            float(v.getLength(self.ego_id)),
            float(v.getWidth(self.ego_id)),
            v.getRoadID(self.ego_id),
            int(v.getLaneIndex(self.ego_id)),
        )

    def neighbour_readings(self) -> list[VehicleReading]:
        """Vehicles within the radius that are still on the main road, ego excluded."""
        if not self._subscribed:
            self.subscribe()  # libsumo fills the results at once
        results = self.sim.vehicle.getContextSubscriptionResults(self.ego_id) or {}
        readings = [
            self._reading(vid, values) for vid, values in results.items() if vid != self.ego_id
        ]
        return [r for r in readings if self._on_main_road(r)]

    def _on_main_road(self, reading: VehicleReading) -> bool:
        if reading.edge_id in self._off_main_edges:
            return False
        road = self.network.road
        margin = self.config.off_road_margin_m
        right_edge = -0.5 * road.lanes[0].width_m - margin
        left_edge = (
            road.lane_center_d_m(road.lane_count - 1) + 0.5 * road.lanes[-1].width_m + margin
        )
        return right_edge <= reading.d_m <= left_edge

    def ego_state(self, reading: VehicleReading | None = None) -> EgoState:
        reading = reading or self.ego_reading()
        accel = float(self.sim.vehicle.getAcceleration(self.ego_id))
        return EgoState(
            reading.s_m, reading.d_m, max(reading.speed_mps, 0.0), accel, reading.heading_rad
        )

    def agents(self) -> list[Agent]:
        return [
            Agent(
                self.agent_id(r.sumo_id),
                r.s_m,
                r.d_m,
                max(r.speed_mps, 0.0),
                r.length_m,
                r.width_m,
            )
            for r in self.neighbour_readings()
        ]

    def mission_done(self, reading: VehicleReading) -> bool:
        """The planner's own success test: in the mission's lane inside its window."""
        mission = self.network.mission
        if mission.target_lane is None:
            return False
        lane = self.network.road.lane_at_d(reading.d_m)
        return (
            lane == mission.target_lane
            and mission.open_s_m <= reading.s_m <= mission.close_s_m + 1.0
        )

    def scene(self, ego_reading: VehicleReading | None = None) -> Scene:
        """The planner's input now: ego, neighbours, the network's road and mission."""
        return Scene.build(
            self.ego_state(ego_reading), self.agents(), self.network.road, self.network.mission
        )
