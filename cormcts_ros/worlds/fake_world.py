"""The small closed-loop world behind the fake perception node (pure Python, no rclpy).

It runs a scenario instance (:mod:`cormcts_ros.worlds.scenario`) at a fixed step:

- the ego executes the newest maneuver: keep-lane maneuvers set the longitudinal
  acceleration (accelerate up to the lane's limit, decelerate / stop down to 0), also
  while a lane change runs; a lane change moves the ego to the neighbouring lane's centre
  along the ``lane_change_profile`` over ``lane_change_duration_s`` (accelerating toward the target
  lane's limit while it is the newest maneuver) and is always completed once started; a
  lane change into a lane that does not exist at the ego's station is refused (counted);
- the other vehicles keep their lane and follow the vehicle (or ego) ahead with IDM
  (:func:`cormcts_ros.worlds.sim.idm.idm_accel_scalar`, :data:`FAKE_TRAFFIC_IDM`) toward
  their initial speed, or keep a constant speed; a vehicle that reaches the end of its
  lane leaves the world;
- the outcome (:class:`~cormcts_ros.worlds.outcome.EpisodeOutcome`) is checked every
  step: collision, running off the end of a lane, stuck (standing for ``stuck_time_s``),
  mission done / failed, goal reached, timeout.

This is a stand-in perception for demos and topic-level tests, not the evaluation world
(it is a :class:`~cormcts_ros.worlds.protocol.World` all the same).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cormcts_ros.planner import Agent, EgoState, Maneuver, ManeuverConfig, MissionKind, Scene
from cormcts_ros.planner.maneuvers import lateral_progress, profile_code
from cormcts_ros.worlds.outcome import EpisodeOutcome
from cormcts_ros.worlds.scenario import ScenarioInstance, VehicleSpec
from cormcts_ros.worlds.sim.config import IdmParams
from cormcts_ros.worlds.sim.idm import idm_accel_scalar

_M = ManeuverConfig()
FAKE_TRAFFIC_IDM = IdmParams(
    time_headway_s=1.5,
    min_gap_m=2.0,
    max_accel_mps2=1.0,
    comfort_decel_mps2=2.0,
    delta=4.0,
    max_decel_mps2=8.0,
)  # calm traffic, the core's prediction defaults
NEAR_LANE_END_M = 30.0  # [m] a stop this close to a lane end is "stuck at the lane end"
EXTRA_VEHICLE_SPACING_M = 25.0  # [m] spacing of the extra vehicles along the road
EXTRA_VEHICLE_FIRST_GAP_M = 45.0  # [m] first extra vehicle this far ahead of the ego
EXTRA_VEHICLE_SPEED_FACTOR = 0.8  # [-] extra vehicles drive at this fraction of the limit
EXTRA_VEHICLE_ID_BASE = 1000  # ids of extra vehicles start here

RUNNING, SUCCESS, FAILURE, TIMEOUT = (
    "running",
    "success",
    "failure",
    "timeout",
)  # WorldOutcome.status


@dataclass(frozen=True)
class FakeWorldConfig:
    """Kinematics and outcome thresholds of the fake world (defaults = the core's maneuvers)."""

    dt_s: float = 0.1  # [s] world step
    lane_change_duration_s: float = _M.lane_change_duration_s  # [s]
    lane_change_profile: str = _M.lane_change_profile  # maneuvers.lateral_progress
    accel_mps2: float = _M.accel_mps2  # [m/s^2]
    decel_mps2: float = _M.decel_mps2  # [m/s^2]
    stop_decel_mps2: float = _M.stop_decel_mps2  # [m/s^2]
    lane_change_accel_mps2: float = _M.lane_change_accel_mps2  # [m/s^2]
    traffic_model: str = "idm"  # "idm" or "constant_speed"
    stuck_speed_mps: float = 0.5  # [m/s] slower than this counts as standing
    stuck_time_s: float = 5.0  # [s] standing this long is stuck
    ego_length_m: float = 4.5  # [m]
    ego_width_m: float = 1.8  # [m]
    extra_vehicles: int = 0  # [-] additional vehicles ahead of the ego (benchmarks)


@dataclass
class _Vehicle:
    vehicle_id: int
    s_m: float
    d_m: float
    speed_mps: float
    desired_mps: float
    length_m: float
    width_m: float


@dataclass
class _LaneChange:
    start_d_m: float
    target_d_m: float
    target_lane: int
    elapsed_s: float = 0.0


@dataclass
class WorldOutcome:
    """Where the episode stands; ``events`` lists what happened so far, in order.

    ``status`` is the summary the fake perception node publishes: running, success,
    failure or timeout.
    """

    outcome: EpisodeOutcome = EpisodeOutcome.RUNNING
    message: str = ""
    events: list[str] = field(default_factory=list)
    lane_ends_passed: list[dict[str, float]] = field(default_factory=list)

    @property
    def finished(self) -> bool:
        return self.outcome.terminal

    @property
    def status(self) -> str:
        if not self.outcome.terminal:
            return RUNNING
        if self.outcome.success:
            return SUCCESS
        return TIMEOUT if self.outcome is EpisodeOutcome.TIMEOUT else FAILURE


class FakeWorld:
    """A scenario instance stepped at ``config.dt_s`` with the ego following maneuvers."""

    def __init__(self, instance: ScenarioInstance, config: FakeWorldConfig) -> None:
        self.instance = instance
        self.config = config
        self.road = instance.road
        self.reset()

    # --- state ------------------------------------------------------------------------

    def reset(self) -> None:
        """Back to the start of the scenario."""
        inst = self.instance
        self.time_s = 0.0
        self.ego_s_m = inst.ego_s_m
        self.ego_d_m = self.road.lane_center_d_m(inst.ego_lane)
        self.ego_speed_mps = inst.ego_speed_mps
        self.ego_lateral_mps = 0.0
        self.maneuver = Maneuver.KEEP_LANE_SAME_SPEED
        self._command_seq = 0
        self._lane_change_seq = 0
        self._lane_change: _LaneChange | None = None
        self._standing_s = 0.0
        self.lane_changes = 0
        self.refused_lane_changes = 0
        self.outcome = WorldOutcome()
        specs = list(inst.vehicles) + self._extra_specs(inst)
        self.vehicles = [
            _Vehicle(
                v.vehicle_id,
                v.s_m,
                self.road.lane_center_d_m(v.lane),
                v.speed_mps,
                v.speed_mps,
                v.length_m,
                v.width_m,
            )
            for v in specs
        ]

    def _extra_specs(self, inst: ScenarioInstance) -> list[VehicleSpec]:
        """``extra_vehicles`` placed every EXTRA_VEHICLE_SPACING_M ahead, alternating lanes."""
        specs: list[VehicleSpec] = []
        k = 0
        s_m = inst.ego_s_m + EXTRA_VEHICLE_FIRST_GAP_M
        while len(specs) < self.config.extra_vehicles and k < 100 * max(
            1, self.config.extra_vehicles
        ):
            lane = k % self.road.lane_count
            k += 1
            if lane == 0 and k > 1:
                s_m += EXTRA_VEHICLE_SPACING_M
            if not self.road.lane_exists(lane, s_m + 30.0) or any(
                v.lane == lane and abs(v.s_m - s_m) < 10.0 for v in inst.vehicles
            ):
                continue
            speed = EXTRA_VEHICLE_SPEED_FACTOR * self.road.speed_limit_mps(lane)
            specs.append(VehicleSpec(EXTRA_VEHICLE_ID_BASE + len(specs), s_m, lane, speed))
        return specs

    @property
    def ego_lane(self) -> int:
        return self.road.lane_at_d(self.ego_d_m)

    def ego_state(self) -> EgoState:
        heading = math.atan2(self.ego_lateral_mps, max(self.ego_speed_mps, 1e-3))
        return EgoState(self.ego_s_m, self.ego_d_m, self.ego_speed_mps, 0.0, heading)

    def agents(self) -> list[Agent]:
        """The vehicles as the planner's Agents; they keep their lane, so their heading and
        lateral speed are 0 (the Agent defaults)."""
        return [
            Agent(v.vehicle_id, v.s_m, v.d_m, v.speed_mps, v.length_m, v.width_m)
            for v in self.vehicles
        ]

    @property
    def accepts_decisions(self) -> bool:
        """The ego is always the planner's to drive."""
        return True

    def scene(self) -> Scene:
        """The planner's input now (the fake perception node publishes the same)."""
        inst = self.instance
        return Scene.build(self.ego_state(), self.agents(), self.road, inst.mission)

    # --- commands ---------------------------------------------------------------------

    def command(self, maneuver: Maneuver) -> bool:
        """The planner's newest maneuver (a lane change starts at most once per command, at
        the next step); True when it asks for a lane change that can start."""
        self.maneuver = Maneuver(maneuver)
        self._command_seq += 1
        if self._lane_change is not None or not self.maneuver.is_lane_change:
            return False
        target = self.ego_lane + self.maneuver.lane_offset
        return 0 <= target < self.road.lane_count and self.road.lane_exists(target, self.ego_s_m)

    # --- stepping ---------------------------------------------------------------------

    def step(self) -> EpisodeOutcome:
        """Advance the world by one step (frozen once the outcome is decided)."""
        if self.outcome.finished:
            return self.outcome.outcome
        dt = self.config.dt_s
        self._step_ego(dt)
        self._step_traffic(dt)
        self.time_s += dt
        self._check_outcome(dt)
        return self.outcome.outcome

    def _step_ego(self, dt: float) -> None:
        if (
            self._lane_change is None
            and self.maneuver.is_lane_change
            and self._command_seq > self._lane_change_seq
        ):
            self._lane_change_seq = self._command_seq
            target = self.ego_lane + self.maneuver.lane_offset
            if 0 <= target < self.road.lane_count and self.road.lane_exists(target, self.ego_s_m):
                self._lane_change = _LaneChange(
                    self.ego_d_m, self.road.lane_center_d_m(target), target
                )
                self.lane_changes += 1
            else:
                self.refused_lane_changes += 1
        limit = self.road.speed_limit_mps(
            self._lane_change.target_lane if self._lane_change else self.ego_lane
        )
        accel, bound = self._longitudinal(limit)
        speed = self.ego_speed_mps + accel * dt
        speed = min(speed, bound) if accel > 0.0 else max(speed, bound) if accel < 0.0 else speed
        self.ego_s_m += 0.5 * (self.ego_speed_mps + speed) * dt
        self.ego_speed_mps = max(0.0, speed)
        self._step_lateral(dt)

    def _longitudinal(self, limit_mps: float) -> tuple[float, float]:
        """(acceleration, speed bound) of the newest maneuver; a lane change keeps running
        under keep-lane maneuvers, at the speed they ask for."""
        cfg = self.config
        if self.maneuver.is_lane_change:
            return cfg.lane_change_accel_mps2, limit_mps
        return {
            Maneuver.KEEP_LANE_ACCELERATE: (cfg.accel_mps2, limit_mps),
            Maneuver.KEEP_LANE_DECELERATE: (-cfg.decel_mps2, 0.0),
            Maneuver.STOP: (-cfg.stop_decel_mps2, 0.0),
        }.get(self.maneuver, (0.0, limit_mps))

    def _step_lateral(self, dt: float) -> None:
        lc = self._lane_change
        if lc is None:
            self.ego_lateral_mps = 0.0
            return
        lc.elapsed_s += dt
        duration = self.config.lane_change_duration_s
        phase = min(lc.elapsed_s / duration, 1.0)
        new_d = lc.start_d_m + (lc.target_d_m - lc.start_d_m) * lateral_progress(
            phase, profile_code(self.config.lane_change_profile)
        )
        self.ego_lateral_mps = (new_d - self.ego_d_m) / dt
        self.ego_d_m = new_d
        if phase >= 1.0:
            self._lane_change = None
            self.ego_lateral_mps = 0.0

    def _step_traffic(self, dt: float) -> None:
        lanes = [self.road.lane_at_d(v.d_m) for v in self.vehicles]
        ego_lane = self.ego_lane
        accels = []
        for i, vehicle in enumerate(self.vehicles):
            if self.config.traffic_model != "idm":
                accels.append(0.0)
                continue
            gap, leader_speed = self._leader_gap(i, lanes, ego_lane)
            accels.append(
                idm_accel_scalar(
                    vehicle.speed_mps, vehicle.desired_mps, gap, leader_speed, FAKE_TRAFFIC_IDM
                )
            )
        kept = []
        for vehicle, accel, lane in zip(self.vehicles, accels, lanes):
            speed = max(0.0, vehicle.speed_mps + accel * dt)
            vehicle.s_m += 0.5 * (vehicle.speed_mps + speed) * dt
            vehicle.speed_mps = speed
            if vehicle.s_m + 0.5 * vehicle.length_m <= self.road.lane_end_s_m(lane):
                kept.append(vehicle)  # vehicles reaching the end of their lane leave
        self.vehicles = kept

    def _leader_gap(self, index: int, lanes: list[int], ego_lane: int) -> tuple[float, float]:
        """Bumper gap and speed of the nearest vehicle (or ego) ahead in the same lane."""
        me = self.vehicles[index]
        best_gap, best_speed = math.inf, 0.0
        for j, other in enumerate(self.vehicles):
            if j != index and lanes[j] == lanes[index] and other.s_m > me.s_m:
                gap = other.s_m - me.s_m - 0.5 * (other.length_m + me.length_m)
                if gap < best_gap:
                    best_gap, best_speed = gap, other.speed_mps
        if ego_lane == lanes[index] and self.ego_s_m > me.s_m:
            gap = self.ego_s_m - me.s_m - 0.5 * (self.config.ego_length_m + me.length_m)
            if gap < best_gap:
                best_gap, best_speed = gap, self.ego_speed_mps
        return best_gap, best_speed

    # --- outcome ----------------------------------------------------------------------

    def _finish(self, outcome: EpisodeOutcome, message: str) -> None:
        self.outcome.outcome = outcome
        self.outcome.message = message
        self.outcome.events.append(f"t={self.time_s:.1f} s: {message}")

    def _check_outcome(self, dt: float) -> None:
        cfg, road, inst = self.config, self.road, self.instance
        lane = self.ego_lane
        front_m = self.ego_s_m + 0.5 * cfg.ego_length_m
        for vehicle in self.vehicles:
            if abs(vehicle.s_m - self.ego_s_m) < 0.5 * (
                vehicle.length_m + cfg.ego_length_m
            ) and abs(vehicle.d_m - self.ego_d_m) < 0.5 * (vehicle.width_m + cfg.ego_width_m):
                return self._finish(
                    EpisodeOutcome.COLLISION,
                    f"collision with vehicle {vehicle.vehicle_id} in lane {lane}",
                )
        self._record_lane_ends(lane)
        mission = inst.mission
        if mission.kind is not MissionKind.DRIVE_ON and mission.target_lane is not None:
            if (
                lane == mission.target_lane
                and mission.open_s_m <= self.ego_s_m <= mission.close_s_m
            ):
                what = (
                    "took the exit"
                    if mission.kind is MissionKind.TAKE_EXIT
                    else "reached the left-turn lane"
                )
                return self._finish(
                    EpisodeOutcome.mission_done(mission.kind),
                    f"ego {what} in lane {lane}, not stuck",
                )
            if lane != mission.target_lane and self.ego_s_m > mission.close_s_m:
                what = (
                    "missed the exit"
                    if mission.kind is MissionKind.TAKE_EXIT
                    else "missed the left turn"
                )
                return self._finish(
                    EpisodeOutcome.mission_missed(mission.kind), f"ego {what} (in lane {lane})"
                )
        if front_m > road.lane_end_s_m(lane) and self._lane_change is None:
            return self._finish(
                EpisodeOutcome.OFF_ROAD,
                f"ego ran off the end of lane {lane} at s={road.lane_end_s_m(lane):.0f} m "
                f"(stuck in the ending lane)",
            )
        self._standing_s = (
            self._standing_s + dt if self.ego_speed_mps < cfg.stuck_speed_mps else 0.0
        )
        if self._standing_s >= cfg.stuck_time_s:
            near_end = road.lane_end_s_m(lane) - front_m < NEAR_LANE_END_M
            where = (
                f"at the end of lane {lane}"
                if near_end
                else f"in lane {lane} at s={self.ego_s_m:.0f} m"
            )
            return self._finish(
                EpisodeOutcome.STUCK, f"ego stuck {where} (standing for {self._standing_s:.0f} s)"
            )
        if mission.kind is MissionKind.DRIVE_ON and self.ego_s_m >= inst.goal_s_m:
            passed = "; ".join(
                f"passed the lane end in lane {int(e['ego_lane'])}"
                for e in self.outcome.lane_ends_passed
            )
            prefix = f"ego {passed}, not stuck; " if passed else "ego "
            return self._finish(
                EpisodeOutcome.GOAL_REACHED,
                f"{prefix}reached s={inst.goal_s_m:.0f} m in lane {lane}",
            )
        if self.time_s >= inst.duration_s:
            return self._finish(
                EpisodeOutcome.TIMEOUT,
                f"timeout after {inst.duration_s:.0f} s at s={self.ego_s_m:.0f} m",
            )
        return None

    def _record_lane_ends(self, lane: int) -> None:
        """Note each lane end the ego's rear has passed, and the lane it was in then."""
        done = {int(e["lane"]) for e in self.outcome.lane_ends_passed}
        rear_m = self.ego_s_m - 0.5 * self.config.ego_length_m
        for index, spec in enumerate(self.road.lanes):
            if index not in done and math.isfinite(spec.end_s_m) and rear_m > spec.end_s_m:
                self.outcome.lane_ends_passed.append(
                    {
                        "lane": index,
                        "end_s_m": spec.end_s_m,
                        "ego_lane": lane,
                        "t_s": round(self.time_s, 2),
                    }
                )
                self.outcome.events.append(
                    f"t={self.time_s:.1f} s: passed the end of lane {index} "
                    f"(s={spec.end_s_m:.0f} m) in lane {lane}"
                )
