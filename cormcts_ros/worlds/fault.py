"""Who was at fault in a collision of the ego with another vehicle (every world's rule).

Judged at the first colliding step, in this order:

1. ``ego_lane_change``: the ego was changing lanes, or moving sideways faster than
   ``LATERAL_MOTION_MPS`` - the ego's fault; except when the other vehicle came from
   behind on the side the ego is moving away from (a follower in the lane the ego leaves
   ran into it): then rules 4-6 decide, as for an ego that kept its lane.
2. ``other_cut_in``: the other vehicle moved sideways toward the ego faster than
   ``LATERAL_MOTION_MPS`` - not the ego's fault.
3. ``ego_rear_end``: the other vehicle was ahead of the ego - the ego ran into it.
4. ``ego_cut_in``: the other vehicle came from behind within ``CUT_IN_RESPONSIBILITY_S`` of
   the end of the ego's last lane change, and it was in that lane before the ego's change
   began - the ego cut in front of it (RSS: who cuts in owns the gap it leaves). One that
   changed into the lane itself since then followed the ego in: rules 5-6 decide.
5. ``ego_hard_brake``: the other vehicle came from behind while the ego braked harder than
   ``REAR_END_MAX_EGO_DECEL_MPS2`` in the last ``BRAKE_WINDOW_S`` - a brake check.
6. ``rear_ended`` (the other vehicle does not react to the ego: a replay, the own world's
   non-reactive traffic) or ``rear_ended_reactive``: a follower drove into an ego that kept
   its lane and braked gently - not the ego's fault.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

LATERAL_MOTION_MPS = 0.3  # [m/s] moving sideways faster than this counts as changing lanes
# [s] a follower that hits the ego this soon after its lane change ended was cut off
CUT_IN_RESPONSIBILITY_S = 3.0
REAR_END_MAX_EGO_DECEL_MPS2 = 3.0  # [m/s^2] harder ego braking than this is the ego's fault
BRAKE_WINDOW_S = 1.0  # [s] ... when it happened this long before the impact (a reaction time)


@dataclass(frozen=True)
class EgoAtImpact:
    """The ego at the colliding step, with what it did just before."""

    s_m: float
    d_m: float
    lateral_speed_mps: float
    changing_lane: bool
    hardest_braking_mps2: float  # [m/s^2] >= 0, over the last BRAKE_WINDOW_S
    since_lane_change_s: float  # [s] since its last lane change ended (inf: none)
    target_d_m: float | None = None  # centre of the lane it is changing to (None: none)
    # [s] since that last completed lane change began (inf: none)
    since_lane_change_start_s: float = math.inf


@dataclass(frozen=True)
class OtherAtImpact:
    """The vehicle the ego collided with, at the colliding step."""

    s_m: float
    d_m: float
    lateral_speed_mps: float
    reacts_to_ego: bool
    # [s] since its own last lane change ended (0: changing now; inf: none, or not known)
    since_lane_change_s: float = math.inf


class EgoMotionMemory:
    """What the ego did lately, updated every world step: its hardest braking over the last
    ``BRAKE_WINDOW_S`` and when its last lane change ended."""

    def __init__(self) -> None:
        self._accel: deque[tuple[float, float]] = deque()  # (time [s], accel [m/s^2])
        self._changing = False
        self._start_s = -math.inf  # of the lane change under way, or of the last one
        self._last_start_s = -math.inf  # of the last completed lane change
        self._last_end_s = -math.inf

    def update(self, time_s: float, accel_mps2: float, changing_lane: bool) -> None:
        self._accel.append((time_s, accel_mps2))
        while self._accel and time_s - self._accel[0][0] > BRAKE_WINDOW_S + 1e-9:
            self._accel.popleft()
        if changing_lane and not self._changing:
            self._start_s = time_s
        if self._changing and not changing_lane:
            self._last_start_s, self._last_end_s = self._start_s, time_s
        self._changing = changing_lane

    def hardest_braking_mps2(self) -> float:
        """[m/s^2] >= 0 over the last BRAKE_WINDOW_S."""
        return max([0.0] + [-a for _, a in self._accel])

    def since_lane_change_s(self, time_s: float) -> float:
        """[s] since the ego's last lane change ended (inf: none has)."""
        return time_s - self._last_end_s

    def since_lane_change_start_s(self, time_s: float) -> float:
        """[s] since the ego's last completed lane change began (inf: none has ended)."""
        return time_s - self._last_start_s


def _left_behind(ego: EgoAtImpact, other: OtherAtImpact) -> bool:
    """The other vehicle is behind the ego on the side it is moving away from (in the lane it
    leaves) and not itself moving that way (faster than ``LATERAL_MOTION_MPS``)."""
    if other.s_m >= ego.s_m:
        return False
    if ego.target_d_m is not None:
        toward = math.copysign(1.0, ego.target_d_m - ego.d_m)
    elif abs(ego.lateral_speed_mps) > LATERAL_MOTION_MPS:
        toward = math.copysign(1.0, ego.lateral_speed_mps)
    else:
        return False
    behind_side = (other.d_m - ego.d_m) * toward <= 0.0
    return behind_side and other.lateral_speed_mps * toward <= LATERAL_MOTION_MPS


def classify_collision(ego: EgoAtImpact, other: OtherAtImpact) -> tuple[str, bool]:
    """(kind, ego at fault) of a collision (module docstring)."""
    if (ego.changing_lane or abs(ego.lateral_speed_mps) > LATERAL_MOTION_MPS) and not (
        _left_behind(ego, other)
    ):
        return "ego_lane_change", True
    side = ego.d_m - other.d_m
    toward_ego = (
        other.lateral_speed_mps * math.copysign(1.0, side)
        if side != 0.0
        else abs(other.lateral_speed_mps)
    )
    if toward_ego > LATERAL_MOTION_MPS:
        return "other_cut_in", False
    if other.s_m > ego.s_m:
        return "ego_rear_end", True
    if (
        ego.since_lane_change_s < CUT_IN_RESPONSIBILITY_S
        and other.since_lane_change_s > ego.since_lane_change_start_s
    ):
        return "ego_cut_in", True
    if ego.hardest_braking_mps2 > REAR_END_MAX_EGO_DECEL_MPS2:
        return "ego_hard_brake", True
    return ("rear_ended_reactive" if other.reacts_to_ego else "rear_ended"), False
