"""The recorded road users of a CommonRoad episode, replayed or reactive.

- ``replay`` (the benchmark's way): every vehicle is where its recording puts it at each
  time step, whatever the ego does; it exists from its first to its last recorded state.
- ``reactive``: every vehicle keeps its recorded **path** (the polyline of its recorded
  positions, with their yaw) but, once it interacts with the ego, its progress along the
  path is IDM-controlled (:func:`cormcts_ros.worlds.sim.idm.idm_accel`, the own world's
  parameters, desired speed = its highest recorded speed). It interacts when its nearest
  leader in the lanes it occupies is the ego or a vehicle already reactive, and IDM
  behind that leader would accelerate less than the recording does by more than
  ``interaction_margin_mps2`` (the recording would drive into it). A vehicle whose path
  enters a lane of the ego's within the next ``INTENTION_S`` (a lane change the ego can see
  coming: its indicator) also has the ego as a leader there unless the ego is wholly
  behind it, so it brakes along its path and changes lanes behind the ego instead of into
  its side. Zipper merging (:mod:`cormcts_ros.planner.zipper`, the own world's rule): when
  the ego has to merge out of an ending lane, the nearest vehicle behind it in the lane it
  merges into has the ego as its leader too, braking for it at no more than
  ``zipper_yield_decel_mps2``, if it can still make room that way, standing for it at
  most ``zipper_patience_s``. Reactive stays reactive;
  a reactive vehicle leaves when it reaches the end of its path.

Road coordinates come from projecting the world poses onto the road's frame each step:
``s``, ``d``, the speed along the road, the lateral speed ``d-dot`` and the heading
relative to the road. The arrays the own world's rules read (``ids``, ``s_m``, ``d_m``,
``speed_mps``, ``length_m``, ``width_m``) hold the vehicles present now.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from cormcts_ros.planner.road import Road, RoadFrame
from cormcts_ros.planner.zipper import can_open_gap, merge_targets, standing_time_s
from cormcts_ros.worlds.commonroad.episode_setup import RecordedVehicle
from cormcts_ros.worlds.sim.config import IdmParams
from cormcts_ros.worlds.sim.idm import idm_accel
from cormcts_ros.worlds.sim.traffic import Body, box_lane_occupancy, overlapping_pairs

# [s] how far ahead along its path a vehicle's coming lane change counts (its indicator)
INTENTION_S = 3.0
INTENTION_SAMPLES = 3  # points of the path looked at within INTENTION_S
INTENTION_MIN_SPEED_MPS = 1.0  # [m/s] a standing reactive vehicle looks this far along its path
DEFAULT_INTERACTION_MARGIN_MPS2 = 0.2  # [m/s^2] IDM below the recording by more: interacting


class TrafficMode(str, enum.Enum):
    """How the recorded vehicles move (module docstring)."""

    REPLAY = "replay"
    REACTIVE = "reactive"


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class ZipperParams:
    """Zipper merging of the reactive vehicles (the own world's ``WorldConfig`` fields)."""

    distance_m: float = 0.0  # [m] the ego merges within this of its lane's end (0: off)
    yield_decel_mps2: float = 2.0  # [m/s^2] the most a vehicle brakes to let the ego in
    min_gap_m: float = 1.0  # [m] the room the ego needs to merge in front of it
    patience_s: float = 5.0  # [s] a vehicle stands waiting for the ego at most this long


class RecordedTraffic:
    """All road users except the ego (module docstring)."""

    def __init__(
        self,
        vehicles: Sequence[RecordedVehicle],
        frame: RoadFrame,
        road: Road,
        mode: TrafficMode,
        idm: IdmParams,
        start_step: int,
        dt_s: float,
        interaction_margin_mps2: float = DEFAULT_INTERACTION_MARGIN_MPS2,
        zipper: ZipperParams | None = None,
    ) -> None:
        self.vehicles = tuple(vehicles)
        self.frame, self.road, self.mode, self.idm = frame, road, TrafficMode(mode), idm
        self.dt_s = dt_s
        self.margin_mps2 = interaction_margin_mps2
        self.zipper = zipper if zipper is not None else ZipperParams()
        self.yielding = np.zeros(len(self.vehicles), dtype=bool)  # letting the ego in now
        self.yield_standing_s = np.zeros(len(self.vehicles))  # [s] stood letting the ego in
        self.time_step = start_step
        n = len(self.vehicles)
        self.paths = [_arc_length(v) for v in self.vehicles]
        self.desired_mps = np.array([max(float(np.max(v.speed_mps)), 0.1) for v in vehicles])
        self.reactive = np.zeros(n, dtype=bool)
        self.path_m = np.zeros(n)  # [m] progress along the path (reactive vehicles)
        self.path_speed_mps = np.zeros(n)
        self.left = np.zeros(n, dtype=bool)  # reactive vehicles past their path's end
        self.traffic_collisions = 0
        self._pairs: set[tuple[int, int]] = set()
        self._update()

    # --- the arrays the own world's rules read ------------------------------------------

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    def index_of(self, vehicle_id: int) -> int | None:
        hits = np.flatnonzero(self.ids == vehicle_id)
        return int(hits[0]) if hits.size else None

    @property
    def reactive_ids(self) -> list[int]:
        return [v.vehicle_id for v, r in zip(self.vehicles, self.reactive) if r]

    # --- state ----------------------------------------------------------------------------

    def _recorded_index(self, k: int) -> int | None:
        vehicle = self.vehicles[k]
        if vehicle.static:
            return 0
        if not vehicle.first_step <= self.time_step <= vehicle.last_step:
            return None
        return self.time_step - vehicle.first_step

    def _pose(self, k: int) -> tuple[float, float, float, float] | None:
        """(x, y, yaw, speed) of vehicle k now, None when it is not on the scene."""
        vehicle = self.vehicles[k]
        if self.reactive[k]:
            if self.left[k]:
                return None
            reach = self.paths[k]
            p = self.path_m[k]
            return (
                float(np.interp(p, reach, vehicle.x_m)),
                float(np.interp(p, reach, vehicle.y_m)),
                float(np.interp(p, reach, vehicle.yaw_rad)),
                float(self.path_speed_mps[k]),
            )
        j = self._recorded_index(k)
        if j is None:
            return None
        return (
            float(vehicle.x_m[j]),
            float(vehicle.y_m[j]),
            float(vehicle.yaw_rad[j]),
            float(vehicle.speed_mps[j]),
        )

    def _update(self) -> None:
        """The present vehicles' world poses and road coordinates."""
        rows, index = [], []
        for k in range(len(self.vehicles)):
            pose = self._pose(k)
            if pose is not None:
                rows.append(pose)
                index.append(k)
        self.index = np.asarray(index, dtype=np.int64)
        poses = np.asarray(rows, dtype=float).reshape(-1, 4)
        self.x_m, self.y_m, self.yaw_rad, self.world_speed_mps = poses.T.copy()
        self.ids = np.array([self.vehicles[k].vehicle_id for k in index], dtype=np.int64)
        self.length_m = np.array([self.vehicles[k].length_m for k in index], dtype=float)
        self.width_m = np.array([self.vehicles[k].width_m for k in index], dtype=float)
        self.s_m, self.d_m = self.frame.to_road_array(self.x_m, self.y_m)
        vx = self.world_speed_mps * np.cos(self.yaw_rad)
        vy = self.world_speed_mps * np.sin(self.yaw_rad)
        self.speed_mps, self.lateral_speed_mps = self.frame.velocity_to_road_array(
            self.s_m, vx, vy
        )
        self.heading_rad = _wrap(self.yaw_rad - self.frame.heading_array(self.s_m))

    # --- the step -------------------------------------------------------------------------

    def step(self, time_s: float, dt_s: float, ego: Body) -> None:
        """Advance one time step (the ego's state at the start of it is what IDM sees)."""
        if self.mode is TrafficMode.REACTIVE and len(self):
            self._react(ego, dt_s)
        self.time_step += 1
        self._update()
        self._count_collisions()

    def _react(self, ego: Body, dt_s: float) -> None:
        gap, v_lead, leader = self._leaders(ego)
        speed = self.speed_mps
        for row, k in enumerate(self.index):
            if self.reactive[k] or self.vehicles[k].static or not np.isfinite(gap[row]):
                continue
            ego_or_reactive = leader[row] == 0 or (
                leader[row] > 0 and self.reactive[self.index[leader[row] - 1]]
            )
            if not ego_or_reactive:
                continue
            a_idm = float(
                idm_accel(speed[row], self.desired_mps[k], gap[row], v_lead[row], self.idm)
            )
            if a_idm < self._recorded_accel_mps2(k) - self.margin_mps2:
                self._start_reacting(k)
        for row, k in enumerate(self.index):
            if self.reactive[k]:
                self._advance(k, gap[row], v_lead[row], dt_s)

    def _start_reacting(self, k: int) -> None:
        vehicle = self.vehicles[k]
        j = self._recorded_index(k) or 0
        self.reactive[k] = True
        self.path_m[k] = self.paths[k][j]
        self.path_speed_mps[k] = float(vehicle.speed_mps[j])

    def _advance(self, k: int, gap_m: float, lead_mps: float, dt_s: float) -> None:
        v = float(self.path_speed_mps[k])
        accel = float(idm_accel(v, self.desired_mps[k], gap_m, lead_mps, self.idm))
        if self.yielding[k]:
            accel = max(accel, -self.zipper.yield_decel_mps2)
        v_next = max(v + accel * dt_s, 0.0)
        self.path_m[k] += 0.5 * (v + v_next) * dt_s
        self.path_speed_mps[k] = v_next
        if self.path_m[k] > self.paths[k][-1]:
            self.left[k] = True

    def _recorded_accel_mps2(self, k: int) -> float:
        vehicle = self.vehicles[k]
        j = self._recorded_index(k)
        if j is None or j + 1 >= len(vehicle.speed_mps):
            return 0.0
        return float(vehicle.speed_mps[j + 1] - vehicle.speed_mps[j]) / self.dt_s

    def _leaders(self, ego: Body) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per present vehicle: gap to, speed of and combined index (0: ego, i + 1: vehicle
        row i; -1: none) of its nearest leader sharing one of its lanes."""
        s = np.concatenate(([ego.s_m], self.s_m))
        d = np.concatenate(([ego.d_m], self.d_m))
        v = np.concatenate(([ego.speed_mps], self.speed_mps))
        length = np.concatenate(([ego.length_m], self.length_m))
        width = np.concatenate(([ego.width_m], self.width_m))
        occ = box_lane_occupancy(self.road, d, width)
        if 0 <= ego.lane < self.road.lane_count:
            occ[0, ego.lane] = True
        n = len(self)
        shared = (occ[1:].astype(np.int8) @ occ.T.astype(np.int8)) > 0
        ds = s[None, :] - self.s_m[:, None]
        ahead = shared & (ds > 0.0)
        ahead[np.arange(n), np.arange(n) + 1] = False
        ds_ahead = np.where(ahead, ds, math.inf)
        j = np.argmin(ds_ahead, axis=1)
        has = np.isfinite(ds_ahead[np.arange(n), j])
        gap = np.where(
            has, ds_ahead[np.arange(n), j] - 0.5 * (self.length_m + length[j]), math.inf
        )
        v_lead, leader = np.where(has, v[j], 0.0), np.where(has, j, -1)
        self._ego_ahead_of_lane_changes(ego, occ, gap, v_lead, leader)
        self._let_ego_in(ego, occ, gap, v_lead, leader)
        return gap, v_lead, leader

    def _let_ego_in(
        self,
        ego: Body,
        occ: np.ndarray,
        gap: np.ndarray,
        v_lead: np.ndarray,
        leader: np.ndarray,
    ) -> None:
        """Zipper merging (module docstring): make the ego the leader (in place) of the
        nearest vehicle behind it in the lane it has to merge into."""
        self.yielding[:] = False
        z = self.zipper
        target = int(
            merge_targets(self.road, np.array([ego.s_m]), np.array([ego.lane]), z.distance_m)[0]
        )
        if target < 0:
            return
        behind = np.flatnonzero(occ[1:, target] & (self.s_m <= ego.s_m))
        if not behind.size:
            return
        row = int(behind[np.argmax(self.s_m[behind])])
        k = int(self.index[row])
        self.yield_standing_s[k] = standing_time_s(
            float(self.yield_standing_s[k]), float(self.speed_mps[row]), self.dt_s
        )
        if self.yield_standing_s[k] > z.patience_s:
            return  # it has waited long enough for an ego that does not go: it drives on
        room_m = float(ego.s_m - self.s_m[row] - 0.5 * (self.length_m[row] + ego.length_m))
        closing_mps = float(self.speed_mps[row]) - ego.speed_mps
        if (
            can_open_gap(room_m, closing_mps, z.min_gap_m, z.yield_decel_mps2)
            and room_m < gap[row]
        ):
            gap[row], v_lead[row], leader[row] = room_m, ego.speed_mps, 0
            self.yielding[k] = True

    def _ego_ahead_of_lane_changes(
        self,
        ego: Body,
        occ: np.ndarray,
        gap: np.ndarray,
        v_lead: np.ndarray,
        leader: np.ndarray,
    ) -> None:
        """Make the ego the leader (in place) of every vehicle whose path enters one of the
        ego's lanes within ``INTENTION_S`` while the ego is not wholly behind it."""
        half_sum = 0.5 * (self.length_m + ego.length_m)
        ds = ego.s_m - self.s_m
        near = np.flatnonzero((ds > -half_sum) & (ds - half_sum < gap))
        for row in near:
            coming = self._coming_lanes(int(self.index[row]), float(self.width_m[row]))
            if (coming & occ[0] & ~occ[row + 1]).any():
                gap[row] = max(float(ds[row] - half_sum[row]), 0.0)
                v_lead[row], leader[row] = ego.speed_mps, 0

    def _coming_lanes(self, k: int, width_m: float) -> np.ndarray:
        """The lanes vehicle k's box overlaps along its path within ``INTENTION_S``."""
        vehicle = self.vehicles[k]
        if vehicle.static:
            return np.zeros(self.road.lane_count, dtype=bool)
        times = np.linspace(INTENTION_S / INTENTION_SAMPLES, INTENTION_S, INTENTION_SAMPLES)
        if self.reactive[k]:
            reach = self.paths[k]
            ahead = (
                self.path_m[k]
                + max(float(self.path_speed_mps[k]), INTENTION_MIN_SPEED_MPS) * times
            )
            x = np.interp(ahead, reach, vehicle.x_m)
            y = np.interp(ahead, reach, vehicle.y_m)
        else:
            j = self._recorded_index(k) or 0
            rows = np.minimum(
                j + np.round(times / self.dt_s).astype(np.int64), len(vehicle.x_m) - 1
            )
            x, y = vehicle.x_m[rows], vehicle.y_m[rows]
        _, d = self.frame.to_road_array(x, y)
        return box_lane_occupancy(self.road, d, np.full(len(d), width_m)).any(axis=0)

    def _count_collisions(self) -> None:
        """New overlapping pairs of recorded vehicles (in road coordinates; a diagnostic)."""
        pairs = overlapping_pairs(self.ids, self.s_m, self.d_m, self.length_m, self.width_m)
        self.traffic_collisions += len(pairs - self._pairs)
        self._pairs = pairs


def _arc_length(vehicle: RecordedVehicle) -> np.ndarray:
    """Cumulative distance along a vehicle's recorded positions (strictly increasing)."""
    steps = np.hypot(np.diff(vehicle.x_m), np.diff(vehicle.y_m))
    reach = np.concatenate(([0.0], np.cumsum(np.maximum(steps, 1e-6))))
    return reach
