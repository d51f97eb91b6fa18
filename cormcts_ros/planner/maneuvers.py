"""The six maneuvers of the paper and the ego's kinematics under each.

Kinematics (all values from :class:`ManeuverConfig`):

- KEEP_LANE_ACCELERATE: a = +accel_mps2 until the lane's speed limit, then hold it.
- KEEP_LANE_SAME_SPEED: a = 0.
- KEEP_LANE_DECELERATE: a = -decel_mps2 until standstill.
- STOP: a = -stop_decel_mps2 until standstill, then stand.
- CHANGE_LANE_LEFT / RIGHT: lateral move to the neighbouring lane's centre over
  lane_change_duration_s T with the executor's profile (``lane_change_profile``: cosine,
  peak lateral acceleration pi^2/2 * W / T^2, or minimum jerk, 10/sqrt(3) * W / T^2);
  longitudinally toward the target lane's speed (its limit, capped by
  the slowest vehicle ahead in it: ``StepModel.merge_speed_mps``), at
  +lane_change_accel_mps2 up to it or -decel_mps2 down to it.

Longitudinal motion is closed form (constant acceleration with a speed bound), so one
step costs a handful of arithmetic operations per sample. The motion functions are shared
math (:func:`jitable`): the search's compiled step uses the same ones.
"""

from __future__ import annotations

import enum
import math

from cormcts_ros.planner.backends.shared import jitable
from cormcts_ros.planner.config import LATERAL_PROFILES

COSINE_PROFILE = LATERAL_PROFILES.index("cosine")  # codes of the lateral profiles
MINIMUM_JERK_PROFILE = LATERAL_PROFILES.index("minimum_jerk")
# peak |d''| T^2 / |d1 - d0| of each profile
COSINE_PEAK_FACTOR = 0.5 * math.pi * math.pi
MINIMUM_JERK_PEAK_FACTOR = 10.0 / math.sqrt(3.0)
PHASE_BISECTION_STEPS = 60  # [-] halvings when inverting a profile (1e-18 of the phase)


class Maneuver(enum.IntEnum):
    """The paper's action space A (the order is the order of publication)."""

    CHANGE_LANE_LEFT = 0
    CHANGE_LANE_RIGHT = 1
    KEEP_LANE_ACCELERATE = 2
    KEEP_LANE_SAME_SPEED = 3
    KEEP_LANE_DECELERATE = 4
    STOP = 5

    @property
    def lane_offset(self) -> int:
        """Lane index change this maneuver makes (+1 = one lane to the left)."""
        if self is Maneuver.CHANGE_LANE_LEFT:
            return 1
        if self is Maneuver.CHANGE_LANE_RIGHT:
            return -1
        return 0

    @property
    def is_lane_change(self) -> bool:
        return self.lane_offset != 0


ALL_MANEUVERS: tuple[Maneuver, ...] = tuple(Maneuver)
KEEP_LANE_MANEUVERS: frozenset[Maneuver] = frozenset(
    {Maneuver.KEEP_LANE_ACCELERATE, Maneuver.KEEP_LANE_SAME_SPEED, Maneuver.KEEP_LANE_DECELERATE}
)


@jitable
def holds_speed(v0_mps: float, accel_mps2: float, bound_mps: float) -> bool:
    """Whether :func:`bounded_motion_at` keeps ``v0`` (no acceleration, or the bound reached)."""
    return (
        accel_mps2 == 0.0
        or (accel_mps2 > 0.0 and v0_mps >= bound_mps)
        or (accel_mps2 < 0.0 and v0_mps <= bound_mps)
    )


@jitable
def bounded_motion_at(
    s0_m: float, v0_mps: float, accel_mps2: float, bound_mps: float, time_s: float
) -> tuple[float, float, float]:
    """(s, v, a) at ``time_s`` of constant acceleration from (s0, v0) until the speed reaches
    ``bound_mps``, then holding it.

    ``accel_mps2`` may be negative (then ``bound_mps`` is a lower bound, e.g. 0).
    """
    if holds_speed(v0_mps, accel_mps2, bound_mps):
        return s0_m + v0_mps * time_s, v0_mps, 0.0
    t_reach = (bound_mps - v0_mps) / accel_mps2  # > 0
    t_acc = t_reach if t_reach < time_s else time_s
    s_m = s0_m + v0_mps * t_acc + 0.5 * accel_mps2 * t_acc * t_acc + bound_mps * (time_s - t_acc)
    return s_m, v0_mps + accel_mps2 * t_acc, accel_mps2 if time_s < t_reach else 0.0


@jitable
def lateral_progress(phase: float, profile: int) -> float:
    """Fraction of a lane change's lateral move done at ``phase`` = t / T (clamped to [0, 1]):
    the one definition of the lateral profile, for the planner and for the worlds' executors."""
    u = min(max(phase, 0.0), 1.0)
    if profile == MINIMUM_JERK_PROFILE:
        return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
    return 0.5 * (1.0 - math.cos(math.pi * u))


@jitable
def lateral_offset_m(
    d0_m: float, d1_m: float, duration_s: float, time_s: float, profile: int
) -> float:
    """Lateral position at ``time_s`` of the move from d0 to d1 over ``duration_s``."""
    if d0_m == d1_m:
        return d0_m
    return d0_m + (d1_m - d0_m) * lateral_progress(time_s / duration_s, profile)


@jitable
def lateral_peak_mps2(d0_m: float, d1_m: float, duration_s: float, profile: int) -> float:
    """Peak |lateral acceleration| of :func:`lateral_offset_m`: factor |d1 - d0| / T^2."""
    if d0_m == d1_m:
        return 0.0
    factor = MINIMUM_JERK_PEAK_FACTOR if profile == MINIMUM_JERK_PROFILE else COSINE_PEAK_FACTOR
    return factor * abs(d1_m - d0_m) / (duration_s * duration_s)


def phase_at_progress(progress: float, profile: int) -> float:
    """The phase t / T at which :func:`lateral_progress` reaches ``progress`` (both rise
    monotonically from 0 to 1)."""
    target = min(max(progress, 0.0), 1.0)
    low, high = 0.0, 1.0
    for _ in range(PHASE_BISECTION_STEPS):
        middle = 0.5 * (low + high)
        if lateral_progress(middle, profile) < target:
            low = middle
        else:
            high = middle
    return high


def profile_code(name: str) -> int:
    """The code of a lateral profile named in :data:`LATERAL_PROFILES`."""
    return LATERAL_PROFILES.index(name)
