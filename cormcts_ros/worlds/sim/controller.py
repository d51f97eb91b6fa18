"""The ego's low-level controller: executes the planner's Maneuver in the world.

Longitudinal: each maneuver sets a desired acceleration (a proportional speed loop toward
the maneuver's speed reference, bounded by the maneuver's acceleration), which is then
jerk-limited and bounded:

- KEEP_LANE_ACCELERATE: toward the lane's speed limit at up to ``accel_mps2``.
- KEEP_LANE_SAME_SPEED: hold the speed the ego had when the decision arrived (a = 0 from
  then on, as the maneuver is defined; re-captured at every decision).
- KEEP_LANE_DECELERATE / STOP: brake at ``decel_mps2`` / ``stop_decel_mps2`` to standstill,
  easing off near standstill so the stop itself respects the jerk limit.
- CHANGE_LANE_LEFT / RIGHT: toward the target lane's limit at up to ``lane_change_accel_mps2``.

Lateral: a lane change starts when a lane-change decision arrives and no change is in
progress; it follows a cosine profile over ``lane_change_duration_s``. While it is in
progress, a lane-change decision in the *same* direction continues it (one change per
run of decisions), one in the *opposite* direction aborts it: the ego moves back to the
origin lane's centre on a new cosine from its current lateral position, over
``lane_change_duration_s * sqrt(fraction travelled)`` (which keeps the peak lateral
acceleration of a full change; the lateral speed restarts from 0). An abort is final:
while returning, lane-change decisions are ignored until the ego is back in the origin
lane. Aborts are counted (``lane_change_aborts``); they do not count as lane changes.
Lateral progress is scaled by min(1, v / lateral_min_speed_mps): a car cannot move
sideways while standing. The controller does NOT check the target lane: a change into an
occupied gap, off the road edge or into an ending lane is executed, and the world
detects the collision / off-road.

Minimal longitudinal safety (AEB-like, ``aeb_enabled``): when stopping behind the nearest
obstacle in the ego's path (a vehicle, or the end of the ego's lane) would need more
than ``aeb_trigger_decel_mps2``, the controller brakes at ``aeb_decel_mps2`` with jerk
limit ``aeb_jerk_mps3`` until the need falls below ``aeb_release_decel_mps2``. Each
intervention is counted (``aeb_interventions``; re-engagements within AEB_EVENT_GAP_S of
a release belong to the same intervention). It does not steer and does not look
sideways, so side-swipes and cut-ins in front of fast followers stay possible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cormcts_ros.planner.maneuvers import Maneuver, lateral_progress, profile_code
from cormcts_ros.planner.road import Road
from cormcts_ros.worlds.sim.config import ControllerConfig

BRAKE_HOLD_SPEED_MPS = 0.05  # [m/s] below this the controller holds the brakes (the AEB releases)
# [m] closer than this to the standstill gap, any closing speed triggers the AEB
MIN_STOP_DISTANCE_M = 0.05
PHASE_EPS = 1e-9  # [-] a lane change this close to its end is complete (float round-off)
# [s] an engagement this soon after the last release is the same intervention
AEB_EVENT_GAP_S = 2.0
HEADING_MIN_SPEED_MPS = 0.1  # [m/s] headings of slower vehicles use this speed (no 0/0)


@dataclass(frozen=True)
class PathObstacle:
    """The nearest thing ahead in the ego's path: bumper-to-bumper gap and its speed."""

    gap_m: float
    speed_mps: float
    kind: str = "vehicle"  # "vehicle" or "lane_end"


def lateral_position_m(
    d_from_m: float, d_to_m: float, phase: float, profile: str = "cosine"
) -> float:
    """d(phase) from d_from to d_to along the lateral ``profile`` (the planner's one
    definition, :func:`~cormcts_ros.planner.maneuvers.lateral_progress`), phase in [0, 1]."""
    return d_from_m + (d_to_m - d_from_m) * lateral_progress(phase, profile_code(profile))


def heading_from_speeds_rad(lateral_speed_mps: Any, speed_mps: Any) -> Any:
    """Heading relative to the road [rad] of a vehicle moving with these longitudinal and
    lateral speeds (scalars or numpy arrays): atan2(lateral, longitudinal)."""
    return np.arctan2(lateral_speed_mps, np.maximum(speed_mps, HEADING_MIN_SPEED_MPS))


def required_decel_mps2(
    obstacle: PathObstacle | None, speed_mps: float, standstill_gap_m: float
) -> float:
    """Constant deceleration that stops the closing motion ``standstill_gap_m`` short of the
    obstacle."""
    if obstacle is None:
        return 0.0
    closing = speed_mps - max(obstacle.speed_mps, 0.0)
    if closing <= 0.0:
        return 0.0
    distance = obstacle.gap_m - standstill_gap_m
    if distance <= MIN_STOP_DISTANCE_M:
        return math.inf  # already at (or inside) the standstill gap and still closing in
    return closing * closing / (2.0 * distance)


class EgoController:
    """State and control of the ego (road frame: s along, d left, lane 0 rightmost)."""

    def __init__(
        self, road: Road, config: ControllerConfig, s_m: float, d_m: float, speed_mps: float
    ) -> None:
        self.road = road
        self.config = config
        self.s_m = s_m
        self.d_m = d_m
        self.speed_mps = max(speed_mps, 0.0)
        self.accel_mps2 = 0.0
        self.lateral_speed_mps = 0.0
        self.lane = road.lane_at_d(d_m)  # reference lane: the lane driven in, or changed to
        self.maneuver = Maneuver.KEEP_LANE_SAME_SPEED
        self.hold_speed_mps = self.speed_mps
        self.lc_from_d_m = d_m
        self.lc_to_d_m = d_m
        self.lc_phase: float | None = None  # None when no lane change is in progress
        self.lc_duration_s = config.lane_change_duration_s  # [s] of the lateral move in progress
        self.lc_direction = 0  # +1 left, -1 right: the direction of the lateral move in progress
        self.lc_aborting = False  # the move in progress returns to the origin lane
        self.lane_changes_started = 0
        self.lane_change_aborts = 0
        self.aeb_active = False
        self.aeb_interventions = 0
        self.aeb_time_s = 0.0
        self._aeb_released_s = -math.inf  # controller time of the last AEB release
        self._time_s = 0.0

    # --- commands -----------------------------------------------------------------------

    @property
    def changing_lane(self) -> bool:
        return self.lc_phase is not None

    def command(self, maneuver: Maneuver) -> bool:
        """Take a new decision; returns True when it started a lane change."""
        if maneuver is Maneuver.KEEP_LANE_SAME_SPEED:
            self.hold_speed_mps = self.speed_mps
        self.maneuver = maneuver
        if not maneuver.is_lane_change:
            return False
        if self.changing_lane:
            if maneuver.lane_offset == -self.lc_direction and not self.lc_aborting:
                self._abort_lane_change()
            return False
        self.lane += maneuver.lane_offset
        self._start_lateral_move(
            self.lane_center_or_outside_m(self.lane),
            maneuver.lane_offset,
            self.config.lane_change_duration_s,
        )
        self.lane_changes_started += 1
        return True

    def _start_lateral_move(self, to_d_m: float, direction: int, duration_s: float) -> None:
        self.lc_from_d_m = self.d_m
        self.lc_to_d_m = to_d_m
        self.lc_direction = direction
        self.lc_duration_s = duration_s
        self.lc_phase = 0.0

    def _abort_lane_change(self) -> None:
        """Reverse the running lane change: back to the origin lane from the current position."""
        full_m = abs(self.lc_to_d_m - self.lc_from_d_m)
        self.lane -= self.lc_direction
        origin_d_m = self.lane_center_or_outside_m(self.lane)
        travelled = min(1.0, abs(self.d_m - origin_d_m) / full_m) if full_m > 0.0 else 0.0
        self.lane_change_aborts += 1
        if travelled <= PHASE_EPS:  # had not moved yet: nothing to undo
            self.lc_phase = None
            self.lc_direction = 0
            self.d_m = origin_d_m
            return
        self._start_lateral_move(
            origin_d_m,
            -self.lc_direction,
            self.config.lane_change_duration_s * math.sqrt(travelled),
        )
        self.lc_aborting = True

    def lane_center_or_outside_m(self, lane: int) -> float:
        """Centre of ``lane``; for a lane beyond the road edge, one lane width further out."""
        road = self.road
        if 0 <= lane < road.lane_count:
            return road.lane_center_d_m(lane)
        if lane < 0:
            return road.lane_center_d_m(0) + lane * road.lanes[0].width_m
        last = road.lane_count - 1
        return road.lane_center_d_m(last) + (lane - last) * road.lanes[last].width_m

    # --- longitudinal -------------------------------------------------------------------

    def _limit_mps(self) -> float:
        return self.road.speed_limit_mps(self.lane)

    def maneuver_accel_mps2(self) -> float:
        """Desired acceleration of the current maneuver, before jerk limiting and AEB."""
        c, v, m = self.config, self.speed_mps, self.maneuver
        k = c.speed_gain_per_s
        if m is Maneuver.KEEP_LANE_ACCELERATE:
            return min(max(k * (self._limit_mps() - v), -c.decel_mps2), c.accel_mps2)
        if m is Maneuver.KEEP_LANE_SAME_SPEED:
            return min(max(k * (self.hold_speed_mps - v), -c.decel_mps2), c.accel_mps2)
        if m is Maneuver.KEEP_LANE_DECELERATE:
            return self._smooth_stop(-c.decel_mps2, c.max_jerk_mps3)
        if m is Maneuver.STOP:
            return self._smooth_stop(-c.stop_decel_mps2, c.max_jerk_mps3)
        return min(max(k * (self._limit_mps() - v), -c.decel_mps2), c.lane_change_accel_mps2)

    def _smooth_stop(self, accel_mps2: float, jerk_mps3: float) -> float:
        """Ease a deceleration off near standstill: |a| <= sqrt(2 j v) lets it reach 0 at v = 0."""
        return max(accel_mps2, -math.sqrt(2.0 * jerk_mps3 * max(self.speed_mps, 0.0)))

    def _update_aeb(self, obstacle: PathObstacle | None) -> None:
        c = self.config
        if not c.aeb_enabled:
            self.aeb_active = False
            return
        need = required_decel_mps2(obstacle, self.speed_mps, c.aeb_standstill_gap_m)
        if not self.aeb_active and need > c.aeb_trigger_decel_mps2:
            self.aeb_active = True
            if self._time_s - self._aeb_released_s > AEB_EVENT_GAP_S:
                self.aeb_interventions += 1
        elif self.aeb_active and (
            need < c.aeb_release_decel_mps2 or self.speed_mps < BRAKE_HOLD_SPEED_MPS
        ):
            self.aeb_active = False
            self._aeb_released_s = self._time_s

    # --- the step -----------------------------------------------------------------------

    def step(self, dt_s: float, obstacle: PathObstacle | None = None) -> None:
        """Advance the ego by ``dt_s`` given the nearest obstacle in its path (for the AEB)."""
        c = self.config
        self._update_aeb(obstacle)
        emergency = self.aeb_active or self.accel_mps2 < -c.max_accel_mps2 - 1e-9
        jerk = c.aeb_jerk_mps3 if emergency else c.max_jerk_mps3
        lowest = -c.aeb_decel_mps2 if emergency else -c.max_accel_mps2
        desired = (
            self._smooth_stop(-c.aeb_decel_mps2, jerk)
            if self.aeb_active
            else self.maneuver_accel_mps2()
        )
        step = min(max(desired - self.accel_mps2, -jerk * dt_s), jerk * dt_s)
        self.accel_mps2 = min(max(self.accel_mps2 + step, lowest), c.max_accel_mps2)
        if self.aeb_active:
            self.aeb_time_s += dt_s
        v_next = max(self.speed_mps + self.accel_mps2 * dt_s, 0.0)
        self.s_m += 0.5 * (self.speed_mps + v_next) * dt_s
        self.speed_mps = v_next
        self._step_lateral(dt_s)
        self._time_s += dt_s

    def _step_lateral(self, dt_s: float) -> None:
        if self.lc_phase is None:
            self.lateral_speed_mps = 0.0
            return
        c = self.config
        progress = min(1.0, self.speed_mps / c.lateral_min_speed_mps)
        self.lc_phase = min(1.0, self.lc_phase + progress * dt_s / self.lc_duration_s)
        if self.lc_phase > 1.0 - PHASE_EPS:
            self.lc_phase = 1.0
        d_next = lateral_position_m(
            self.lc_from_d_m, self.lc_to_d_m, self.lc_phase, c.lane_change_profile
        )
        self.lateral_speed_mps = (d_next - self.d_m) / dt_s
        self.d_m = d_next
        if self.lc_phase >= 1.0:
            self.lc_phase = None
            self.d_m = self.lc_to_d_m
            self.lc_direction = 0
            self.lc_aborting = False

    @property
    def heading_rad(self) -> float:
        """Heading relative to the road, from the lateral and longitudinal speeds."""
        return float(heading_from_speeds_rad(self.lateral_speed_mps, self.speed_mps))
