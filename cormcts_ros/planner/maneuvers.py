"""The six maneuvers of the paper and the ego's kinematics under each.

Kinematics (all values from :class:`ManeuverConfig`):

- KEEP_LANE_ACCELERATE: a = +accel_mps2 until the lane's speed limit, then hold it.
- KEEP_LANE_SAME_SPEED: a = 0.
- KEEP_LANE_DECELERATE: a = -decel_mps2 until standstill.
- STOP: a = -stop_decel_mps2 until standstill, then stand.
- CHANGE_LANE_LEFT / RIGHT: lateral move to the neighbouring lane's centre with a
  cosine profile over lane_change_duration_s (peak lateral acceleration
  pi^2/2 * W / T^2); longitudinally toward the target lane's speed (its limit, capped by
  the slowest vehicle ahead in it: ``StepEvaluator.merge_speed_mps``), at
  +lane_change_accel_mps2 up to it or -decel_mps2 down to it.

Longitudinal motion is closed form (constant acceleration with a speed bound), sampled
at sample_dt_s, so one call builds the whole step with a handful of numpy operations.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np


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
    {Maneuver.KEEP_LANE_ACCELERATE, Maneuver.KEEP_LANE_SAME_SPEED, Maneuver.KEEP_LANE_DECELERATE})


@dataclass(frozen=True)
class EgoTrajectory:
    """The ego sampled over one maneuver step (samples at t0 + k*dt, k = 1..n)."""

    s_m: np.ndarray
    d_m: np.ndarray
    speed_mps: np.ndarray
    accel_mps2: np.ndarray  # longitudinal acceleration at each sample
    peak_lat_accel_mps2: float  # peak lateral acceleration of the lateral profile


def bounded_motion(s0_m: float, v0_mps: float, accel_mps2: float, bound_mps: float,
                   times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Constant acceleration from (s0, v0) until the speed reaches ``bound_mps``, then hold.

    ``accel_mps2`` may be negative (then ``bound_mps`` is a lower bound, e.g. 0).
    Returns (s, v, a) at ``times_s``.
    """
    if accel_mps2 == 0.0 or (accel_mps2 > 0.0 and v0_mps >= bound_mps) or (accel_mps2 < 0.0 and v0_mps <= bound_mps):
        v = np.full_like(times_s, v0_mps)
        return s0_m + v0_mps * times_s, v, np.zeros_like(times_s)
    t_reach = (bound_mps - v0_mps) / accel_mps2  # > 0
    t_acc = np.minimum(times_s, t_reach)
    v = v0_mps + accel_mps2 * t_acc
    s = s0_m + v0_mps * t_acc + 0.5 * accel_mps2 * t_acc * t_acc + bound_mps * (times_s - t_acc)
    a = np.where(times_s < t_reach, accel_mps2, 0.0)
    return s, v, a


def lateral_profile(d0_m: float, d1_m: float, duration_s: float, times_s: np.ndarray) -> tuple[np.ndarray, float]:
    """Cosine lateral move from d0 to d1 over ``duration_s``; returns (d, peak |a_lat|)."""
    if d0_m == d1_m:
        return np.full_like(times_s, d0_m), 0.0
    phase = np.minimum(times_s / duration_s, 1.0)
    d = d0_m + (d1_m - d0_m) * 0.5 * (1.0 - np.cos(math.pi * phase))
    return d, lateral_peak_mps2(d0_m, d1_m, duration_s)


def lateral_peak_mps2(d0_m: float, d1_m: float, duration_s: float) -> float:
    """Peak |lateral acceleration| of :func:`lateral_profile`: pi^2/2 |d1 - d0| / T^2."""
    if d0_m == d1_m:
        return 0.0
    return 0.5 * math.pi * math.pi * abs(d1_m - d0_m) / (duration_s * duration_s)


def bounded_position_m(s0_m: float, v0_mps: float, accel_mps2: float, bound_mps: float, time_s: float) -> float:
    """Scalar :func:`bounded_motion` position at one time (cheap, for feasibility checks)."""
    if accel_mps2 == 0.0 or (accel_mps2 > 0.0 and v0_mps >= bound_mps) or (accel_mps2 < 0.0 and v0_mps <= bound_mps):
        return s0_m + v0_mps * time_s
    t_acc = min(time_s, (bound_mps - v0_mps) / accel_mps2)
    return s0_m + v0_mps * t_acc + 0.5 * accel_mps2 * t_acc * t_acc + bound_mps * (time_s - t_acc)
