"""Typed, frozen, validated configuration of the closed-loop world (docs/evaluation.md).

The world is deliberately *not* the planner's prediction model: its traffic follows IDM
with its own parameters (desired speed = the vehicle's set speed, not its current speed),
reacts to the ego, and changes lanes with MOBIL; the ego executes maneuvers through a
jerk-limited controller. Every number lives here with its unit; invalid values raise
:class:`ConfigError` naming the field, like the planner core's configuration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cormcts_ros.planner.config import LATERAL_PROFILES, ConfigError
from cormcts_ros.worlds.outcome import STUCK_SPEED_MPS, STUCK_WINDOW_S


def _check(condition: bool, key: str, message: str) -> None:
    if not condition:
        raise ConfigError(f"{key}: {message}")


def _positive(value: float, key: str) -> None:
    _check(
        isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0,
        key,
        f"must be a finite number > 0, got {value!r}",
    )


def _non_negative(value: float, key: str) -> None:
    _check(
        isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0,
        key,
        f"must be a finite number >= 0, got {value!r}",
    )


@dataclass(frozen=True)
class IdmParams:
    """Intelligent Driver Model of the world's traffic (Treiber, Hennecke, Helbing 2000)."""

    time_headway_s: float = 1.2  # [s] T: a typical urban driver
    min_gap_m: float = 2.0  # [m] s0: standstill gap
    max_accel_mps2: float = 1.5  # [m/s^2] a
    comfort_decel_mps2: float = 2.0  # [m/s^2] b
    delta: float = 4.0  # [-] acceleration exponent
    max_decel_mps2: float = 8.0  # [m/s^2] physical braking limit (IDM's output is clipped to it)

    def __post_init__(self) -> None:
        for name in (
            "time_headway_s",
            "max_accel_mps2",
            "comfort_decel_mps2",
            "delta",
            "max_decel_mps2",
        ):
            _positive(getattr(self, name), f"world.idm.{name}")
        _non_negative(self.min_gap_m, "world.idm.min_gap_m")


@dataclass(frozen=True)
class MobilParams:
    """MOBIL lane changes of the world's traffic (Kesting, Treiber, Helbing 2007)."""

    politeness: float = 0.3  # [-] p: weight of the other drivers' acceleration changes
    threshold_mps2: float = 0.2  # [m/s^2] a_thr: minimum advantage for a discretionary change
    safe_decel_mps2: float = 4.0  # [m/s^2] b_safe: the new follower must not need to brake harder
    # [m/s^2] a_bias: favours changes to the right (European rule)
    keep_right_bias_mps2: float = 0.1
    min_gap_m: float = 1.0  # [m] bumper-to-bumper gap needed to either side vehicle to start
    interval_s: float = 1.0  # [s] a vehicle reconsiders its lane this often (staggered)
    cooldown_s: float = 4.0  # [s] no new change this soon after one ended
    lane_change_duration_s: float = 3.5  # [s] lateral move of a traffic vehicle, centre to centre
    # [m] no discretionary change into a lane ending within this
    avoid_ending_lane_m: float = 250.0
    # [m] within this of its lane end a vehicle merges whenever safe
    mandatory_merge_m: float = 200.0

    def __post_init__(self) -> None:
        _check(
            isinstance(self.politeness, (int, float)) and 0.0 <= self.politeness <= 1.0,
            "world.mobil.politeness",
            f"must be in [0, 1], got {self.politeness!r}",
        )
        for name in ("safe_decel_mps2", "interval_s", "lane_change_duration_s"):
            _positive(getattr(self, name), f"world.mobil.{name}")
        for name in (
            "threshold_mps2",
            "keep_right_bias_mps2",
            "min_gap_m",
            "cooldown_s",
            "avoid_ending_lane_m",
            "mandatory_merge_m",
        ):
            _non_negative(getattr(self, name), f"world.mobil.{name}")


@dataclass(frozen=True)
class ControllerConfig:
    """The ego's low-level controller: how a Maneuver is executed (docs/evaluation.md).

    The maneuver targets (accelerations, lane-change duration) are those the maneuvers
    are defined with; the execution adds what the planner's prediction does not have:
    a jerk limit, a proportional speed loop, lateral motion that needs forward speed,
    and an AEB-like emergency brake (counted as an intervention).
    """

    accel_mps2: float = 1.0  # [m/s^2] KEEP_LANE_ACCELERATE toward the lane's limit
    decel_mps2: float = 1.5  # [m/s^2] KEEP_LANE_DECELERATE
    stop_decel_mps2: float = 3.0  # [m/s^2] STOP
    # [m/s^2] speed adaptation toward the limit during a lane change
    lane_change_accel_mps2: float = 0.5
    lane_change_duration_s: float = 3.0  # [s] lateral move, centre to centre
    # its shape: one of the planner's LATERAL_PROFILES (maneuvers.lateral_progress)
    lane_change_profile: str = "cosine"
    speed_gain_per_s: float = 1.0  # [1/s] proportional gain of the speed loop (a = k (v_ref - v))
    max_accel_mps2: float = 3.0  # [m/s^2] bound on |a| outside emergency braking
    max_jerk_mps3: float = 5.0  # [m/s^3] bound on |da/dt| outside emergency braking
    # [m/s] below this, lateral progress slows in proportion to speed
    lateral_min_speed_mps: float = 2.0
    aeb_enabled: bool = True  # minimal longitudinal safety (off in tests that check collisions)
    # [m/s^2] AEB engages when stopping in time needs more than this
    aeb_trigger_decel_mps2: float = 3.5
    aeb_release_decel_mps2: float = 1.5  # [m/s^2] AEB releases when the need falls below this
    aeb_decel_mps2: float = 8.0  # [m/s^2] emergency deceleration
    aeb_jerk_mps3: float = 30.0  # [m/s^3] jerk limit while the AEB acts
    aeb_standstill_gap_m: float = 1.0  # [m] the AEB aims to stop this far from the obstacle
    aeb_lateral_margin_m: float = 0.2  # [m] added to half widths to decide "in the ego's path"

    def __post_init__(self) -> None:
        for name in (
            "accel_mps2",
            "decel_mps2",
            "stop_decel_mps2",
            "lane_change_duration_s",
            "speed_gain_per_s",
            "max_accel_mps2",
            "max_jerk_mps3",
            "lateral_min_speed_mps",
            "aeb_trigger_decel_mps2",
            "aeb_release_decel_mps2",
            "aeb_decel_mps2",
            "aeb_jerk_mps3",
        ):
            _positive(getattr(self, name), f"world.controller.{name}")
        for name in ("lane_change_accel_mps2", "aeb_standstill_gap_m", "aeb_lateral_margin_m"):
            _non_negative(getattr(self, name), f"world.controller.{name}")
        _check(
            isinstance(self.aeb_enabled, bool), "world.controller.aeb_enabled", "must be a boolean"
        )
        _check(
            self.lane_change_profile in LATERAL_PROFILES,
            "world.controller.lane_change_profile",
            f"must be one of {LATERAL_PROFILES}, got {self.lane_change_profile!r}",
        )
        _check(
            self.aeb_release_decel_mps2 < self.aeb_trigger_decel_mps2,
            "world.controller.aeb_release_decel_mps2",
            "must be below aeb_trigger_decel_mps2 (hysteresis)",
        )
        for name in ("accel_mps2", "decel_mps2", "stop_decel_mps2"):
            _check(
                getattr(self, name) <= self.max_accel_mps2,
                f"world.controller.{name}",
                "must not exceed max_accel_mps2",
            )


@dataclass(frozen=True)
class WorldConfig:
    """The closed-loop world: time step, traffic models, ego, sensing, episode-ending rules."""

    dt_s: float = 0.1  # [s] fixed world step
    idm: IdmParams = field(default_factory=IdmParams)
    mobil: MobilParams = field(default_factory=MobilParams)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    ego_length_m: float = 4.5  # [m]
    ego_width_m: float = 1.8  # [m]
    sensing_ahead_m: float = 200.0  # [m] vehicles farther ahead are not given to the planner
    sensing_behind_m: float = 100.0  # [m] vehicles farther behind are not given to the planner
    # stuck: a mean speed below stuck_speed_mps over the last stuck_time_s (SUMO's test)
    stuck_speed_mps: float = STUCK_SPEED_MPS  # [m/s]
    stuck_time_s: float = STUCK_WINDOW_S  # [s]
    # [m] the ego's box may stick out of the mission lane by this
    mission_lane_tolerance_m: float = 0.1
    # [m] zipper merging: within this of the end of an ending lane, the vehicle behind a
    # merging vehicle in the lane it merges into lets it in (0 = nobody does)
    zipper_distance_m: float = 50.0
    # [m/s^2] the most a vehicle brakes to let a merging vehicle in
    zipper_yield_decel_mps2: float = 2.0
    # [s] ...and stands waiting for one merging vehicle at most this long, then drives on
    zipper_patience_s: float = 5.0
    # False: non-reactive traffic - the other vehicles drive as if the ego were not there
    # (they follow, change lanes and zip among themselves), like a replay of traffic
    # recorded without the ego: a stress test of the ego's own safety
    traffic_reacts_to_ego: bool = True

    def __post_init__(self) -> None:
        _check(
            isinstance(self.traffic_reacts_to_ego, bool),
            "world.traffic_reacts_to_ego",
            f"must be a boolean, got {self.traffic_reacts_to_ego!r}",
        )
        _check(
            isinstance(self.dt_s, (int, float)) and 0.005 <= self.dt_s <= 0.5,
            "world.dt_s",
            f"must be in [0.005, 0.5] s, got {self.dt_s!r}",
        )
        for name in (
            "ego_length_m",
            "ego_width_m",
            "sensing_ahead_m",
            "sensing_behind_m",
            "stuck_speed_mps",
            "stuck_time_s",
        ):
            _positive(getattr(self, name), f"world.{name}")
        _non_negative(self.mission_lane_tolerance_m, "world.mission_lane_tolerance_m")
        _non_negative(self.zipper_distance_m, "world.zipper_distance_m")
        _positive(self.zipper_yield_decel_mps2, "world.zipper_yield_decel_mps2")
        _non_negative(self.zipper_patience_s, "world.zipper_patience_s")
