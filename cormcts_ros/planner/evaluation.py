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

from . import kernels
from .config import PlannerConfig
from .maneuvers import ALL_MANEUVERS, Maneuver, bounded_motion, bounded_position_m, lateral_profile
from .prediction import AgentForecast, select_agents
from .profit import (
    ResourceLevels,
    apriori_lane_level,
    comfort_level,
    energy_level,
    lane_change_distance_m,
    pass_or_yield_distance_m,
    objective_level,
    profit_value,
    safety_level,
    specific_traction_power_w_per_kg,
    speed_level,
    sustainable_speed_mps,
)
from .road import Road
from .scene import MissionKind, Scene

STANDSTILL_MPS = 0.1  # [m/s] below this the ego counts as standing
MAX_EGO_SPEED_MPS = 100.0  # [m/s] a faster ego speed is a measurement error: clamped
MISSION_LATERAL_TOLERANCE_M = 0.05  # [m] a lane change barely begun when the mission is done did not happen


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
        self.forecast = AgentForecast(self.agents, self.road, config.prediction, self.dt_s, scene.ego,
                                      config.vehicle.length_m)
        ego_len, ego_w = config.vehicle.length_m, config.vehicle.width_m
        self.ego_half_length_m = 0.5 * ego_len
        self.half_length_sum_m = 0.5 * (self.agents.length_m + ego_len)
        self.half_width_sum_m = 0.5 * (self.agents.width_m + ego_w)
        self.corridor_m = self.half_width_sum_m + config.profit.lateral_margin_m
        self.agent_d_m = self.agents.d_m
        self.agent_lane = self.road.lane_index_array(self.agents.d_m) if len(self.agents) else np.zeros(0, int)
        self._times_cache: dict[int, np.ndarray] = {}
        self._subsets: dict[tuple[float, float], tuple[np.ndarray, ...] | None] = {}
        self._lane_ends = np.array([lane.end_s_m for lane in self.road.lanes])
        self._lane_starts = np.array([lane.start_s_m for lane in self.road.lanes])
        self._centers = self.road.lane_centers_d_m()
        self._enter_index, self._leave_index = self._lane_change_indices()

    # --- helpers ------------------------------------------------------------------------

    def _lane_change_indices(self) -> tuple[int, int]:
        """Sample indices at which, during a lane change, the ego's body starts to enter the
        target lane and at which it has fully left the origin lane.

        With the cosine profile the lateral progress is p(t) = (1 - cos(pi t / T)) / 2; the
        body touches the boundary at p = (W - w) / 2W and clears it at p = 1 - (W - w) / 2W
        (W lane width, w ego width; lane 0's width is used for every lane).
        """
        duration = self.config.maneuver.lane_change_duration_s
        lane_width = self.road.lanes[0].width_m
        margin = max(0.0, min(0.5, (lane_width - self.config.vehicle.width_m) / (2.0 * lane_width)))

        def index_at(progress: float) -> int:
            time_s = duration * math.acos(1.0 - 2.0 * progress) / math.pi
            return max(0, int(math.ceil(time_s / self.dt_s - 1e-9)) - 1)  # sample k is at (k + 1) dt

        return index_at(margin), index_at(1.0 - margin)

    def root_state(self) -> EgoNodeState:
        ego = self.scene.ego
        return EgoNodeState(ego.s_m, ego.d_m, self.road.lane_at_d(ego.d_m),
                            min(max(ego.speed_mps, 0.0), MAX_EGO_SPEED_MPS), ego.accel_mps2, 0)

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

        outcome, index = self._road_outcome(state, s_e, target)
        if outcome is Outcome.MISSION_DONE:
            # the episode ends when the mission is done: score the step only up to there
            samples = index + 1
            s_e, v_e, a_e, d_e = s_e[:samples], v_e[:samples], a_e[:samples], d_e[:samples]
            if abs(float(d_e[-1]) - state.d_m) < MISSION_LATERAL_TOLERANCE_M:
                peak_lat, target = 0.0, state.lane
            end = EgoNodeState(float(s_e[-1]), float(d_e[-1]), self.scene.mission.target_lane or target,
                               float(v_e[-1]), float(a_e[-1]), state.sample + samples)
        gap_ratio, leader_speed, collided = self._agent_interaction(
            state, maneuver, s_e, d_e, v_e, samples)
        if collided:
            outcome = Outcome.COLLISION
        if outcome.failure:
            return StepResult(end, 0.0, _ZERO_LEVELS, outcome)

        limit = self.road.speed_limit_mps(min(max(target, 0), self.road.lane_count - 1))
        duration_s = samples * self.dt_s
        peak_long = abs(accel) if end.speed_mps != state.speed_mps else 0.0
        mean_speed = (end.s_m - state.s_m) / duration_s  # exact mean of the closed-form motion
        mean_accel = (end.speed_mps - state.speed_mps) / duration_s
        power = specific_traction_power_w_per_kg(mean_speed, mean_accel, profit_cfg)
        levels = ResourceLevels(
            safety=safety_level(gap_ratio),
            speed=speed_level(mean_speed, sustainable_speed_mps(limit, leader_speed), limit,
                              profit_cfg.overspeed_tolerance),
            objective=1.0 if outcome is Outcome.MISSION_DONE else self._objective(end),
            comfort=comfort_level(peak_long, peak_lat, profit_cfg),
            apriori_lane=apriori_lane_level(target, self.preferred_lane(end.s_m), self.road.lane_count),
            energy=energy_level(power, profit_cfg),
        )
        return StepResult(end, profit_value(levels, profit_cfg), levels, outcome)

    def _road_outcome(self, state: EgoNodeState, s_e: np.ndarray, target: int) -> tuple[Outcome, int]:
        """First road event along the trajectory: off road, mission done or mission failed.

        During a lane change the ego's body occupies its origin lane until it has fully left
        it and the target lane from the moment it starts to enter it (sample indices
        precomputed from the lateral profile): both lanes must exist while occupied. The
        mission counts as done once the ego is fully inside the mission lane within the
        window, and as failed when the ego passes the window's end without that. Returns the
        outcome and the index of the sample at which it happens (``len(s_e)``: none). The ego's
        s grows monotonically, so each event is a search in a sorted array.
        """
        n = len(s_e)
        lane_change = target != state.lane
        enter, leave = (self._enter_index, self._leave_index) if lane_change else (n, n)
        first_off = first_done = first_fail = n
        for i0, i1, lane in ((0, min(leave, n), state.lane), (min(enter, n), n, target)):
            if i0 < i1:
                first_off = min(first_off, self._first_off_road(s_e, i0, i1, lane))
        mission = self.scene.mission
        if mission.kind is not MissionKind.DRIVE_ON and mission.target_lane is not None:
            inside = ((0, min(enter, n), state.lane), (min(leave, n), n, target))
            for i0, i1, lane in inside:
                if i0 < i1 and lane == mission.target_lane:
                    k = i0 + int(np.searchsorted(s_e[i0:i1], mission.open_s_m, side="left"))
                    if k < i1 and s_e[k] <= mission.close_s_m:
                        first_done = min(first_done, k)
            first_fail = int(np.searchsorted(s_e, mission.close_s_m, side="right"))
        # ties: done before off road before failed (a turn lane "ends" at its stop line)
        index, outcome = min((first_done, 0, Outcome.MISSION_DONE), (first_off, 1, Outcome.OFF_ROAD),
                             (first_fail, 2, Outcome.MISSION_FAILED), key=lambda e: (e[0], e[1]))[::2]
        return (outcome, int(index)) if index < n else (Outcome.RUNNING, n)

    def _first_off_road(self, s_e: np.ndarray, i0: int, i1: int, lane: int) -> int:
        """First sample in [i0, i1) at which the ego occupies ``lane`` where it is not drivable
        (``len(s_e)`` when there is none)."""
        if not 0 <= lane < self.road.lane_count:
            return i0
        segment = s_e[i0:i1]
        if segment[0] - self.ego_half_length_m < self._lane_starts[lane]:
            return i0
        k = i0 + int(np.searchsorted(segment, self._lane_ends[lane] - self.ego_half_length_m, side="right"))
        return k if k < i1 else len(s_e)

    def _agent_interaction(self, state: EgoNodeState, maneuver: Maneuver, s_e: np.ndarray, d_e: np.ndarray,
                           v_e: np.ndarray, samples: int) -> tuple[float, float, bool]:
        """(min gap ratio, speed of the slowest leader within lookahead at the end, collision)."""
        relevant = self._lateral_subset(state.d_m, float(d_e[-1]))
        if relevant is None:
            return math.inf, math.inf, False
        columns, agent_d, half_length_sum, half_width_sum, corridor = relevant
        pc = self.config.profit
        s_all, v_all = self.forecast.window(state.sample + 1, state.sample + samples)
        s_a, v_a = s_all[:, columns], v_all[:, columns]
        # Vehicles behind the ego when the step starts follow it: the prediction does not
        # make them react, so their overlaps are not the ego's collisions. Those in the lane
        # the ego starts from are responsible for their gap; those in a lane the ego moves
        # into are judged by the braking the ego's cut-in asks of them (MOBIL-style).
        start_s, start_v = self.forecast.window(state.sample, state.sample)
        start_s, start_v = start_s[0, columns], start_v[0, columns]
        follower = start_s < state.s_m
        return kernels.interaction(
            s_e, d_e, v_e, s_a, v_a, agent_d, half_length_sum, half_width_sum, corridor, follower, start_s, start_v,
            float(state.s_m), float(state.d_m), float(state.speed_mps), bool(maneuver.is_lane_change),
            pc.safety_min_gap_m,
            pc.safety_time_headway_s, pc.safety_ttc_ref_s, pc.rear_time_headway_s, pc.cut_in_safe_decel_mps2,
            pc.speed_lookahead_m)

    def _lateral_subset(self, d0_m: float, d1_m: float) -> tuple[np.ndarray, ...] | None:
        """Agents whose corridor the ego can touch moving laterally from d0 to d1 (cached).

        Returns (columns, d, half length sums, half width sums, corridor half widths) of
        those agents, or None when there are none: agents two lanes away cost nothing.
        """
        key = (d0_m, d1_m)
        if key in self._subsets:
            return self._subsets[key]
        low, high = min(d0_m, d1_m), max(d0_m, d1_m)
        d = self.agent_d_m
        columns = np.flatnonzero((d + self.corridor_m > low) & (d - self.corridor_m < high))
        subset = None
        if columns.size:
            subset = (columns, d[columns], self.half_length_sum_m[columns], self.half_width_sum_m[columns],
                      self.corridor_m[columns])
        self._subsets[key] = subset
        return subset

    def _lane_end_escape(self, end: EgoNodeState) -> tuple[int, float] | None:
        """(lane to move to, distance available) when the ego's lane ends ahead, else None.

        The left-turn lane of a TURN_LEFT mission "ends" at the stop line by design.
        """
        road = self.road
        lane = end.lane
        lane_end = road.lane_end_s_m(lane)
        mission = self.scene.mission
        if not math.isfinite(lane_end) or (mission.kind is MissionKind.TURN_LEFT and mission.target_lane == lane):
            return None
        other = road.continuing_lane_toward(lane, end.s_m)
        if other is None:
            return None
        return other, lane_end - end.s_m - self.ego_half_length_m

    def _objective(self, end: EgoNodeState) -> float:
        """q_objective: spare distance for the lane changes still owed (lane end, mission)."""
        road, pc = self.road, self.config.profit
        lane = end.lane
        if not 0 <= lane < road.lane_count:
            return 0.0
        level = 1.0
        escape = self._lane_end_escape(end)
        if escape is not None:
            other, available = escape
            level = min(level, objective_level(available, self._needed_m(end, other), pc.objective_margin_m))
        mission = self.scene.mission
        if mission.kind is not MissionKind.DRIVE_ON and mission.target_lane is not None:
            available = mission.close_s_m - end.s_m
            level = min(level, objective_level(available, self._needed_m(end, mission.target_lane),
                                               pc.objective_margin_m))
        return level

    def _needed_m(self, end: EgoNodeState, target_lane: int) -> float:
        """Distance needed to get from the ego's lane into ``target_lane``.

        n lane changes, plus the distance to pass or yield to the vehicle that blocks the
        first of them (in the adjacent lane toward the target, too close to merge next to).
        """
        pc = self.config.profit
        changes = target_lane - end.lane
        if changes == 0:
            return 0.0
        needed = lane_change_distance_m(changes, end.speed_mps, self.config.maneuver.lane_change_duration_s, pc)
        if len(self.agents) == 0 or not pc.objective_counts_blockers:
            return needed
        next_lane = end.lane + (1 if changes > 0 else -1)
        in_lane = self.agent_lane == next_lane
        if not in_lane.any():
            return needed
        s_a, v_a = self.forecast.window(end.sample, end.sample)
        ds = s_a[0] - end.s_m
        ahead_m = ds + self.half_length_sum_m + pc.safety_min_gap_m + v_a[0] * pc.rear_time_headway_s
        behind_m = self.half_length_sum_m + pc.safety_min_gap_m + end.speed_mps * pc.safety_time_headway_s - ds
        blocking = in_lane & (ahead_m > 0.0) & (behind_m > 0.0)
        extra = 0.0
        for j in np.flatnonzero(blocking):
            extra = max(extra, pass_or_yield_distance_m(float(ahead_m[j]), float(behind_m[j]), end.speed_mps,
                                                        float(v_a[0][j]), self.config.maneuver.decel_mps2))
        return needed + extra

    # --- feasibility (pruning) -----------------------------------------------------------

    def feasible(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> bool:
        """Whether one maneuver is possible from ``state`` (see :meth:`feasible_maneuvers`)."""
        return maneuver in self.feasible_maneuvers(state, samples)

    def feasible_maneuvers(self, state: EgoNodeState, samples: int) -> list[Maneuver]:
        """The maneuvers physically and legally possible from ``state`` (the pruning rule).

        Infeasible: a lane change into a lane that does not exist now or ``lane_end_buffer_m``
        beyond the end of the step, within ``no_lane_change_before_intersection_m`` of a stop
        line, or slower than ``min_lane_change_speed_mps``; accelerating at the speed limit; decelerating or stopping when standing; a
        keep-lane maneuver that ends closer than ``lane_end_buffer_m`` to the end of the ego's
        lane (except the left-turn lane of a TURN_LEFT mission, which "ends" at the stop line
        where the mission is done). So, in an ending lane, stopping before its end remains
        feasible when nothing else is: the stop-at-boundary fallback.
        """
        road = self.road
        lanes = road.lane_count
        duration = samples * self.dt_s
        s0, v0, lane = state.s_m, state.speed_mps, state.lane
        half = self.ego_half_length_m
        standing = v0 < STANDSTILL_MPS
        mission = self.scene.mission
        turn_lane = mission.kind is MissionKind.TURN_LEFT and mission.target_lane == lane
        rules = self.config.rules
        buffer_m = rules.lane_end_buffer_m
        lane_end = self._lane_ends[lane] if 0 <= lane < lanes else -math.inf
        intersection = road.intersection
        no_change_zone = intersection is not None and (
            -half <= intersection.stop_line_s_m - s0 <= rules.no_lane_change_before_intersection_m)
        out: list[Maneuver] = []
        for maneuver in ALL_MANEUVERS:
            if standing and (maneuver is Maneuver.KEEP_LANE_DECELERATE or maneuver is Maneuver.STOP):
                continue
            target = lane + maneuver.lane_offset
            accel, bound = self.longitudinal_command(maneuver, max(0, min(target, lanes - 1)))
            if maneuver is Maneuver.KEEP_LANE_ACCELERATE and v0 >= bound - 1e-3:
                continue
            front_end = bounded_position_m(s0, v0, accel, bound, duration) + half
            if maneuver.is_lane_change:
                if (not no_change_zone and v0 >= rules.min_lane_change_speed_mps and road.lane_exists(target, s0)
                        and road.lane_exists(target, front_end + buffer_m)):
                    out.append(maneuver)
            elif turn_lane or front_end <= lane_end - buffer_m:
                out.append(maneuver)
        return out
