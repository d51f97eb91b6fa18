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
from typing import Callable, NamedTuple

import numpy as np

from cormcts_ros.planner.backends import kernels
from cormcts_ros.planner.config import PlannerConfig
from cormcts_ros.planner.maneuvers import (
    ALL_MANEUVERS,
    Maneuver,
    bounded_motion,
    bounded_position_m,
    lateral_peak_mps2,
    lateral_profile,
)
from cormcts_ros.planner.prediction import AgentForecast, select_agents, with_cut_in_copies
from cormcts_ros.planner.profit import (
    ResourceLevels,
    apriori_lane_level,
    comfort_level,
    energy_level,
    lane_change_distance_m,
    objective_level,
    pass_or_yield_distance_m,
    profit_value,
    safety_level,
    specific_traction_power_w_per_kg,
    speed_level,
    sustainable_speed_mps,
)
from cormcts_ros.planner.road import Road
from cormcts_ros.planner.safety_gate import SafetyGateConfig, check_lane_change
from cormcts_ros.planner.scene import MissionKind, Scene

STANDSTILL_MPS = 0.1  # [m/s] below this the ego counts as standing
MAX_EGO_SPEED_MPS = 100.0  # [m/s] a faster ego speed is a measurement error: clamped
MISSION_LATERAL_TOLERANCE_M = 0.05  # [m] a lane change barely begun when the mission is done did not happen
LANE_CHANGE_HEADING_RAD = 0.01  # [rad] a heading this far off the road direction is a lateral move in progress
LANE_CENTRE_TOLERANCE_M = 0.01  # [m] this close to a lane centre, the ego has not left it yet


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


class StepCommand(NamedTuple):
    """What a step needs about one maneuver from one lane, computed once per plan.

    A lane that does not exist has start = end = inf (the kernel treats it as off road).
    """

    target: int  # lane the maneuver ends in
    accel_mps2: float  # longitudinal acceleration (see StepEvaluator.longitudinal_command)
    bound_mps: float  # speed bound of that acceleration
    target_d_m: float  # lateral position the maneuver ends at
    lane_change: bool
    origin_start_s_m: float  # drivable stretch of the lane the maneuver starts from
    origin_end_s_m: float
    target_start_s_m: float  # drivable stretch of the target lane
    target_end_s_m: float
    origin_is_mission: bool  # the starting lane is the mission's lane
    target_is_mission: bool  # the target lane is the mission's lane
    limit_mps: float  # speed limit of the target lane (clamped to the road)


class EgoMotion(NamedTuple):
    """The ego under one maneuver (:meth:`StepEvaluator.ego_motion`)."""

    target: int  # lane the maneuver ends in
    accel_mps2: float  # commanded longitudinal acceleration
    bound_mps: float  # speed bound of that acceleration
    target_d_m: float  # lateral position the maneuver ends at
    s_m: np.ndarray  # at the sample times
    speed_mps: np.ndarray
    accel_profile_mps2: np.ndarray
    d_m: np.ndarray
    peak_lat_mps2: float  # peak lateral acceleration of the lateral profile


_NOT_FROM_STANDSTILL = frozenset({Maneuver.KEEP_LANE_DECELERATE, Maneuver.STOP})
_UNBRAKED_CONTINUATIONS = (Maneuver.KEEP_LANE_ACCELERATE, Maneuver.KEEP_LANE_SAME_SPEED)
_CONTINUATIONS = _UNBRAKED_CONTINUATIONS + (Maneuver.KEEP_LANE_DECELERATE, Maneuver.STOP)  # of a lane change in progress
_KERNEL_OUTCOMES = {kernels.STEP_RUNNING: Outcome.RUNNING, kernels.STEP_MISSION_DONE: Outcome.MISSION_DONE,
                    kernels.STEP_OFF_ROAD: Outcome.OFF_ROAD, kernels.STEP_MISSION_FAILED: Outcome.MISSION_FAILED}


def reference_lane(road: Road, d_m: float, heading_rad: float) -> int:
    """The ego's lane: the one it drives in or, while it moves laterally, the one it moves into.

    A lane change in progress continues under every keep-lane decision and is reversed
    only by the opposite lane change (how a lane change is executed: the controller keeps
    a started change going). So the lane the keep-lane maneuvers keep is the lane being
    entered, from the moment the ego leaves its lane's centre, not the lane whose centre
    is nearest; with the nearest lane, "keep lane" halfway into a change meant "go back"
    to the planner and "carry on" to the vehicle. The direction of the lateral move is
    read from the heading (positive: to the left); a heading below
    ``LANE_CHANGE_HEADING_RAD`` is no move.
    """
    lane = road.lane_at_d(d_m)
    if abs(heading_rad) < LANE_CHANGE_HEADING_RAD:
        return lane
    direction = 1 if heading_rad > 0.0 else -1
    beyond_centre_m = direction * (d_m - road.lane_center_d_m(lane))
    entered = lane + direction
    if beyond_centre_m > LANE_CENTRE_TOLERANCE_M and 0 <= entered < road.lane_count:
        return entered
    return lane


class StepEvaluator:
    """Per-plan context: predicted agents and constants for fast step evaluation."""

    def __init__(self, scene: Scene, config: PlannerConfig) -> None:
        self.scene = scene
        self.road: Road = scene.road
        self.config = config
        m = config.maneuver
        self.dt_s = m.sample_dt_s
        self.agents = with_cut_in_copies(
            select_agents(scene.agents, scene.ego, config.prediction), self.road,
            reference_lane(self.road, scene.ego.d_m, scene.ego.heading_rad), config.prediction.cut_in_offset_m)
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
        self.abort_maneuver = self._abort_maneuver()
        self._abort_allowed: bool | None = None  # decided on first use
        self._braking_allowed: bool | None = None  # decided on first use
        self._init_fused_step()

    def _init_fused_step(self) -> None:
        """Constants of the fused step kernel, packed once per plan (see kernels._step_loops)."""
        self._step_kernel = kernels.STEP_KERNEL
        self._lane_count = self.road.lane_count
        self._commands: dict[tuple[int, Maneuver], StepCommand] = {}
        self._lane_command_lists: dict[int, list[tuple[Maneuver, StepCommand]]] = {}
        self._continuing_candidates: dict[int, list[int]] = {}
        self._members_by_lane: dict[int, list[tuple[int, float]]] = {}
        mission = self.scene.mission
        self._mission_active = mission.kind is not MissionKind.DRIVE_ON and mission.target_lane is not None
        self._agent_rows = np.ascontiguousarray(np.stack(
            (self.agent_d_m, self.half_length_sum_m, self.half_width_sum_m, self.corridor_m)), dtype=float)
        pc = self.config.profit
        params = np.zeros(kernels.PARAM_COUNT)
        params[kernels.P_DT] = self.dt_s
        params[kernels.P_LANE_CHANGE_S] = self.config.maneuver.lane_change_duration_s
        params[kernels.P_EGO_HALF_LENGTH] = self.ego_half_length_m
        params[kernels.P_MIN_GAP] = pc.safety_min_gap_m
        params[kernels.P_TIME_HEADWAY] = pc.safety_time_headway_s
        params[kernels.P_TTC_REF] = pc.safety_ttc_ref_s
        params[kernels.P_REAR_HEADWAY] = pc.rear_time_headway_s
        params[kernels.P_CUT_IN_DECEL] = pc.cut_in_safe_decel_mps2
        params[kernels.P_LOOKAHEAD] = pc.speed_lookahead_m
        params[kernels.P_MISSION_OPEN] = mission.open_s_m
        params[kernels.P_MISSION_CLOSE] = mission.close_s_m
        self._params = params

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

    def _abort_maneuver(self) -> Maneuver | None:
        """The lane change that would reverse the lateral move in progress at the root (None: none)."""
        ego = self.scene.ego
        if abs(ego.heading_rad) < LANE_CHANGE_HEADING_RAD:
            return None
        lane = reference_lane(self.road, ego.d_m, ego.heading_rad)
        toward_m = self.road.lane_center_d_m(lane) - ego.d_m
        if abs(toward_m) <= LANE_CENTRE_TOLERANCE_M:
            return None
        return Maneuver.CHANGE_LANE_RIGHT if toward_m > 0.0 else Maneuver.CHANGE_LANE_LEFT

    def abort_allowed(self, state: EgoNodeState, samples: int) -> bool:
        """Whether the lane change in progress may be reversed: only when continuing it is unsafe.

        Every maneuver but the opposite lane change continues a started change (that is how
        it is executed), so a change in progress is a commitment: it is reversed only when
        each way of continuing fails or is less safe than ``abort_below_safety_level``.
        Without this, near-equal values of "overtake" and "stay behind" flipped from one
        planning cycle to the next and every flip aborted a lane change just begun.
        """
        if self._abort_allowed is None:
            self._abort_allowed = not any(self._continues_safely(state, maneuver, samples)
                                          for maneuver in _CONTINUATIONS)
        return self._abort_allowed

    def braking_allowed_mid_change(self, state: EgoNodeState, samples: int) -> bool:
        """Whether the ego may brake below ``min_lane_change_speed_mps`` in a lane change in progress.

        The planner's 3 s lateral profile does not depend on speed, but a car that stands
        half-way does not finish its lane change: in SUMO the ego then stood across both
        lanes until the stuck test fired (lane_end, 3 of 200 episodes). Braking there is
        for when it is needed: when neither accelerating nor keeping the speed continues
        the change safely (``abort_below_safety_level``).
        """
        if self._braking_allowed is None:
            self._braking_allowed = not any(
                self._continues_safely(state, maneuver, samples) for maneuver in _UNBRAKED_CONTINUATIONS)
        return self._braking_allowed

    def _continues_safely(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> bool:
        """Whether ``maneuver`` from ``state`` neither fails nor drops below ``abort_below_safety_level``."""
        result = self.step(state, maneuver, samples)
        return not result.outcome.failure and result.levels.safety >= self.config.rules.abort_below_safety_level

    def root_state(self) -> EgoNodeState:
        ego = self.scene.ego
        return EgoNodeState(ego.s_m, ego.d_m, reference_lane(self.road, ego.d_m, ego.heading_rad),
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

    def longitudinal_command(self, maneuver: Maneuver, lane: int,
                             state: EgoNodeState | None = None) -> tuple[float, float]:
        """(acceleration, speed bound) of a maneuver in ``lane``.

        A lane change adapts the ego's speed to the lane it enters (with ``state``; see
        :meth:`merge_speed_mps`): it accelerates toward that speed, or brakes at
        ``decel_mps2`` down to it when the lane it enters is slower. Without ``state``
        (the per-plan command table, the feasibility check) it accelerates toward the
        limit: the farthest it can get.
        """
        m = self.config.maneuver
        limit = self.road.speed_limit_mps(lane)
        if maneuver is Maneuver.KEEP_LANE_ACCELERATE:
            return m.accel_mps2, limit
        if maneuver is Maneuver.KEEP_LANE_DECELERATE:
            return -m.decel_mps2, 0.0
        if maneuver is Maneuver.STOP:
            return -m.stop_decel_mps2, 0.0
        if maneuver.is_lane_change:
            if state is None:
                return m.lane_change_accel_mps2, limit
            merge_mps = self.merge_speed_mps(state, lane)
            if state.speed_mps > merge_mps:
                return -m.decel_mps2, merge_mps
            return m.lane_change_accel_mps2, merge_mps
        return 0.0, limit

    def merge_speed_mps(self, state: EgoNodeState, lane: int) -> float:
        """Speed a lane change into ``lane`` adapts to: what that lane sustains at the step start.

        The lane's limit, capped by the slowest agent ahead of the ego in that lane within
        ``speed_lookahead_m`` (the sustainable speed the speed resource credits, so no
        credited progress is given up). A lane change that always accelerated toward the
        limit could not merge behind a slower vehicle: into a slow lane every change ran
        into the vehicle ahead in the prediction, so going back right at a lane end, or
        aborting an overtake, looked like a collision and was cut from the tree.
        """
        limit = self.road.speed_limit_mps(lane)
        if len(self.agents) == 0:
            return limit
        in_lane = self.agent_lane == lane
        if not in_lane.any():
            return limit
        s_a, v_a = self.forecast.window(state.sample, state.sample)
        gap_m = s_a[0] - state.s_m - self.half_length_sum_m
        ahead = in_lane & (s_a[0] > state.s_m) & (gap_m < self.config.profit.speed_lookahead_m)
        if not ahead.any():
            return limit
        return sustainable_speed_mps(limit, float(v_a[0][ahead].min()))

    # --- the step -----------------------------------------------------------------------

    def step(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> StepResult:
        """Simulate ``maneuver`` from ``state`` for ``samples`` samples and score the result.

        Uses the fused compiled kernel when numba is available, else the numpy path; both
        give the same result (``test/planner/backends/test_step_kernel.py``).
        """
        if self._step_kernel is not None:
            return self.step_fused(state, maneuver, samples, self._step_kernel)
        return self.step_numpy(state, maneuver, samples)

    def step_numpy(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> StepResult:
        """:meth:`step` with numpy operations on the sampled trajectory (the reference)."""
        motion = self.ego_motion(state, maneuver, self.times(samples))
        target, accel, d_target, peak_lat = motion.target, motion.accel_mps2, motion.target_d_m, motion.peak_lat_mps2
        s_e, v_e, a_e, d_e = motion.s_m, motion.speed_mps, motion.accel_profile_mps2, motion.d_m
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
        return self._scored(state, end, target, accel, peak_lat, gap_ratio, leader_speed, outcome, samples, limit)

    def ego_motion(self, state: EgoNodeState, maneuver: Maneuver, times_s: np.ndarray) -> EgoMotion:
        """The ego's closed-form motion under ``maneuver`` from ``state``, sampled at ``times_s``
        (relative to the step start); one definition for the step and the tree-reuse check."""
        target = self.target_lane(state.lane, maneuver)
        accel, bound = self.longitudinal_command(maneuver, max(0, min(target, self.road.lane_count - 1)), state)
        s_e, v_e, a_e = bounded_motion(state.s_m, state.speed_mps, accel, bound, times_s)
        d_target = self.lane_center_or_outside(target)
        d_e, peak_lat = lateral_profile(state.d_m, d_target, self.config.maneuver.lane_change_duration_s, times_s)
        return EgoMotion(target, accel, bound, d_target, s_e, v_e, a_e, d_e, peak_lat)

    def step_fused(self, state: EgoNodeState, maneuver: Maneuver, samples: int,
                   kernel: Callable[..., tuple]) -> StepResult:
        """:meth:`step` with one call of ``kernel`` (:func:`kernels._step_loops`, compiled or not)."""
        command = self._commands.get((state.lane, maneuver))
        if command is None:
            command = self._command(state.lane, maneuver)
        (target, accel, bound, d_target, lane_change, origin_start, origin_end, target_start, target_end,
         origin_is_mission, target_is_mission, limit) = command
        if lane_change:  # the speed it adapts to depends on the state (see merge_speed_mps)
            accel, bound = self.longitudinal_command(maneuver, max(0, min(target, self._lane_count - 1)), state)
        forecast = self.forecast
        forecast.ensure(state.sample + samples)
        code, used, s_end, v_end, a_end, d_end, gap_ratio, leader_speed, collided = kernel(
            forecast.s_rows, forecast.v_rows, self._agent_rows, self._params, state.sample, samples,
            state.s_m, state.d_m, state.speed_mps, accel, bound, d_target, lane_change,
            self._enter_index, self._leave_index, origin_start, origin_end, target_start, target_end,
            origin_is_mission, target_is_mission, self._mission_active)
        peak_lat = lateral_peak_mps2(state.d_m, d_target, self.config.maneuver.lane_change_duration_s)
        if code == kernels.STEP_MISSION_DONE:
            if abs(d_end - state.d_m) < MISSION_LATERAL_TOLERANCE_M:
                peak_lat, target = 0.0, state.lane
            end = EgoNodeState(s_end, d_end, self.scene.mission.target_lane or target, v_end, a_end,
                               state.sample + used)
        else:
            end = EgoNodeState(s_end, d_target, target, v_end, a_end, state.sample + samples)
        outcome = Outcome.COLLISION if collided else _KERNEL_OUTCOMES[code]
        if outcome.failure:
            return StepResult(end, 0.0, _ZERO_LEVELS, outcome)
        if target != command.target:  # the mission was done before the lane change began
            limit = self.road.speed_limit_mps(min(max(target, 0), self.road.lane_count - 1))
        return self._scored(state, end, target, accel, peak_lat, gap_ratio, leader_speed, outcome, used, limit)

    def _command(self, lane: int, maneuver: Maneuver) -> StepCommand:
        """Everything :meth:`step_fused` needs about a maneuver from ``lane`` (cached)."""
        lanes = self.road.lane_count
        target = self.target_lane(lane, maneuver)
        accel, bound = self.longitudinal_command(maneuver, max(0, min(target, lanes - 1)))
        mission = self.scene.mission

        def stretch(index: int) -> tuple[float, float]:  # a missing lane is off road at once
            if 0 <= index < lanes:
                return float(self._lane_starts[index]), float(self._lane_ends[index])
            return math.inf, math.inf

        command = StepCommand(target, float(accel), float(bound), self.lane_center_or_outside(target), target != lane,
                              *stretch(lane), *stretch(target), lane == mission.target_lane,
                              target == mission.target_lane, self.road.speed_limit_mps(min(max(target, 0), lanes - 1)))
        self._commands[(lane, maneuver)] = command
        return command

    def _lane_commands(self, lane: int) -> list[tuple[Maneuver, StepCommand]]:
        """(maneuver, :meth:`_command`) for every maneuver from ``lane``, in Maneuver order (cached)."""
        commands = self._lane_command_lists.get(lane)
        if commands is None:
            commands = [(m, self._commands.get((lane, m)) or self._command(lane, m)) for m in ALL_MANEUVERS]
            self._lane_command_lists[lane] = commands
        return commands

    def _scored(self, state: EgoNodeState, end: EgoNodeState, target: int, accel: float, peak_lat: float,
                gap_ratio: float, leader_speed: float, outcome: Outcome, samples: int, limit: float) -> StepResult:
        """The COR-MP value of a step that did not fail (``limit``: the speed limit of ``target``)."""
        profit_cfg = self.config.profit
        duration_s = samples * self.dt_s
        peak_long = abs(accel) if end.speed_mps != state.speed_mps else 0.0
        mean_speed = (end.s_m - state.s_m) / duration_s  # exact mean of the closed-form motion
        mean_accel = (end.speed_mps - state.speed_mps) / duration_s
        power = specific_traction_power_w_per_kg(mean_speed, mean_accel, profit_cfg)
        levels = ResourceLevels(  # positional, in field order: safety, speed, objective, comfort, a-priori, energy
            safety_level(gap_ratio),
            speed_level(mean_speed, sustainable_speed_mps(limit, leader_speed), limit, profit_cfg.overspeed_tolerance),
            1.0 if outcome is Outcome.MISSION_DONE else self._objective(end),
            comfort_level(peak_long, peak_lat, profit_cfg),
            apriori_lane_level(target, self.preferred_lane(end.s_m), self._lane_count),
            energy_level(power, profit_cfg),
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
        return kernels.interaction_numpy(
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
        other = self._continuing_lane_toward(lane, end.s_m)
        if other is None:
            return None
        return other, lane_end - end.s_m - self.ego_half_length_m

    def _continuing_lane_toward(self, lane: int, s_m: float) -> int | None:
        """:meth:`Road.continuing_lane_toward` with its candidates ordered once per lane."""
        ordered = self._continuing_candidates.get(lane)
        if ordered is None:
            end = self._lane_ends[lane]
            ordered = sorted((i for i in range(self.road.lane_count) if i != lane and self._lane_ends[i] > end),
                             key=lambda i: (abs(i - lane), i))
            self._continuing_candidates[lane] = ordered
        for index in ordered:
            if self._lane_starts[index] <= s_m <= self._lane_ends[index]:
                return index
        return None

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
        members = self._lane_members(end.lane + (1 if changes > 0 else -1))
        if not members:
            return needed
        # scalar loop over the few agents of that lane (same arithmetic as a vectorised form)
        self.forecast.ensure(end.sample)
        row_s = self.forecast.s_rows[end.sample]
        row_v = self.forecast.v_rows[end.sample]
        ego_headway_m = end.speed_mps * pc.safety_time_headway_s
        extra = 0.0
        for j, half_lengths_m in members:
            ds = float(row_s[j]) - end.s_m
            other_speed_mps = float(row_v[j])
            ahead_m = ds + half_lengths_m + pc.safety_min_gap_m + other_speed_mps * pc.rear_time_headway_s
            behind_m = half_lengths_m + pc.safety_min_gap_m + ego_headway_m - ds
            if ahead_m > 0.0 and behind_m > 0.0:
                extra = max(extra, pass_or_yield_distance_m(ahead_m, behind_m, end.speed_mps, other_speed_mps,
                                                            self.config.maneuver.decel_mps2))
        return needed + extra

    def _lane_members(self, lane: int) -> list[tuple[int, float]]:
        """(agent column, half length sum with the ego) of the agents in ``lane`` (cached)."""
        members = self._members_by_lane.get(lane)
        if members is None:
            members = [(int(j), float(self.half_length_sum_m[j])) for j in np.flatnonzero(self.agent_lane == lane)]
            self._members_by_lane[lane] = members
        return members

    # --- feasibility (pruning) -----------------------------------------------------------

    def feasible(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> bool:
        """Whether one maneuver is possible from ``state`` (see :meth:`feasible_maneuvers`)."""
        return maneuver in self.feasible_maneuvers(state, samples)

    def _rss_gaps_safe(self, maneuver: Maneuver) -> bool:
        """Whether a lane change begun now passes the RSS gap check of the safety gate
        (``rules.lane_change_rss_gate``; a change already in progress is not re-checked)."""
        if self.abort_maneuver is not None:
            return True
        return check_lane_change(self.scene, maneuver, SafetyGateConfig(), self.config.vehicle.length_m).safe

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
        min_change_speed_mps = rules.min_lane_change_speed_mps
        out: list[Maneuver] = []
        for maneuver, command in self._lane_commands(lane):
            if standing and maneuver in _NOT_FROM_STANDSTILL:
                continue
            if (state.sample == 0 and maneuver in _NOT_FROM_STANDSTILL and self.abort_maneuver is not None
                    and v0 < min_change_speed_mps and not self.braking_allowed_mid_change(state, samples)):
                continue  # no standstill between two lanes unless continuing without braking is unsafe
            bound = command.bound_mps
            if maneuver is Maneuver.KEEP_LANE_ACCELERATE and v0 >= bound - 1e-3:
                continue
            front_end = bounded_position_m(s0, v0, command.accel_mps2, bound, duration) + half
            if command.lane_change:  # the target lane exists (is drivable) now and at the front end + buffer
                if state.sample == 0 and maneuver is self.abort_maneuver and not self.abort_allowed(state, samples):
                    continue  # a lane change in progress is reversed only when continuing it is unsafe
                if state.sample == 0 and rules.lane_change_rss_gate and not self._rss_gaps_safe(maneuver):
                    continue  # the executor's gate would refuse it: plan around it instead of asking
                start, end = command.target_start_s_m, command.target_end_s_m
                if (not no_change_zone and v0 >= min_change_speed_mps and start <= s0 <= end
                        and start <= front_end + buffer_m <= end):
                    out.append(maneuver)
            elif turn_lane or front_end <= lane_end - buffer_m:
                out.append(maneuver)
        return out
