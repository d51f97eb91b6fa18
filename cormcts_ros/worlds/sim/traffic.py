"""The world's traffic: IDM car-following and MOBIL lane changes that react to the ego.

Vehicles are held as parallel numpy arrays (no per-vehicle objects). Each step, every
vehicle follows the nearest vehicle ahead *that occupies one of its lanes* - the ego
included - and, if its lane ends, a standing virtual obstacle at the lane end (so it
slows down and waits there if it cannot merge). A vehicle occupies the lanes its box
overlaps plus the lane it is changing to (others see the indicator: a lane-changing
vehicle, the ego too, is a leader in both lanes).

Lane changes (MOBIL, :mod:`mobil`): every ``interval_s`` (staggered with the world's
seeded generator) a vehicle weighs its neighbour lanes; inside ``mandatory_merge_m`` of
its lane end it merges into the continuing lane as soon as it is safe, every step. No
discretionary change goes into a lane that ends within ``avoid_ending_lane_m``.

Zipper merging (:mod:`cormcts_ros.planner.zipper`): within ``zipper_distance_m`` of the end
of an ending lane, the vehicle directly behind a vehicle in it (the ego included) in the lane
it merges into brakes for it, at no more than ``zipper_yield_decel_mps2``, so it can merge;
one already too close to leave it ``mobil.min_gap_m`` that way drives on (a follower that
stopped beside a merger would wait for it for ever), and so does one that has stood for
``zipper_patience_s`` waiting for a merger that does not go (then the next one yields).

Non-reactive traffic (``WorldConfig.traffic_reacts_to_ego`` False): the ego occupies no
lane for the traffic, so nobody follows it, yields to it or weighs it in MOBIL; the
vehicles drive as they would without it.

Roles: the ``lead`` (the paper's interacting vehicle) keeps its set speed (IDM with
desired speed = initial speed) and never changes lanes; so do ``queue`` vehicles; a
``stalled`` vehicle stands for the whole episode. Vehicles that start in the
intersection's left-turn lane are turning: they stay in it and leave the world (turn)
when their front reaches the stop line. Vehicles do not take exit ramps (they drive on).
Traffic-traffic overlaps are not resolved; they are counted (``traffic_collisions``).

Lateral motion: ``lateral_speed_mps`` is each vehicle's d-dot over the last step (0 while
it keeps its lane), ``heading_rad`` its heading relative to the road, atan2(lateral
speed, speed) as for the ego (:func:`~.controller.heading_from_speeds_rad`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cormcts_ros.planner.road import Road
from cormcts_ros.planner.zipper import (
    can_open_gap,
    merge_targets,
    standing_time_s,
    zipper_leaders,
)
from cormcts_ros.worlds.scenario import VehicleSpec
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.controller import (
    PHASE_EPS,
    heading_from_speeds_rad,
    lateral_position_m,
)
from cormcts_ros.worlds.sim.idm import idm_accel, idm_accel_scalar
from cormcts_ros.worlds.sim.mobil import MobilInputs, mobil_accepts, mobil_incentive_mps2
from cormcts_ros.worlds.traffic_mix import KEEPS_LANE_ROLES, ROLE_STALLED

NO_LANE_CHANGE = -1.0  # lc_phase value of a vehicle that is not changing lanes
EGO_MERGER_ID = -1  # yield_to_id of a vehicle letting the ego in
NO_MERGER_ID = -2  # yield_to_id of a vehicle letting nobody in


@dataclass(frozen=True)
class Body:
    """A vehicle as an obstacle: station, lateral position, speed, size, reference lane."""

    s_m: float
    d_m: float
    speed_mps: float
    length_m: float
    width_m: float
    lane: int  # the lane it drives in, or is changing to


def box_lane_occupancy(road: Road, d_m: np.ndarray, width_m: np.ndarray) -> np.ndarray:
    """(n, lanes) bool: which lanes each box overlaps laterally (touching is not overlapping)."""
    centers = road.lane_centers_d_m()
    half_lane = 0.5 * np.array([lane.width_m for lane in road.lanes])
    return np.abs(d_m[:, None] - centers[None, :]) < half_lane[None, :] + 0.5 * width_m[:, None]


def overlapping_pairs(
    ids: np.ndarray, s_m: np.ndarray, d_m: np.ndarray, length_m: np.ndarray, width_m: np.ndarray
) -> set[tuple[int, int]]:
    """The (id, id) pairs of vehicles whose boxes overlap in road coordinates."""
    if len(ids) < 2:
        return set()
    ds = np.abs(s_m[:, None] - s_m[None, :])
    dd = np.abs(d_m[:, None] - d_m[None, :])
    overlap = (ds < 0.5 * (length_m[:, None] + length_m[None, :])) & (
        dd < 0.5 * (width_m[:, None] + width_m[None, :])
    )
    return {(int(ids[a]), int(ids[b])) for a, b in zip(*np.nonzero(np.triu(overlap, 1)))}


class Traffic:
    """All vehicles except the ego."""

    def __init__(
        self,
        road: Road,
        vehicles: tuple[VehicleSpec, ...],
        config: WorldConfig,
        rng: np.random.Generator,
    ) -> None:
        self.road = road
        self.config = config
        n = len(vehicles)
        self.ids = np.array([v.vehicle_id for v in vehicles], dtype=np.int64)
        self.s_m = np.array([v.s_m for v in vehicles], dtype=float)
        self.lane = np.array([v.lane for v in vehicles], dtype=np.int64)
        self.d_m = np.array([road.lane_center_d_m(v.lane) for v in vehicles], dtype=float)
        self.speed_mps = np.array([max(v.speed_mps, 0.0) for v in vehicles], dtype=float)
        self.accel_mps2 = np.zeros(n)
        self.lateral_speed_mps = np.zeros(n)  # [m/s] d-dot over the last step
        self.length_m = np.array([v.length_m for v in vehicles], dtype=float)
        self.width_m = np.array([v.width_m for v in vehicles], dtype=float)
        self.desired_mps = np.maximum(
            [
                v.speed_mps if v.desired_speed_mps is None else v.desired_speed_mps
                for v in vehicles
            ],
            0.1,
        )
        # the lead, queued and stalled vehicles keep their lane; stalled ones stand
        self.is_lead = np.array([v.role in KEEPS_LANE_ROLES for v in vehicles], dtype=bool)
        self.stalled = np.array([v.role == ROLE_STALLED for v in vehicles], dtype=bool)
        turn_lane = road.intersection.left_turn_lane if road.intersection is not None else -1
        self.turning = self.lane == turn_lane
        self.can_change = ~self.is_lead & ~self.turning
        self.lc_from_d_m = self.d_m.copy()
        self.lc_to_d_m = self.d_m.copy()
        self.lc_phase = np.full(n, NO_LANE_CHANGE)
        interval = config.mobil.interval_s
        self.next_mobil_s = rng.uniform(0.0, interval, size=n) if n else np.zeros(0)
        self.last_change_end_s = np.full(n, -math.inf)
        self.lane_changes = 0
        self.traffic_collisions = 0
        self._colliding_pairs: set[tuple[int, int]] = set()
        self._lane_ends = np.array([lane.end_s_m for lane in road.lanes])
        # zipper merging: how long each vehicle has stood letting its merger in, and whom
        self.yield_to_id = np.full(n, NO_MERGER_ID, dtype=np.int64)
        self.yield_standing_s = np.zeros(n)

    def __len__(self) -> int:
        return int(self.s_m.shape[0])

    @property
    def heading_rad(self) -> np.ndarray:
        """Headings relative to the road [rad], from the lateral and longitudinal speeds."""
        return heading_from_speeds_rad(self.lateral_speed_mps, self.speed_mps)

    def index_of(self, vehicle_id: int) -> int | None:
        hits = np.flatnonzero(self.ids == vehicle_id)
        return int(hits[0]) if hits.size else None

    # --- geometry shared by IDM and MOBIL -----------------------------------------------

    def _combined(self, ego: Body) -> dict[str, np.ndarray]:
        """Ego (index 0) and traffic (1..n) as obstacle arrays, with lane occupancy (the ego
        in no lane and no lane's merger when the traffic does not react to it)."""
        reacts = self.config.traffic_reacts_to_ego
        s = np.concatenate(([ego.s_m], self.s_m))
        d = np.concatenate(([ego.d_m], self.d_m))
        v = np.concatenate(([ego.speed_mps], self.speed_mps))
        length = np.concatenate(([ego.length_m], self.length_m))
        width = np.concatenate(([ego.width_m], self.width_m))
        lanes = np.concatenate(([ego.lane if reacts else -1], self.lane))
        occ = box_lane_occupancy(self.road, d, width)
        valid = (lanes >= 0) & (lanes < self.road.lane_count)
        occ[np.flatnonzero(valid), lanes[valid]] = True
        if not reacts:
            occ[0, :] = False
        return {
            "s": s,
            "d": d,
            "v": v,
            "length": length,
            "width": width,
            "lane": lanes,
            "occ": occ,
        }

    @staticmethod
    def _neighbours(
        world: dict[str, np.ndarray], lane: int, s_m: float, exclude: int
    ) -> tuple[int, int]:
        """(leader, follower) indices in ``lane`` around station ``s_m``; -1 when none."""
        occupies = world["occ"][:, lane].copy()
        occupies[exclude] = False
        s = world["s"]
        ahead = np.flatnonzero(occupies & (s > s_m))
        behind = np.flatnonzero(occupies & (s <= s_m))
        leader = int(ahead[np.argmin(s[ahead])]) if ahead.size else -1
        follower = int(behind[np.argmax(s[behind])]) if behind.size else -1
        return leader, follower

    @staticmethod
    def _gap_m(world: dict[str, np.ndarray], rear: int, front: int) -> float:
        return float(
            world["s"][front]
            - world["s"][rear]
            - 0.5 * (world["length"][front] + world["length"][rear])
        )

    def _lane_end_gap_m(self, lane: int, s_m: float, length_m: float, turning: bool) -> float:
        """Gap to the end of ``lane`` (inf if it does not end, or a turning vehicle's turn
        lane)."""
        end = self._lane_ends[lane]
        if not math.isfinite(end) or (
            turning
            and self.road.intersection is not None
            and lane == self.road.intersection.left_turn_lane
        ):
            return math.inf
        return end - s_m - 0.5 * length_m

    # --- IDM ----------------------------------------------------------------------------

    def _leaders(self, world: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """(gap, leader speed) of each traffic vehicle's nearest leader in its lanes (inf if
        none)."""
        n = len(self)
        occ = world["occ"]
        shared = (occ[1:].astype(np.int8) @ occ.T.astype(np.int8)) > 0  # (n, n + 1)
        ds = world["s"][None, :] - self.s_m[:, None]
        ahead = shared & (ds > 0.0)
        ahead[np.arange(n), np.arange(n) + 1] = False  # not oneself
        ds_ahead = np.where(ahead, ds, math.inf)
        j = np.argmin(ds_ahead, axis=1) if n else np.zeros(0, dtype=np.int64)
        has = np.isfinite(ds_ahead[np.arange(n), j]) if n else np.zeros(0, dtype=bool)
        gap = np.where(
            has, ds_ahead[np.arange(n), j] - 0.5 * (self.length_m + world["length"][j]), math.inf
        )
        return gap, np.where(has, world["v"][j], 0.0)

    def _idm_accelerations(self, world: dict[str, np.ndarray]) -> np.ndarray:
        params = self.config.idm
        gap, v_lead = self._leaders(world)
        accel = idm_accel(self.speed_mps, self.desired_mps, gap, v_lead, params)
        end_gap = np.array(
            [
                self._lane_end_gap_m(int(lane), s, length, bool(turn))
                for lane, s, length, turn in zip(self.lane, self.s_m, self.length_m, self.turning)
            ]
        )
        has_end = np.isfinite(end_gap)
        if has_end.any():
            at_end = idm_accel(
                self.speed_mps[has_end], self.desired_mps[has_end], end_gap[has_end], 0.0, params
            )
            accel[has_end] = np.minimum(accel[has_end], at_end)
        return self._let_in(world, accel)

    def _let_in(self, world: dict[str, np.ndarray], accel: np.ndarray) -> np.ndarray:
        """``accel`` with zipper merging (:mod:`cormcts_ros.planner.zipper`): the vehicle
        behind a vehicle that has to merge into its lane (the ego too) brakes for it, at no
        more than ``zipper_yield_decel_mps2``."""
        c = self.config
        targets = merge_targets(self.road, world["s"], world["lane"], c.zipper_distance_m)
        if not (targets >= 0).any():
            return accel
        can_yield = np.concatenate(([False], (self.lc_phase == NO_LANE_CHANGE) & ~self.stalled))
        leaders = zipper_leaders(world["s"], world["lane"], targets, can_yield)
        for f in np.flatnonzero(leaders >= 0):
            m, i = int(leaders[f]), int(f) - 1
            if not self._still_patient(i, EGO_MERGER_ID if m == 0 else int(self.ids[m - 1])):
                continue  # it has waited long enough for a merger that does not go: it drives on
            gap_m = self._gap_m(world, int(f), m)
            if not can_open_gap(
                gap_m,
                float(self.speed_mps[i]) - float(world["v"][m]),
                c.mobil.min_gap_m,
                c.zipper_yield_decel_mps2,
            ):
                continue  # too close to make room braking gently: it drives on, the next yields
            braking = idm_accel_scalar(
                float(self.speed_mps[i]),
                float(self.desired_mps[i]),
                gap_m,
                float(world["v"][m]),
                c.idm,
            )
            accel[i] = min(accel[i], max(braking, -c.zipper_yield_decel_mps2))
        return accel

    def _still_patient(self, i: int, merger_id: int) -> bool:
        """Whether vehicle ``i`` still lets ``merger_id`` in: it stands waiting for one merger
        for at most ``zipper_patience_s`` (counted per world step, ``dt_s``)."""
        if self.yield_to_id[i] != merger_id:
            self.yield_to_id[i], self.yield_standing_s[i] = merger_id, 0.0
        else:
            self.yield_standing_s[i] = standing_time_s(
                float(self.yield_standing_s[i]), float(self.speed_mps[i]), self.config.dt_s
            )
        return self.yield_standing_s[i] <= self.config.zipper_patience_s

    # --- MOBIL --------------------------------------------------------------------------

    def _follower_accel(
        self, world: dict[str, np.ndarray], index: int, leader: int, ego_desired_mps: float
    ) -> float:
        """IDM acceleration of combined vehicle ``index`` behind combined ``leader`` (-1: free
        road)."""
        params = self.config.idm
        desired = ego_desired_mps if index == 0 else float(self.desired_mps[index - 1])
        v = float(world["v"][index])
        if leader < 0:
            gap, v_lead = math.inf, 0.0
        else:
            gap, v_lead = self._gap_m(world, index, leader), float(world["v"][leader])
        return idm_accel_scalar(v, desired, gap, v_lead, params)

    def _candidate_lanes(self, i: int, time_s: float) -> tuple[list[int], bool]:
        """Lanes vehicle ``i`` may change to now, and whether the change is mandatory."""
        mobil = self.config.mobil
        lane, s = int(self.lane[i]), float(self.s_m[i])
        end_gap = self._lane_end_gap_m(lane, s, float(self.length_m[i]), bool(self.turning[i]))
        if end_gap < mobil.mandatory_merge_m:
            target = self.road.continuing_lane_toward(lane, s)
            return ([target] if target is not None else []), True
        if time_s < self.next_mobil_s[i] or time_s < self.last_change_end_s[i] + mobil.cooldown_s:
            return [], False
        self.next_mobil_s[i] = time_s + mobil.interval_s
        lanes = []
        for target in (lane - 1, lane + 1):
            if not (
                self.road.lane_exists(target, s - 0.5 * self.length_m[i])
                and self.road.lane_exists(target, s + 0.5 * self.length_m[i])
            ):
                continue
            if (
                self._lane_end_gap_m(target, s, float(self.length_m[i]), False)
                < mobil.avoid_ending_lane_m
            ):
                continue
            lanes.append(target)
        return lanes, False

    def _consider_change(
        self, world: dict[str, np.ndarray], i: int, accel_now: float, time_s: float
    ) -> int | None:
        """The lane vehicle ``i`` changes to now (MOBIL), or None."""
        if not self.can_change[i] or self.lc_phase[i] != NO_LANE_CHANGE:
            return None
        targets, mandatory = self._candidate_lanes(i, time_s)
        if not targets:
            return None
        c = i + 1  # index in the combined arrays
        mobil = self.config.mobil
        lane = int(self.lane[i])
        old_leader, old_follower = self._neighbours(world, lane, float(self.s_m[i]), c)
        best, best_incentive = None, -math.inf
        for target in targets:
            inputs = self._mobil_inputs(world, i, target, accel_now, old_leader, old_follower)
            if inputs is None:
                continue
            to_right = target < lane
            if mobil_accepts(inputs, to_right, mandatory, mobil):
                incentive = mobil_incentive_mps2(inputs, to_right, mobil)
                if incentive > best_incentive:
                    best, best_incentive = target, incentive
        return best

    def _mobil_inputs(
        self,
        world: dict[str, np.ndarray],
        i: int,
        target: int,
        accel_now: float,
        old_leader: int,
        old_follower: int,
    ) -> MobilInputs | None:
        """MOBIL's accelerations for vehicle ``i`` moving to ``target``; None if the gap is too
        short."""
        c = i + 1
        s = float(self.s_m[i])
        new_leader, new_follower = self._neighbours(world, target, s, c)
        min_gap = self.config.mobil.min_gap_m
        if new_leader >= 0 and self._gap_m(world, c, new_leader) < min_gap:
            return None
        if new_follower >= 0 and self._gap_m(world, new_follower, c) < min_gap:
            return None
        limit = self.road.speed_limit_mps(target)
        own_after = self._follower_accel(world, c, new_leader, limit)
        end_gap = self._lane_end_gap_m(target, s, float(self.length_m[i]), bool(self.turning[i]))
        if math.isfinite(end_gap):
            own_after = min(
                own_after,
                idm_accel_scalar(
                    float(self.speed_mps[i]),
                    float(self.desired_mps[i]),
                    end_gap,
                    0.0,
                    self.config.idm,
                ),
            )
        n_now = n_after = o_now = o_after = 0.0
        if new_follower >= 0:
            n_now = self._follower_accel(world, new_follower, new_leader, limit)
            n_after = self._follower_accel(world, new_follower, c, limit)
        if old_follower >= 0:
            lane_limit = self.road.speed_limit_mps(int(self.lane[i]))
            o_now = self._follower_accel(world, old_follower, c, lane_limit)
            o_after = self._follower_accel(world, old_follower, old_leader, lane_limit)
        return MobilInputs(accel_now, own_after, n_now, n_after, o_now, o_after)

    def _start_change(self, i: int, target: int) -> None:
        self.lc_from_d_m[i] = self.d_m[i]
        self.lc_to_d_m[i] = self.road.lane_center_d_m(target)
        self.lc_phase[i] = 0.0
        self.lane[i] = target
        self.lane_changes += 1

    # --- the step -----------------------------------------------------------------------

    def step(self, time_s: float, dt_s: float, ego: Body) -> None:
        """Advance all vehicles by ``dt_s`` (accelerations from the state at ``time_s``)."""
        if len(self) == 0:
            return
        world = self._combined(ego)
        accel = np.where(self.stalled, 0.0, self._idm_accelerations(world))
        for i in range(len(self)):
            target = self._consider_change(world, i, float(accel[i]), time_s)
            if target is not None:
                self._start_change(i, target)
                world["occ"][i + 1, target] = True  # later vehicles this step see the indicator
        self.accel_mps2 = accel
        v_next = np.maximum(self.speed_mps + accel * dt_s, 0.0)
        self.s_m = self.s_m + 0.5 * (self.speed_mps + v_next) * dt_s
        self.speed_mps = v_next
        self._step_lateral(time_s + dt_s, dt_s)
        self._remove_turned()
        self._count_collisions()

    def _step_lateral(self, time_s: float, dt_s: float) -> None:
        self.lateral_speed_mps = np.zeros(len(self))
        changing = np.flatnonzero(self.lc_phase != NO_LANE_CHANGE)
        if changing.size == 0:
            return
        d_before_m = self.d_m[changing]
        lat_min = self.config.controller.lateral_min_speed_mps
        duration = self.config.mobil.lane_change_duration_s
        progress = np.minimum(1.0, self.speed_mps[changing] / lat_min) * dt_s / duration
        phase = np.minimum(1.0, self.lc_phase[changing] + progress)
        phase[phase > 1.0 - PHASE_EPS] = 1.0
        for k, i in enumerate(changing):
            self.d_m[i] = lateral_position_m(
                float(self.lc_from_d_m[i]), float(self.lc_to_d_m[i]), float(phase[k])
            )
        self.lateral_speed_mps[changing] = (self.d_m[changing] - d_before_m) / dt_s
        done = phase >= 1.0
        self.lc_phase[changing] = np.where(done, NO_LANE_CHANGE, phase)
        self.last_change_end_s[changing[done]] = time_s

    def _remove_turned(self) -> None:
        inter = self.road.intersection
        if inter is None or not self.turning.any():
            return
        turned = self.turning & (self.s_m + 0.5 * self.length_m >= inter.stop_line_s_m)
        if turned.any():
            self._keep(~turned)

    def remove(self, vehicle_id: int) -> None:
        """Take a vehicle out of the world."""
        self._keep(self.ids != vehicle_id)

    def _keep(self, mask: np.ndarray) -> None:
        for name in (
            "ids",
            "s_m",
            "lane",
            "d_m",
            "speed_mps",
            "accel_mps2",
            "lateral_speed_mps",
            "length_m",
            "width_m",
            "desired_mps",
            "is_lead",
            "stalled",
            "turning",
            "can_change",
            "lc_from_d_m",
            "lc_to_d_m",
            "lc_phase",
            "next_mobil_s",
            "last_change_end_s",
            "yield_to_id",
            "yield_standing_s",
        ):
            setattr(self, name, getattr(self, name)[mask])

    def _count_collisions(self) -> None:
        """Count new overlapping pairs of traffic vehicles (a diagnostic of the traffic model)."""
        pairs = overlapping_pairs(self.ids, self.s_m, self.d_m, self.length_m, self.width_m)
        self.traffic_collisions += len(pairs - self._colliding_pairs)
        self._colliding_pairs = pairs
