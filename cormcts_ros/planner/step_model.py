"""The one-step transition model shared by the tree search and the baseline.

:class:`StepModel` is built once per plan from the scene: it selects and predicts the
agents (:mod:`.prediction`) and packs the plan's tables (:mod:`.step_tables`). ``step``
then simulates the ego under one maneuver from a given state and time and scores the
reached state with COR-MP; the math is :func:`.step_kernel.simulate_step`, run by the
planner's backend (plain Python or compiled: the same function). ``feasible_maneuvers``
is the pruning rule: :func:`.step_kernel.feasible_mask` plus the root's rules for a lane
change in progress.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from cormcts_ros.planner.backends import Kernels, kernels_for
from cormcts_ros.planner.config import PlannerConfig
from cormcts_ros.planner.gap_acceptance import lane_corridor_m
from cormcts_ros.planner.maneuvers import (
    ALL_MANEUVERS,
    Maneuver,
    bounded_motion_at,
    lateral_offset_m,
    lateral_peak_mps2,
    phase_at_progress,
    profile_code,
)
from cormcts_ros.planner.prediction import (
    AgentForecast,
    CutInTracker,
    cutting_in,
    predict_merges,
    select_agents,
    with_cut_in_copies,
    with_merge_copies,
)
from cormcts_ros.planner.profit import ResourceLevels
from cormcts_ros.planner.rear_guard import RearGuard, unaware_until_samples
from cormcts_ros.planner.road import Road
from cormcts_ros.planner.scene import Mission, Scene
from cormcts_ros.planner.step_kernel import (
    STANDSTILL_MPS,
    STEP_COLLISION,
    STEP_MISSION_DONE,
    STEP_MISSION_FAILED,
    STEP_OFF_ROAD,
    STEP_RUNNING,
)
from cormcts_ros.planner.step_tables import (
    COMMAND,
    MANEUVER_COUNT,
    StepTables,
    agent_table,
    comfort_rows,
    continuing_table,
    lane_table,
    member_table,
    params_record,
)

MAX_EGO_SPEED_MPS = 100.0  # [m/s] a faster ego speed is a measurement error: clamped
# [rad] a heading this far off the road direction is a lateral move in progress
LANE_CHANGE_HEADING_RAD = 0.01
LANE_DEPARTURE_M = 0.01  # [m] this close to a lane centre, the ego has not left the lane yet
MERGE_HORIZON_S = 15.0  # [s] merges out of ending lanes are predicted this far ahead at most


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


OUTCOME_OF_CODE = {
    STEP_RUNNING: Outcome.RUNNING,
    STEP_MISSION_DONE: Outcome.MISSION_DONE,
    STEP_OFF_ROAD: Outcome.OFF_ROAD,
    STEP_MISSION_FAILED: Outcome.MISSION_FAILED,
    STEP_COLLISION: Outcome.COLLISION,
}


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


class EgoMotion(NamedTuple):
    """The ego under one maneuver (:meth:`StepModel.ego_motion`)."""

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
_CONTINUATIONS = _UNBRAKED_CONTINUATIONS + (
    Maneuver.KEEP_LANE_DECELERATE,
    Maneuver.STOP,
)  # of a lane change in progress


def reference_lane(road: Road, d_m: float, heading_rad: float) -> int:
    """The ego's lane: the one it drives in or, while it moves laterally, the one it moves into.

    A lane change in progress continues under every keep-lane decision and is reversed
    only by the opposite lane change (the controller keeps a started change going). So the
    lane the keep-lane maneuvers keep is the lane being entered, from the moment the ego
    leaves its lane's centre (``LANE_DEPARTURE_M``), not the lane whose centre is nearest.
    The direction of the lateral move is read from the heading (positive: to the left); a
    heading below ``LANE_CHANGE_HEADING_RAD`` is no move.
    """
    lane = road.lane_at_d(d_m)
    if abs(heading_rad) < LANE_CHANGE_HEADING_RAD:
        return lane
    direction = 1 if heading_rad > 0.0 else -1
    beyond_centre_m = direction * (d_m - road.lane_center_d_m(lane))
    entered = lane + direction
    if beyond_centre_m > LANE_DEPARTURE_M and 0 <= entered < road.lane_count:
        return entered
    return lane


def lane_change_indices(road: Road, config: PlannerConfig) -> tuple[int, int]:
    """Sample indices at which, during a lane change, the ego's body starts to enter the
    target lane and at which it has fully left the origin lane.

    With the lateral progress p(t) of the executor's profile
    (:func:`.maneuvers.lateral_progress`), the body touches the boundary at p = (W - w) / 2W
    and clears it at p = 1 - (W - w) / 2W (W lane width, w ego width; lane 0's width is used
    for every lane).
    """
    duration = config.maneuver.lane_change_duration_s
    profile = profile_code(config.maneuver.lane_change_profile)
    dt_s = config.maneuver.sample_dt_s
    lane_width = road.lanes[0].width_m
    margin = max(0.0, min(0.5, (lane_width - config.vehicle.width_m) / (2.0 * lane_width)))

    def index_at(progress: float) -> int:
        time_s = duration * phase_at_progress(progress, profile)
        return max(0, int(math.ceil(time_s / dt_s - 1e-9)) - 1)  # sample k is at (k + 1) dt

    return index_at(margin), index_at(1.0 - margin)


def lane_center_or_outside(road: Road, lane: int) -> float:
    """Centre of ``lane``; for a lane off the road, one lane width beyond the edge."""
    if 0 <= lane < road.lane_count:
        return road.lane_center_d_m(lane)
    if lane < 0:
        return road.lane_center_d_m(0) - road.lanes[0].width_m * (-lane)
    return road.lane_center_d_m(road.lane_count - 1) + road.lanes[-1].width_m * (
        lane - road.lane_count + 1
    )


def command_accel(
    config: PlannerConfig, maneuver: Maneuver, limit_mps: float
) -> tuple[float, float]:
    """(acceleration, speed bound) of a maneuver in a lane with this limit, toward the limit.

    A lane change's bound is refined at each state to the merge speed of the lane it
    enters (:func:`.step_kernel.merge_speed_mps`).
    """
    m = config.maneuver
    if maneuver is Maneuver.KEEP_LANE_ACCELERATE:
        return m.accel_mps2, limit_mps
    if maneuver is Maneuver.KEEP_LANE_DECELERATE:
        return -m.decel_mps2, 0.0
    if maneuver is Maneuver.STOP:
        return -m.stop_decel_mps2, 0.0
    if maneuver.is_lane_change:
        return m.lane_change_accel_mps2, limit_mps
    return 0.0, limit_mps


class RoadTables:
    """The tables of a plan that depend only on the road, the mission and the configuration.

    Built once and kept by the planner while the road and mission stay the same.
    """

    def __init__(self, road: Road, mission: Mission, config: PlannerConfig) -> None:
        self.road, self.mission = road, mission
        self.enter_index, self.leave_index = lane_change_indices(road, config)
        self.params = params_record(config, road, mission, self.enter_index, self.leave_index)
        self.commands = self._commands(road, mission, config)
        self.lanes = lane_table(road, np.zeros(0, dtype=np.int64))
        self.continuing = continuing_table(self.lanes)
        self.centers_d_m = road.lane_centers_d_m()
        origins = [(lane, float(self.centers_d_m[lane])) for lane in range(road.lane_count)]
        self.comfort_lane_rows = comfort_rows(self.commands, origins, config)
        self._config = config

    def matches(self, road: Road, mission: Mission) -> bool:
        return (road is self.road or road == self.road) and mission == self.mission

    @staticmethod
    def _commands(road: Road, mission: Mission, config: PlannerConfig) -> np.ndarray:
        lanes = road.lane_count
        table = np.zeros((lanes, MANEUVER_COUNT), dtype=COMMAND)

        def stretch(index: int) -> tuple[float, float]:  # a missing lane is off road at once
            if 0 <= index < lanes:
                return road.lanes[index].start_s_m, road.lanes[index].end_s_m
            return math.inf, math.inf

        for lane in range(lanes):
            for maneuver in ALL_MANEUVERS:
                target = lane + maneuver.lane_offset
                limit = road.speed_limit_mps(min(max(target, 0), lanes - 1))
                accel, bound = command_accel(config, maneuver, limit)
                table[lane, maneuver] = (
                    target,
                    target != lane,
                    float(accel),
                    float(bound),
                    lane_center_or_outside(road, target),
                    *stretch(lane),
                    *stretch(target),
                    lane == mission.target_lane,
                    target == mission.target_lane,
                    limit,
                )
        return table

    def comfort(self, root: EgoNodeState) -> np.ndarray:
        """The comfort table with the root's row (``lane_count``) for ``root``."""
        lanes = self.road.lane_count
        if 0 <= root.lane < lanes and root.d_m == self.centers_d_m[root.lane]:
            root_row = self.comfort_lane_rows[root.lane : root.lane + 1]
        else:
            root_row = comfort_rows(self.commands, [(root.lane, root.d_m)], self._config)
        return np.concatenate((self.comfort_lane_rows, root_row))


class RoadTablesCache:
    """The :class:`RoadTables` of the last few roads and missions a planner saw (newest first)."""

    SIZE = 8  # [-] roads kept (an evaluation alternates between a few)

    def __init__(self, config: PlannerConfig) -> None:
        self._config = config
        self._entries: list[RoadTables] = []

    def get(self, road: Road, mission: Mission) -> RoadTables:
        for index, tables in enumerate(self._entries):
            if tables.matches(road, mission):
                if index:
                    self._entries.insert(0, self._entries.pop(index))
                return tables
        tables = RoadTables(road, mission, self._config)
        self._entries = [tables] + self._entries[: self.SIZE - 1]
        return tables


@dataclass
class PlanMemory:
    """What a planner keeps from one plan to the next for its step models: the tables of the
    last roads and missions, the persistence of cut-ins, the ego's last lane change."""

    road_tables: RoadTablesCache
    cut_ins: CutInTracker
    rear_guard: RearGuard

    @classmethod
    def for_config(cls, config: PlannerConfig) -> PlanMemory:
        return cls(
            RoadTablesCache(config),
            CutInTracker(config.prediction.cut_in_persistence_s),
            RearGuard(config.maneuver.lane_change_duration_s, config.gap.rear_guard_s),
        )


class StepModel:
    """Per-plan context: predicted agents and the tables of fast step simulation."""

    def __init__(
        self,
        scene: Scene,
        config: PlannerConfig,
        kernels: Kernels | None = None,
        memory: PlanMemory | None = None,
        now_s: float | None = None,
    ) -> None:
        """``memory`` (kept by the planner; None: a plan on its own) caches the road tables,
        makes cut-ins persist across plans and carries the guard of the ego's last lane change,
        at ``now_s``."""
        self.scene = scene
        self.road: Road = scene.road
        self.config = config
        self.kernels = kernels if kernels is not None else kernels_for(config.search.backend)
        self.dt_s = config.maneuver.sample_dt_s
        root_lane = reference_lane(self.road, scene.ego.d_m, scene.ego.heading_rad)
        selected = select_agents(scene.agents, scene.ego, config.prediction)
        seen = cutting_in(selected, self.road, root_lane, config.prediction)
        if memory is not None:
            seen = memory.cut_ins.confirm(selected.ids, seen, now_s)
        agents = with_cut_in_copies(selected, self.road, root_lane, seen)
        active_from = np.zeros(len(agents), dtype=np.int64)
        if config.prediction.merge_from_ending_lanes:
            merges = predict_merges(
                selected,
                self.road,
                scene.ego,
                config.vehicle.length_m,
                config.vehicle.width_m,
                config.profit.lateral_margin_m,
                config.gap,
                self.dt_s,
                min(
                    config.search.max_depth * config.maneuver.samples_per_step,
                    int(round(MERGE_HORIZON_S / self.dt_s)),
                ),
            )
            agents = with_merge_copies(agents, merges)
            active_from = np.concatenate([active_from, merges.from_sample])
        self.agents = agents
        self.agent_lane = (
            self.road.lane_index_array(self.agents.d_m)
            if len(self.agents)
            else np.zeros(0, dtype=np.int64)
        )
        unaware = self._rear_guarded(
            None if memory is None else memory.rear_guard, root_lane, now_s
        )
        self.forecast = AgentForecast(
            self.agents,
            self.road,
            config.prediction,
            self.dt_s,
            scene.ego,
            config.vehicle.length_m,
            self.kernels.idm_extend,
            unaware,
        )
        ego_len, ego_w = config.vehicle.length_m, config.vehicle.width_m
        self.ego_half_length_m = 0.5 * ego_len
        self.half_length_sum_m = 0.5 * (self.agents.length_m + ego_len)
        half_width_sum_m = 0.5 * (self.agents.width_m + ego_w)
        road_tables = (
            memory.road_tables.get(self.road, scene.mission)
            if memory is not None
            else RoadTables(self.road, scene.mission, config)
        )
        self.road_tables = road_tables
        lanes = road_tables.lanes.copy()
        if self.agent_lane.size:
            lanes["members"] = np.bincount(self.agent_lane, minlength=self.road.lane_count)
        self.tables = StepTables(
            road_tables.params,
            road_tables.commands,
            lanes,
            road_tables.continuing,
            member_table(self.agent_lane, self.half_length_sum_m, self.road.lane_count),
            agent_table(
                self.agents.d_m,
                self.half_length_sum_m,
                half_width_sum_m,
                half_width_sum_m + config.profit.lateral_margin_m,
                active_from,
                unaware,
                lane_corridor_m(self.agents.width_m, self.road.narrowest_lane_width_m),
            ),
            road_tables.comfort(self.root_state()),
        )
        self.abort_maneuver = self._abort_maneuver()
        self._abort_allowed: bool | None = None  # decided on first use
        self._braking_allowed: bool | None = None  # decided on first use

    def _rear_guarded(
        self, rear_guard: RearGuard | None, root_lane: int, now_s: float | None
    ) -> np.ndarray | None:
        """Per agent, the sample until which the guard of the ego's last lane change holds it
        (:mod:`.rear_guard`; None: no guard now)."""
        if rear_guard is None or now_s is None or not 0 <= root_lane < self.road.lane_count:
            return None
        guard_end_s = rear_guard.observe(self.road.lane_center_d_m(root_lane), now_s)
        if guard_end_s is None:
            return None
        return unaware_until_samples(
            self.agents.s_m,
            self.agent_lane,
            self.scene.ego.s_m,
            root_lane,
            guard_end_s - now_s,
            self.dt_s,
        )

    # --- states ---------------------------------------------------------------------------

    def root_state(self) -> EgoNodeState:
        ego = self.scene.ego
        return EgoNodeState(
            ego.s_m,
            ego.d_m,
            reference_lane(self.road, ego.d_m, ego.heading_rad),
            min(max(ego.speed_mps, 0.0), MAX_EGO_SPEED_MPS),
            ego.accel_mps2,
            0,
        )

    def preferred_lane(self, s_m: float) -> int:
        """The a-priori lane: the mission's lane when near it, else the rightmost lane at s."""
        return int(self.kernels.preferred_lane(self.tables, s_m))

    def merge_speed_mps(self, state: EgoNodeState, lane: int) -> float:
        """Speed a lane change into ``lane`` adapts to (:func:`.step_kernel.merge_speed_mps`)."""
        self.forecast.ensure(state.sample)
        return float(
            self.kernels.merge_speed_mps(
                self.tables,
                self.forecast.s_rows,
                self.forecast.v_rows,
                lane,
                state.s_m,
                state.sample,
            )
        )

    def longitudinal_command(
        self, maneuver: Maneuver, lane: int, state: EgoNodeState | None = None
    ) -> tuple[float, float]:
        """(acceleration, speed bound) of a maneuver in ``lane`` from ``state``.

        A lane change adapts the ego's speed to the lane it enters: it accelerates toward
        that lane's merge speed, or brakes at ``decel_mps2`` down to it when that lane is
        slower. Without ``state`` it accelerates toward the limit.
        """
        accel, bound = command_accel(self.config, maneuver, self.road.speed_limit_mps(lane))
        if maneuver.is_lane_change and state is not None:
            bound = self.merge_speed_mps(state, lane)
            if state.speed_mps > bound:
                return -self.config.maneuver.decel_mps2, bound
        return accel, bound

    def ego_motion(
        self, state: EgoNodeState, maneuver: Maneuver, times_s: np.ndarray
    ) -> EgoMotion:
        """The ego's closed-form motion under ``maneuver`` from ``state``, sampled at ``times_s``
        (relative to the step start): the motion of :meth:`step`, for the tree-reuse check."""
        target = state.lane + maneuver.lane_offset
        accel, bound = self.longitudinal_command(
            maneuver, max(0, min(target, self.road.lane_count - 1)), state
        )
        d_target = lane_center_or_outside(self.road, target)
        duration = self.config.maneuver.lane_change_duration_s
        motion = np.array(
            [
                bounded_motion_at(state.s_m, state.speed_mps, accel, bound, float(t))
                for t in times_s
            ]
        )
        profile = profile_code(self.config.maneuver.lane_change_profile)
        d = np.array(
            [lateral_offset_m(state.d_m, d_target, duration, float(t), profile) for t in times_s]
        )
        return EgoMotion(
            target,
            accel,
            bound,
            d_target,
            motion[:, 0],
            motion[:, 1],
            motion[:, 2],
            d,
            lateral_peak_mps2(state.d_m, d_target, duration, profile),
        )

    # --- the step ---------------------------------------------------------------------------

    def step(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> StepResult:
        """Simulate ``maneuver`` from ``state`` for ``samples`` samples and score the result."""
        forecast = self.forecast
        forecast.ensure(state.sample + samples)
        origin_row = self.road.lane_count if state.sample == 0 else state.lane
        code, s_m, d_m, v_mps, a_mps2, lane, sample, value, levels = self.kernels.simulate_step(
            self.tables,
            forecast.s_rows,
            forecast.v_rows,
            state.s_m,
            state.d_m,
            state.speed_mps,
            state.lane,
            state.sample,
            origin_row,
            int(maneuver),
            samples,
        )
        end = EgoNodeState(
            float(s_m), float(d_m), int(lane), float(v_mps), float(a_mps2), int(sample)
        )
        return StepResult(
            end, float(value), ResourceLevels(*(float(q) for q in levels)), OUTCOME_OF_CODE[code]
        )

    # --- feasibility (pruning) --------------------------------------------------------------

    def feasible(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> bool:
        """Whether one maneuver is possible from ``state`` (see :meth:`feasible_maneuvers`)."""
        return maneuver in self.feasible_maneuvers(state, samples)

    def feasible_maneuvers(self, state: EgoNodeState, samples: int) -> list[Maneuver]:
        """The maneuvers physically and legally possible from ``state`` (the pruning rule).

        :func:`.step_kernel.feasible_mask`, and at the root (sample 0) while a lane change
        is in progress: its reversal only when continuing it is unsafe
        (:meth:`abort_allowed`); no braking below ``min_lane_change_speed_mps`` unless
        continuing without braking is unsafe (:meth:`braking_allowed_mid_change`). (A lane
        change into a gap the gap model refuses fails in the step itself, ``gap.in_search``.)
        """
        mask = int(
            self.kernels.feasible_mask(
                self.tables, state.s_m, state.speed_mps, state.lane, samples
            )
        )
        out = [m for m in ALL_MANEUVERS if mask >> m & 1]
        if state.sample != 0:
            return out
        rules = self.config.rules
        if (
            self.abort_maneuver is not None
            and state.speed_mps < rules.min_lane_change_speed_mps
            and any(m in _NOT_FROM_STANDSTILL for m in out)
            and not self.braking_allowed_mid_change(state, samples)
        ):
            out = [
                m for m in out if m not in _NOT_FROM_STANDSTILL
            ]  # no standstill between two lanes
        if self.abort_maneuver in out and not self.abort_allowed(state, samples):
            out.remove(
                self.abort_maneuver
            )  # a lane change in progress is reversed only when continuing is unsafe
        return out

    def _abort_maneuver(self) -> Maneuver | None:
        """The lane change that would reverse the lateral move in progress at the root (None:
        none)."""
        ego = self.scene.ego
        if abs(ego.heading_rad) < LANE_CHANGE_HEADING_RAD:
            return None
        lane = reference_lane(self.road, ego.d_m, ego.heading_rad)
        toward_m = self.road.lane_center_d_m(lane) - ego.d_m
        if abs(toward_m) <= LANE_DEPARTURE_M:
            return None
        return Maneuver.CHANGE_LANE_RIGHT if toward_m > 0.0 else Maneuver.CHANGE_LANE_LEFT

    def abort_allowed(self, state: EgoNodeState, samples: int) -> bool:
        """Whether the lane change in progress may be reversed: only when continuing it is unsafe.

        Every maneuver but the opposite lane change continues a started change (that is how
        it is executed), so a change in progress is a commitment: it is reversed only when
        each way of continuing fails or is less safe than ``abort_below_safety_level``;
        otherwise near-equal values of "overtake" and "stay behind" could flip it back and
        forth from one cycle to the next.
        """
        if self._abort_allowed is None:
            self._abort_allowed = not any(
                self._continues_safely(state, maneuver, samples) for maneuver in _CONTINUATIONS
            )
        return self._abort_allowed

    def braking_allowed_mid_change(self, state: EgoNodeState, samples: int) -> bool:
        """Whether the ego may brake below ``min_lane_change_speed_mps`` in a lane change in
        progress.

        The lateral profile does not depend on speed, but a car that stands half-way does
        not finish its lane change (it stands across both lanes). Braking there is for when
        it is needed: when neither accelerating nor keeping the speed continues the change
        safely (``abort_below_safety_level``).
        """
        if self._braking_allowed is None:
            self._braking_allowed = not any(
                self._continues_safely(state, maneuver, samples)
                for maneuver in _UNBRAKED_CONTINUATIONS
            )
        return self._braking_allowed

    def _continues_safely(self, state: EgoNodeState, maneuver: Maneuver, samples: int) -> bool:
        """Whether ``maneuver`` from ``state`` neither fails nor drops below
        ``abort_below_safety_level``."""
        result = self.step(state, maneuver, samples)
        return (
            not result.outcome.failure
            and result.levels.safety >= self.config.rules.abort_below_safety_level
        )


__all__ = [
    "EgoMotion",
    "EgoNodeState",
    "LANE_CHANGE_HEADING_RAD",
    "LANE_DEPARTURE_M",
    "MAX_EGO_SPEED_MPS",
    "OUTCOME_OF_CODE",
    "Outcome",
    "RoadTables",
    "RoadTablesCache",
    "STANDSTILL_MPS",
    "StepModel",
    "StepResult",
    "command_accel",
    "lane_center_or_outside",
    "lane_change_indices",
    "reference_lane",
]
