"""Simulation step shared by the tree search and the baseline.

``StepEvaluator`` is built once per plan from the scene: it selects and predicts the
agents (:mod:`prediction`) and precomputes per-agent constants. ``step`` then predicts
the ego under one maneuver from a given state and time, checks the outcome against the
agents and the road, and scores the reached state with COR-MP (:mod:`profit`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from .config import PlannerConfig
from .maneuvers import Maneuver, bounded_motion, bounded_position_m, lateral_profile
from .prediction import AgentForecast, select_agents
from .profit import (
    ResourceLevels,
    apriori_lane_level,
    comfort_level,
    energy_level,
    lane_change_distance_m,
    lane_potential_speed_mps,
    objective_level,
    profit_value,
    safety_level,
    specific_traction_power_w_per_kg,
    speed_level,
)
from .road import Road
from .scene import MissionKind, Scene

STANDSTILL_MPS = 0.1  # [m/s] below this the ego counts as standing


class Outcome(enum.Enum):
    """How a simulated step ends."""

    RUNNING = "running"
    COLLISION = "collision"
    OFF_ROAD = "off_road"  # drove past a lane end or off the road edge
    MISSION_FAILED = "mission_failed"  # passed the exit / stop line in the wrong lane
    MISSION_DONE = "mission_done"  # reached the mission window in the target lane

    @property
    def terminal(self) -> bool:
        return self is not Outcome.RUNNING

    @property
    def failure(self) -> bool:
        return self in (Outcome.COLLISION, Outcome.OFF_ROAD, Outcome.MISSION_FAILED)


@dataclass(frozen=True, slots=True)
class EgoNodeState:
    """The ego at a node boundary: road coordinates, lane, speed, time index."""

    s_m: float
    d_m: float
    lane: int
    speed_mps: float
    accel_mps2: float
    sample: int  # index on the global sample grid (time = sample * dt)


@dataclass(frozen=True, slots=True)
class StepResult:
    """Result of one simulated maneuver step."""

    state: EgoNodeState
    value: float  # COR-MP profit v in [0, 1]; 0 for failures
    levels: ResourceLevels
    outcome: Outcome


_ZERO_LEVELS = ResourceLevels(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class StepEvaluator:
    """Per-plan context: predicted agents and constants for fast step evaluation."""

    def __init__(self, scene: Scene, config: PlannerConfig) -> None:
        self.scene = scene
        self.road: Road = scene.road
        self.config = config
        m = config.maneuver
        self.dt_s = m.sample_dt_s
        self.agents = select_agents(scene.agents, scene.ego, config.prediction)
        self.forecast = AgentForecast(self.agents, self.road, config.prediction, self.dt_s)
        ego_len, ego_w = config.vehicle.length_m, config.vehicle.width_m
        self.ego_half_length_m = 0.5 * ego_len
        self.half_length_sum_m = 0.5 * (self.agents.length_m + ego_len)
        self.half_width_sum_m = 0.5 * (self.agents.width_m + ego_w)
        self.corridor_m = self.half_width_sum_m + config.profit.lateral_margin_m
        self.agent_d_m = self.agents.d_m
        self._times_cache: dict[int, np.ndarray] = {}
        self._lane_ends = np.array([lane.end_s_m for lane in self.road.lanes])
        self._lane_starts = np.array([lane.start_s_m for lane in self.road.lanes])
        self._centers = self.road.lane_centers_d_m()

    # --- helpers ------------------------------------------------------------------------

    def root_state(self) -> EgoNodeState:
        ego = self.scene.ego
        return EgoNodeState(ego.s_m, ego.d_m, self.road.lane_at_d(ego.d_m), max(ego.speed_mps, 0.0),
                            ego.accel_mps2, 0)

    def times(self, samples: int) -> np.ndarray:
        """Sample times 1*dt .. samples*dt relative to the start of a step."""
        times = self._times_cache.get(samples)
        if times is None:
            times = self.dt_s * np.arange(1, samples + 1, dtype=float)
            self._times_cache[samples] = times
        return times

    def target_lane(self, lane: int, maneuver: Maneuver) -> int:
        return lane + maneuver.lane_offset

    def lane_center_or_outside(self, lane: int) -> float:
        """Centre of ``lane``; for a lane off the road, one lane width beyond the edge."""
        if 0 <= lane < self.road.lane_count:
            return float(self._centers[lane])
        if lane < 0:
            return float(self._centers[0]) - self.road.lanes[0].width_m * (-lane)
        return float(self._centers[-1]) + self.road.lanes[-1].width_m * (lane - self.road.lane_count + 1)

    def preferred_lane(self, s_m: float) -> int:
        """The a-priori lane: the mission's lane when near it, else the rightmost lane at s."""
        mission = self.scene.mission
        if (mission.kind is not MissionKind.DRIVE_ON and mission.target_lane is not None
                and mission.close_s_m - s_m <= self.config.profit.apriori_lookahead_m):
            return mission.target_lane
        for lane in range(self.road.lane_count):
            if self.road.lane_exists(lane, s_m):
                return lane
        return 0

    def longitudinal_command(self, maneuver: Maneuver, lane: int) -> tuple[float, float]:
        """(acceleration, speed bound) of a maneuver in ``lane``."""
        m = self.config.maneuver
        limit = self.road.speed_limit_mps(lane)
        if maneuver is Maneuver.KEEP_LANE_ACCELERATE:
            return m.accel_mps2, limit
        if maneuver is Maneuver.KEEP_LANE_DECELERATE:
            return -m.decel_mps2, 0.0
        if maneuver is Maneuver.STOP:
            return -m.stop_decel_mps2, 0.0
        if maneuver.is_lane_change:
            return m.lane_change_accel_mps2, limit
        return 0.0, limit

    # --- the step -----------------------------------------------------------------------

    def step(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> StepResult:
        """Simulate ``maneuver`` from ``state`` for ``samples`` samples and score the result."""
        cfg = self.config
        profit_cfg = cfg.profit
        times = self.times(samples)
        target = self.target_lane(state.lane, maneuver)
        accel, bound = self.longitudinal_command(maneuver, max(0, min(target, self.road.lane_count - 1)))
        s_e, v_e, a_e = bounded_motion(state.s_m, state.speed_mps, accel, bound, times)
        d_target = self.lane_center_or_outside(target)
        d_e, peak_lat = lateral_profile(state.d_m, d_target, cfg.maneuver.lane_change_duration_s, times)
        end = EgoNodeState(float(s_e[-1]), d_target, target, float(v_e[-1]), float(a_e[-1]),
                           state.sample + samples)

        outcome = self._road_outcome(s_e, d_e, target)
        gap_ratio, leader_gap, leader_speed, collided = self._agent_interaction(
            state, maneuver, s_e, d_e, v_e, samples)
        if collided:
            outcome = Outcome.COLLISION
        if outcome.failure:
            return StepResult(end, 0.0, _ZERO_LEVELS, outcome)

        limit = self.road.speed_limit_mps(min(max(target, 0), self.road.lane_count - 1))
        potential = lane_potential_speed_mps(limit, leader_gap, leader_speed, profit_cfg.speed_lookahead_m)
        peak_long = float(np.max(np.abs(a_e))) if accel != 0.0 else 0.0
        power = specific_traction_power_w_per_kg(float(np.mean(v_e)), float(np.mean(a_e)), profit_cfg)
        levels = ResourceLevels(
            safety=safety_level(gap_ratio),
            speed=speed_level(end.speed_mps, potential, limit, profit_cfg.overspeed_tolerance),
            objective=1.0 if outcome is Outcome.MISSION_DONE else self._objective(end),
            comfort=comfort_level(peak_long, peak_lat, profit_cfg),
            apriori_lane=apriori_lane_level(target, self.preferred_lane(end.s_m), self.road.lane_count),
            energy=energy_level(power, profit_cfg),
        )
        return StepResult(end, profit_value(levels, profit_cfg), levels, outcome)

    def _road_outcome(self, s_e: np.ndarray, d_e: np.ndarray, target: int) -> Outcome:
        """First road event along the trajectory: off road, mission done or failed."""
        road = self.road
        n_lanes = road.lane_count
        front = s_e + self.ego_half_length_m
        if not (0 <= target < n_lanes):
            # heading off the road edge: off road once the ego's centre leaves the edge lane
            lanes = np.clip(np.rint(np.interp(d_e, self._centers, np.arange(n_lanes),
                                              left=-1.0, right=float(n_lanes))), -1, n_lanes).astype(int)
        else:
            lanes = road.lane_index_array(d_e)
        valid = (lanes >= 0) & (lanes < n_lanes)
        safe_lanes = np.clip(lanes, 0, n_lanes - 1)
        off = ~valid | (front > self._lane_ends[safe_lanes]) | (s_e < self._lane_starts[safe_lanes])
        first_off = int(np.argmax(off)) if off.any() else -1

        mission = self.scene.mission
        first_done = first_fail = -1
        if mission.kind is not MissionKind.DRIVE_ON and mission.target_lane is not None:
            in_target = lanes == mission.target_lane
            done = in_target & (s_e >= mission.open_s_m) & (s_e <= mission.close_s_m)
            fail = ~in_target & (s_e > mission.close_s_m)
            first_done = int(np.argmax(done)) if done.any() else -1
            first_fail = int(np.argmax(fail)) if fail.any() else -1
        events = [(i, kind) for i, kind in ((first_done, Outcome.MISSION_DONE), (first_off, Outcome.OFF_ROAD),
                                           (first_fail, Outcome.MISSION_FAILED)) if i >= 0]
        if not events:
            return Outcome.RUNNING
        return min(events, key=lambda e: e[0])[1]

    def _agent_interaction(self, state: EgoNodeState, maneuver: Maneuver, s_e: np.ndarray, d_e: np.ndarray,
                           v_e: np.ndarray, samples: int) -> tuple[float, float, float, bool]:
        """(min gap ratio, leader gap at the end, leader speed, collision) against the agents."""
        if len(self.agents) == 0:
            return math.inf, math.inf, 0.0, False
        pc = self.config.profit
        s_a, v_a = self.forecast.window(state.sample + 1, state.sample + samples)
        ds = s_a - s_e[:, None]
        dd = np.abs(self.agent_d_m - d_e[:, None])
        gap = np.abs(ds) - self.half_length_sum_m
        if bool(np.any((gap < 0.0) & (dd < self.half_width_sum_m))):
            return 0.0, math.inf, 0.0, True
        in_corridor = dd < self.corridor_m
        ahead = in_corridor & (ds > 0.0)
        need_front = pc.safety_min_gap_m + v_e * pc.safety_time_headway_s
        closing = np.maximum(v_e[:, None] - v_a, 1e-6)  # [m/s] ego closing on agents ahead
        ratio = np.where(ahead, np.minimum(gap / need_front[:, None], gap / (closing * pc.safety_ttc_ref_s)),
                         math.inf)
        min_ratio = float(ratio.min())
        if maneuver.is_lane_change:
            behind = in_corridor & (ds <= 0.0) & (np.abs(d_e - state.d_m) > 1e-3)[:, None]
            if behind.any():
                need_rear = pc.safety_min_gap_m + v_a * pc.rear_time_headway_s
                closing_rear = np.maximum(v_a - v_e[:, None], 1e-6)
                rear = np.minimum(gap / need_rear, gap / (closing_rear * pc.safety_ttc_ref_s))
                min_ratio = min(min_ratio, float(np.where(behind, rear, math.inf).min()))
        last_gap = np.where(ahead[-1], gap[-1], math.inf)
        j = int(np.argmin(last_gap))
        leader_gap = float(last_gap[j])
        return min_ratio, leader_gap, float(v_a[-1, j]) if math.isfinite(leader_gap) else 0.0, False

    def _objective(self, end: EgoNodeState) -> float:
        """q_objective: spare distance for the lane changes still owed (lane end, mission)."""
        road, pc = self.road, self.config.profit
        t_lc = self.config.maneuver.lane_change_duration_s
        level = 1.0
        lane = end.lane
        if not 0 <= lane < road.lane_count:
            return 0.0
        lane_end = road.lane_end_s_m(lane)
        mission = self.scene.mission
        is_mission_lane_end = (mission.target_lane == lane and mission.kind is MissionKind.TURN_LEFT)
        if math.isfinite(lane_end) and not is_mission_lane_end:
            other = road.continuing_lane_toward(lane, end.s_m)
            if other is not None:
                needed = lane_change_distance_m(other - lane, end.speed_mps, t_lc, pc)
                available = lane_end - end.s_m - self.ego_half_length_m
                level = min(level, objective_level(available, needed, pc.objective_margin_m))
        if mission.kind is not MissionKind.DRIVE_ON and mission.target_lane is not None:
            needed = lane_change_distance_m(mission.target_lane - lane, end.speed_mps, t_lc, pc)
            available = mission.close_s_m - end.s_m
            level = min(level, objective_level(available, needed, pc.objective_margin_m))
        return level

    # --- feasibility (pruning) -----------------------------------------------------------

    def feasible(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> bool:
        """Whether a maneuver is physically and legally possible from ``state`` (pruning rule).

        Infeasible: a lane change into a lane that does not exist now or at the end of the
        step; accelerating at the speed limit; decelerating or stopping when standing; a
        keep-lane maneuver that runs past the end of the ego's lane.
        """
        duration = samples * self.dt_s
        road = self.road
        standing = state.speed_mps < STANDSTILL_MPS
        if maneuver in (Maneuver.KEEP_LANE_DECELERATE, Maneuver.STOP) and standing:
            return False
        target = self.target_lane(state.lane, maneuver)
        accel, bound = self.longitudinal_command(maneuver, max(0, min(target, road.lane_count - 1)))
        if maneuver is Maneuver.KEEP_LANE_ACCELERATE and state.speed_mps >= bound - 1e-3:
            return False
        s_end = bounded_position_m(state.s_m, state.speed_mps, accel, bound, duration)
        front_end = s_end + self.ego_half_length_m
        if maneuver.is_lane_change:
            return road.lane_exists(target, state.s_m) and road.lane_exists(target, front_end)
        lane_end = road.lane_end_s_m(state.lane) if 0 <= state.lane < road.lane_count else -math.inf
        mission = self.scene.mission
        if mission.kind is MissionKind.TURN_LEFT and mission.target_lane == state.lane:
            return True  # the turn lane "ends" at the stop line, where the mission is done
        return front_end <= lane_end
