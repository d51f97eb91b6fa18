"""The classic reference driver: IDM for speed, MOBIL for lanes, behind the planner interface.

``IdmMobilPlanner.plan(scene, time_budget_s) -> Decision`` (name ``idm_mobil``) sees only
the Scene, like the COR planners. Rules, in order:

1. A lane change in progress (ego off its lane centre) is finished: keep lane.
2. Mission lane (exit / left turn) within ``mission_lookahead_m``: in it, stay; not in
   it, change toward it as soon as MOBIL's safety criterion allows, and otherwise wait
   for a gap (IDM toward a standing point at the end of the mission window).
3. Own lane ends within ``mandatory_merge_m``: merge into the continuing lane when safe;
   meanwhile IDM toward a standing point at the lane end.
4. Otherwise discretionary MOBIL over the neighbour lanes (politeness, threshold,
   keep-right bias), never into a lane that ends within ``avoid_ending_lane_m``.

The IDM acceleration (desired speed = the lane's limit) is mapped to a keep-lane
maneuver by thresholds with hysteresis (the driver remembers its last keep-lane choice:
use one instance per episode). The driver knows the road (lane ends, exits) but assumes every
other vehicle drives at the lane's limit when it weighs their accelerations.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from cormcts_ros.planner.decision import Decision
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS, Maneuver
from cormcts_ros.planner.scene import MissionKind, Scene
from cormcts_ros.worlds.policies import rule_decision
from cormcts_ros.worlds.sim.config import IdmParams, MobilParams
from cormcts_ros.worlds.sim.idm import idm_accel_scalar
from cormcts_ros.worlds.sim.mobil import (
    MobilInputs,
    mobil_accepts,
    mobil_incentive_mps2,
    mobil_safe,
)
from cormcts_ros.worlds.sim.traffic import box_lane_occupancy

NAME = "idm_mobil"


@dataclass(frozen=True)
class IdmMobilConfig:
    """Parameters of the reference driver (a careful human-like driver)."""

    idm: IdmParams = field(
        default_factory=lambda: IdmParams(
            time_headway_s=1.5,
            min_gap_m=2.0,
            max_accel_mps2=1.0,
            comfort_decel_mps2=1.5,
            max_decel_mps2=3.0,
        )
    )
    mobil: MobilParams = field(
        default_factory=lambda: MobilParams(
            politeness=0.2,
            threshold_mps2=0.2,
            safe_decel_mps2=2.0,
            keep_right_bias_mps2=0.2,
            min_gap_m=2.0,
        )
    )
    ego_length_m: float = 4.5  # [m]
    ego_width_m: float = 1.8  # [m]
    # [m] off the lane centre by more than this = changing lanes
    lane_change_offset_m: float = 0.25
    # [m] the mission lane binds within this of the window's end
    mission_lookahead_m: float = 400.0
    mandatory_merge_m: float = 200.0  # [m] an ending lane is left within this of its end
    avoid_ending_lane_m: float = 250.0  # [m] no change into a lane that ends within this
    accelerate_above_mps2: float = 0.3  # [m/s^2] IDM above this -> KEEP_LANE_ACCELERATE
    decelerate_below_mps2: float = -0.5  # [m/s^2] IDM below this -> KEEP_LANE_DECELERATE
    stop_below_mps2: float = -2.0  # [m/s^2] IDM below this -> STOP
    # [m/s^2] a keep-lane choice is kept until IDM leaves its band by this
    hysteresis_mps2: float = 0.3


class IdmMobilPlanner:
    """Rule-based IDM + MOBIL driver with the planner interface."""

    name = NAME

    def __init__(self, config: IdmMobilConfig | None = None) -> None:
        self.config = config or IdmMobilConfig()
        # for the hysteresis (one planner per episode)
        self._last_keep_lane: Maneuver | None = None

    def plan(
        self, scene: Scene, time_budget_s: float | None = None, now_s: float | None = None
    ) -> Decision:
        """Decide from the scene (``time_budget_s`` is unused: the rules take microseconds)."""
        start = time.perf_counter()
        view = _SceneView(scene, self.config)
        maneuver, reason = self._decide(view)
        return rule_decision(
            maneuver, self.name, time.perf_counter() - start, reason, view.feasible()
        )

    # --- rules --------------------------------------------------------------------------

    def _decide(self, view: "_SceneView") -> tuple[Maneuver, str]:
        c = self.config
        lane = view.lane
        if view.changing:
            return self._keep_lane(view, math.inf), "finishing the lane change"
        mission = view.scene.mission
        if (
            mission.kind is not MissionKind.DRIVE_ON
            and mission.target_lane is not None
            and mission.close_s_m - view.ego.s_m <= c.mission_lookahead_m
        ):
            if lane == mission.target_lane:
                return self._keep_lane(view, view.lane_end_gap_m(lane)), "in the mission lane"
            target = lane + (1 if mission.target_lane > lane else -1)
            if view.change_inputs(target, mandatory=True) is not None:
                return _change(target - lane), "mandatory change toward the mission lane"
            stop_gap = mission.close_s_m - view.ego.s_m - 0.5 * c.ego_length_m
            return self._keep_lane(
                view, min(stop_gap, view.lane_end_gap_m(lane))
            ), "waiting for a gap (mission)"
        end_gap = view.lane_end_gap_m(lane)
        if end_gap < c.mandatory_merge_m:
            target = view.scene.road.continuing_lane_toward(lane, view.ego.s_m)
            if target is not None and view.change_inputs(target, mandatory=True) is not None:
                return _change(target - lane), "merging: own lane ends"
            return self._keep_lane(view, end_gap), "waiting for a gap (lane end)"
        best = self._discretionary(view)
        if best is not None:
            return _change(best - lane), "MOBIL: the neighbour lane is better"
        return self._keep_lane(view, end_gap), "keep lane"

    def _discretionary(self, view: "_SceneView") -> int | None:
        c = self.config
        best, best_incentive = None, -math.inf
        for target in (view.lane - 1, view.lane + 1):
            if not view.lane_usable(target) or view.lane_end_gap_m(target) < c.avoid_ending_lane_m:
                continue
            inputs = view.change_inputs(target, mandatory=False)
            if inputs is None:
                continue
            to_right = target < view.lane
            if mobil_accepts(inputs, to_right, False, c.mobil):
                incentive = mobil_incentive_mps2(inputs, to_right, c.mobil)
                if incentive > best_incentive:
                    best, best_incentive = target, incentive
        return best

    def _keep_lane(self, view: "_SceneView", stop_gap_m: float) -> Maneuver:
        """Map IDM (leader and a standing point ``stop_gap_m`` ahead) to a keep-lane maneuver.

        Thresholds with hysteresis: the previous keep-lane maneuver is kept while the IDM
        acceleration stays inside its band widened by ``hysteresis_mps2`` (STOP is never delayed).
        """
        c = self.config
        accel = view.own_accel(view.lane, view.leader(view.lane), stop_gap_m)
        v, limit = view.ego.speed_mps, view.scene.road.speed_limit_mps(view.lane)
        if v < 0.1 and accel <= 0.0:
            return self._remember(Maneuver.KEEP_LANE_SAME_SPEED)
        if accel <= c.stop_below_mps2:
            return self._remember(Maneuver.STOP)
        h = c.hysteresis_mps2
        bands = {  # (lower, upper) IDM acceleration of each maneuver, before widening
            Maneuver.STOP: (-math.inf, c.stop_below_mps2),
            Maneuver.KEEP_LANE_DECELERATE: (c.stop_below_mps2, c.decelerate_below_mps2),
            Maneuver.KEEP_LANE_SAME_SPEED: (c.decelerate_below_mps2, c.accelerate_above_mps2),
            Maneuver.KEEP_LANE_ACCELERATE: (c.accelerate_above_mps2, math.inf),
        }
        previous = self._last_keep_lane
        if (
            previous in bands
            and bands[previous][0] - h < accel < bands[previous][1] + h
            and not (previous is Maneuver.KEEP_LANE_ACCELERATE and v >= limit - 0.1)
        ):
            return self._remember(previous)
        if accel <= c.decelerate_below_mps2:
            return self._remember(Maneuver.KEEP_LANE_DECELERATE)
        if accel >= c.accelerate_above_mps2 and v < limit - 0.1:
            return self._remember(Maneuver.KEEP_LANE_ACCELERATE)
        return self._remember(Maneuver.KEEP_LANE_SAME_SPEED)

    def _remember(self, maneuver: Maneuver) -> Maneuver:
        self._last_keep_lane = maneuver
        return maneuver


def _change(offset: int) -> Maneuver:
    return Maneuver.CHANGE_LANE_LEFT if offset > 0 else Maneuver.CHANGE_LANE_RIGHT


class _SceneView:
    """Lane occupancy, leaders and followers of one scene, from the ego's point of view."""

    def __init__(self, scene: Scene, config: IdmMobilConfig) -> None:
        self.scene = scene
        self.config = config
        self.ego = scene.ego
        road = scene.road
        self.lane = road.lane_at_d(scene.ego.d_m)
        self.changing = (
            abs(scene.ego.d_m - road.lane_center_d_m(self.lane)) > config.lane_change_offset_m
        )
        a = scene.agents
        finite = np.isfinite(a.s_m) & np.isfinite(a.d_m) & np.isfinite(a.speed_mps)
        self.s = a.s_m[finite]
        self.v = np.maximum(a.speed_mps[finite], 0.0)
        self.length = a.length_m[finite]
        self.occ = (
            box_lane_occupancy(road, a.d_m[finite], a.width_m[finite])
            if self.s.size
            else np.zeros((0, road.lane_count), dtype=bool)
        )

    def lane_usable(self, lane: int) -> bool:
        half = 0.5 * self.config.ego_length_m
        road = self.scene.road
        return road.lane_exists(lane, self.ego.s_m - half) and road.lane_exists(
            lane, self.ego.s_m + half
        )

    def feasible(self) -> frozenset[Maneuver]:
        allowed = {m for m in ALL_MANEUVERS if not m.is_lane_change}
        for m in (Maneuver.CHANGE_LANE_LEFT, Maneuver.CHANGE_LANE_RIGHT):
            if self.lane_usable(self.lane + m.lane_offset):
                allowed.add(m)
        return frozenset(allowed)

    def lane_end_gap_m(self, lane: int) -> float:
        road, mission = self.scene.road, self.scene.mission
        end = road.lane_end_s_m(lane) if 0 <= lane < road.lane_count else -math.inf
        if not math.isfinite(end) or (
            mission.kind is MissionKind.TURN_LEFT and lane == mission.target_lane
        ):
            return math.inf
        return end - self.ego.s_m - 0.5 * self.config.ego_length_m

    def leader(self, lane: int) -> int:
        ahead = (
            np.flatnonzero(self.occ[:, lane] & (self.s > self.ego.s_m))
            if self.s.size
            else np.zeros(0, int)
        )
        return int(ahead[np.argmin(self.s[ahead])]) if ahead.size else -1

    def follower(self, lane: int) -> int:
        behind = (
            np.flatnonzero(self.occ[:, lane] & (self.s <= self.ego.s_m))
            if self.s.size
            else np.zeros(0, int)
        )
        return int(behind[np.argmax(self.s[behind])]) if behind.size else -1

    def _gap_behind_ego_m(self, j: int) -> float:
        return float(self.ego.s_m - self.s[j] - 0.5 * (self.length[j] + self.config.ego_length_m))

    def _gap_ahead_of_ego_m(self, j: int) -> float:
        return float(self.s[j] - self.ego.s_m - 0.5 * (self.length[j] + self.config.ego_length_m))

    def own_accel(self, lane: int, leader: int, stop_gap_m: float = math.inf) -> float:
        """The ego's IDM acceleration in ``lane`` behind ``leader`` and a standing point."""
        idm, limit = self.config.idm, self.scene.road.speed_limit_mps(lane)
        gap = self._gap_ahead_of_ego_m(leader) if leader >= 0 else math.inf
        v_lead = float(self.v[leader]) if leader >= 0 else 0.0
        accel = idm_accel_scalar(self.ego.speed_mps, limit, gap, v_lead, idm)
        if math.isfinite(stop_gap_m):
            accel = min(accel, idm_accel_scalar(self.ego.speed_mps, limit, stop_gap_m, 0.0, idm))
        return accel

    def _other_accel(self, j: int, gap_m: float, leader_speed_mps: float, lane: int) -> float:
        limit = self.scene.road.speed_limit_mps(lane)
        return idm_accel_scalar(float(self.v[j]), limit, gap_m, leader_speed_mps, self.config.idm)

    def _accel_behind_agent(self, j: int, leader: int, lane: int) -> float:
        """Agent ``j``'s IDM acceleration in ``lane`` behind agent ``leader`` (-1: free road)."""
        if leader < 0:
            return self._other_accel(j, math.inf, 0.0, lane)
        gap_m = float(self.s[leader] - self.s[j] - 0.5 * (self.length[leader] + self.length[j]))
        return self._other_accel(j, gap_m, float(self.v[leader]), lane)

    def change_inputs(self, target: int, mandatory: bool) -> MobilInputs | None:
        """MOBIL's accelerations for changing to ``target``; None if not possible or unsafe."""
        if not self.lane_usable(target):
            return None
        c = self.config
        new_leader, new_follower = self.leader(target), self.follower(target)
        if new_leader >= 0 and self._gap_ahead_of_ego_m(new_leader) < c.mobil.min_gap_m:
            return None
        if new_follower >= 0 and self._gap_behind_ego_m(new_follower) < c.mobil.min_gap_m:
            return None
        own_now = self.own_accel(self.lane, self.leader(self.lane), self.lane_end_gap_m(self.lane))
        own_after = self.own_accel(target, new_leader, self.lane_end_gap_m(target))
        n_now = n_after = o_now = o_after = 0.0
        if new_follower >= 0:
            n_now = self._accel_behind_agent(new_follower, new_leader, target)
            n_after = self._other_accel(
                new_follower, self._gap_behind_ego_m(new_follower), self.ego.speed_mps, target
            )
        old_follower = self.follower(self.lane)
        if old_follower >= 0 and not mandatory:
            old_leader = self.leader(self.lane)
            o_now = self._other_accel(
                old_follower, self._gap_behind_ego_m(old_follower), self.ego.speed_mps, self.lane
            )
            o_after = self._accel_behind_agent(old_follower, old_leader, self.lane)
        inputs = MobilInputs(own_now, own_after, n_now, n_after, o_now, o_after)
        if mandatory and not mobil_safe(inputs, c.mobil):
            return None
        return inputs
