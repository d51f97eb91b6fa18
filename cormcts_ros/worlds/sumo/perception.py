"""The one adapter from SUMO state to the planner core's types (road coordinates).

Frame: the network's road frame (:attr:`.networks.SumoNetwork.frame`): the exact
:class:`~cormcts_ros.planner.StraightRoadFrame` on straight networks (the generated ones:
``s = x``, ``d = y``), a :class:`~cormcts_ros.planner.ReferenceLineFrame` along the
centre of band 0 on curved ones. All vehicles of a step are projected in one call
(vectorised). SUMO reports a vehicle's *front bumper* position; the core's ``s`` is the
vehicle *centre*, so the position is moved back by half the length along the vehicle's
heading. SUMO angles are degrees clockwise from north; the core's headings are radians
counter-clockwise from the road direction at the vehicle's station, and speeds are the
component along the road there. A neighbour's lateral speed is SUMO's own
(``VAR_SPEED_LAT``, one more variable of the context subscription): the lane-change
model's lateral speed relative to the lane, positive to the left, non-zero exactly while
a continuous lane change (``--lanechange.duration``) runs; the lanes are parallel to the
road frame's reference line, so it is the road-frame d-dot. (The centre's d-dot that the
angle implies lags it: SUMO turns the body gradually and back after the change.)

What the planner gets:
- the ego (:class:`EgoState`: s, d, speed along the road, acceleration, heading);
- the other vehicles within ``radius_m`` of the ego (one SUMO context subscription),
  as :class:`Agent` with stable integer ids, except those that have left the modelled
  road (on a normal edge that is not part of it: the ramp, the turn edges, an on-ramp
  before it merges, or laterally off the road by more than ``off_road_margin_m``): they
  cannot interact with the ego in the planner's road model;
- the road window at the ego (:meth:`.networks.SumoNetwork.road_at`, set by the
  harness) and the mission, read from the network once (:mod:`.route_road`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.road import Road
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
    lateral_speed_mps: float = 0.0  # [m/s] SUMO's lateral speed (d-dot), positive to the left


def sumo_angle_to_yaw_rad(angle_deg: float) -> float:
    """SUMO angle (degrees, clockwise from north) -> yaw (radians, counter-clockwise from +x)."""
    return math.radians(90.0 - angle_deg)


def readings_from_arrays(
    sumo_ids: Sequence[str],
    network: SumoNetwork,
    x_m: np.ndarray,
    y_m: np.ndarray,
    angle_deg: np.ndarray,
    speed_mps: np.ndarray,
    length_m: np.ndarray,
    width_m: np.ndarray,
    edge_ids: Sequence[str],
    lane_indices: Sequence[int],
    lateral_speed_mps: np.ndarray | None = None,
) -> list[VehicleReading]:
    """Project vehicles' SUMO values into road coordinates in one call (bumper -> centre);
    ``lateral_speed_mps`` (SUMO's, optional: 0 without it) is carried as it is."""
    yaw = np.radians(90.0 - np.asarray(angle_deg, dtype=float))
    half = 0.5 * np.asarray(length_m, dtype=float)
    cx = np.asarray(x_m, dtype=float) - half * np.cos(yaw)
    cy = np.asarray(y_m, dtype=float) - half * np.sin(yaw)
    s_m, d_m = network.frame.to_road_array(cx, cy)
    relative = yaw - network.frame.heading_array(s_m)
    heading = np.arctan2(np.sin(relative), np.cos(relative))
    speed = np.asarray(speed_mps, dtype=float)
    along = speed * np.cos(heading)
    lateral = (
        np.zeros(len(sumo_ids))
        if lateral_speed_mps is None
        else np.asarray(lateral_speed_mps, dtype=float)
    )
    return [
        VehicleReading(
            sumo_ids[i],
            float(s_m[i]),
            float(d_m[i]),
            float(along[i]),
            float(heading[i]),
            float(length_m[i]),
            float(width_m[i]),
            edge_ids[i],
            int(lane_indices[i]),
            float(speed[i]),
            float(lateral[i]),
        )
        for i in range(len(sumo_ids))
    ]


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
    """:func:`readings_from_arrays` for one vehicle."""
    (reading,) = readings_from_arrays(
        [sumo_id],
        network,
        np.array([x_m]),
        np.array([y_m]),
        np.array([angle_deg]),
        np.array([speed_mps]),
        np.array([length_m]),
        np.array([width_m]),
        [edge_id],
        [lane_index],
    )
    return reading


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
        self._main_edges = frozenset(network.roles.main_edges)
        self.road: Road = network.road  # the window at the ego (the harness moves it)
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
            c.VAR_SPEED_LAT,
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
        """Vehicles within the radius that are still on the modelled road, ego excluded."""
        if not self._subscribed:
            self.subscribe()  # libsumo fills the results at once
        results = self.sim.vehicle.getContextSubscriptionResults(self.ego_id) or {}
        c = self.sim.constants
        rows = [(vid, values) for vid, values in results.items() if vid != self.ego_id]
        if not rows:
            return []
        positions = np.array([values[c.VAR_POSITION] for _, values in rows], dtype=float)
        readings = readings_from_arrays(
            [vid for vid, _ in rows],
            self.network,
            positions[:, 0],
            positions[:, 1],
            np.array([values[c.VAR_ANGLE] for _, values in rows], dtype=float),
            np.array([values[c.VAR_SPEED] for _, values in rows], dtype=float),
            np.array([values[c.VAR_LENGTH] for _, values in rows], dtype=float),
            np.array([values[c.VAR_WIDTH] for _, values in rows], dtype=float),
            [str(values[c.VAR_ROAD_ID]) for _, values in rows],
            [int(values[c.VAR_LANE_INDEX]) for _, values in rows],
            self._lateral_speeds_mps([values[c.VAR_SPEED_LAT] for _, values in rows]),
        )
        return [r for r in readings if self._on_main_road(r)]

    def _lateral_speeds_mps(self, values: list[float]) -> np.ndarray:
        """SUMO's lateral speeds; 0 where SUMO has none (its invalid value: not on a lane)."""
        lateral = np.array(values, dtype=float)
        return np.where(lateral == self.sim.constants.INVALID_DOUBLE_VALUE, 0.0, lateral)

    def _on_main_road(self, reading: VehicleReading) -> bool:
        """On a modelled edge or a junction, and within the road's edges laterally."""
        if not reading.edge_id.startswith(":") and reading.edge_id not in self._main_edges:
            return False
        return self.road.outside_m(reading.d_m) <= self.config.off_road_margin_m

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
                r.heading_rad,
                r.lateral_speed_mps,
            )
            for r in self.neighbour_readings()
        ]

    def mission_done(self, reading: VehicleReading) -> bool:
        """The planner's own success test: in the mission's lane inside its window."""
        mission = self.network.mission
        if mission.target_lane is None:
            return False
        lane = self.road.lane_at_d(reading.d_m)
        return (
            lane == mission.target_lane
            and mission.open_s_m <= reading.s_m <= mission.close_s_m + 1.0
        )

    def scene(self, ego_reading: VehicleReading | None = None) -> Scene:
        """The planner's input now: ego, neighbours, the network's road and mission."""
        return Scene.build(
            self.ego_state(ego_reading), self.agents(), self.road, self.network.mission
        )
