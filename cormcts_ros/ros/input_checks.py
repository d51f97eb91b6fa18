"""Checks of the node's inputs beyond decoding: stamps against the node clock, ego plausibility,
clock jumps, and the bounds an object must keep (pure; no rclpy).

Stamps: an input's age is ``now - header stamp`` on the node clock (not less than its age
since arrival). A stamp of zero is no stamp; one more than ``stamp_tolerance_s`` in the
future (clock offset between machines) is rejected; one older than the stale timeout is
stale. Clock jumps are seen from tick to tick (:class:`ClockMonitor`): after a backward jump
every input received before it is stale; after a forward jump the inputs' ages grow past
the stale timeout by themselves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cormcts_ros.planner import ConfigError, EgoState, Road, RoadFrame
from msg_adapters.objects import ObjectLimits

NS_PER_S = 1e9  # [ns/s]
# [s] a tick-to-tick step of the node clock this much longer than the wall clock's step (or
# any step back) is a clock jump, not scheduling jitter
MIN_CLOCK_JUMP_S = 1.0


@dataclass(frozen=True)
class InputChecks:
    """Bounds and windows of the node's input checks (parameters ``input.<field>``)."""

    # [s] stamps up to this far ahead of the node clock are accepted (clock offset between hosts)
    stamp_tolerance_s: float = 0.2
    # [-] more than this share of an object list dropped: the list as a whole is unusable
    max_dropped_fraction: float = 0.5
    # [-] the nearest objects kept per list (relevance filter; farther ones are not decoded)
    max_objects: int = 128
    range_ahead_m: float = 300.0  # [m] objects farther ahead of the ego are not relevant
    range_behind_m: float = 150.0  # [m] objects farther behind the ego are not relevant
    # [m] objects farther than this outside the road's outer edges are not relevant
    lateral_margin_m: float = 10.0
    max_object_length_m: float = 40.0  # [m] a longer object is a perception error
    max_object_width_m: float = 6.0  # [m] a wider object is a perception error
    max_object_speed_mps: float = 100.0  # [m/s] a faster object (or ego) is a perception error
    # [m] an object or ego beyond this world coordinate is a perception error
    max_abs_coordinate_m: float = 1.0e7
    # [m/s] the ego driving backwards faster than this: the planner plans forward driving only
    max_reverse_speed_mps: float = 0.5
    # [m] the ego moving this much farther than its speed explains between two odometry
    # messages is a localization jump (WARN; the planner's kept tree is dropped)
    max_ego_jump_m: float = 5.0

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"input.{name}: must be a finite number >= 0, got {value!r}")
        if not 0.0 <= self.max_dropped_fraction <= 1.0:
            raise ConfigError(
                f"input.max_dropped_fraction: must be in [0, 1], got {self.max_dropped_fraction}"
            )
        if self.max_objects < 1:
            raise ConfigError(f"input.max_objects: must be >= 1, got {self.max_objects}")

    def object_limits(self) -> ObjectLimits:
        return ObjectLimits(
            self.max_object_length_m,
            self.max_object_width_m,
            self.max_object_speed_mps,
            self.max_abs_coordinate_m,
        )


def stamp_age_s(
    name: str, stamp_ns: int, now_ns: int, stale_s: float, tolerance_s: float
) -> tuple[float, str | None]:
    """(age [s] of a header stamp on the node clock, the problem with it or None)."""
    if stamp_ns <= 0:
        return math.inf, f"{name}: header stamp is zero (no stamp)"
    age_s = (now_ns - stamp_ns) / NS_PER_S
    if age_s < -tolerance_s:
        return age_s, (f"{name}: stamp {-age_s:.2f} s in the future (tolerance {tolerance_s:g} s)")
    if age_s > stale_s:
        return age_s, f"{name}: stale by its stamp (age {age_s:.2f} s > {stale_s:g} s)"
    return max(0.0, age_s), None


def ego_problem(ego: EgoState, checks: InputChecks) -> str | None:
    """Why the ego state cannot be planned from (None: plausible)."""
    if ego.speed_mps < -checks.max_reverse_speed_mps:
        return (
            f"ego odometry: driving backwards at {ego.speed_mps:.2f} m/s (the planner plans "
            f"forward driving only)"
        )
    if ego.speed_mps > checks.max_object_speed_mps:
        return f"ego odometry: implausible speed {ego.speed_mps:.1f} m/s"
    return None


def off_road_m(ego: EgoState, road: Road, frame: RoadFrame) -> float:
    """How far [m] the ego's centre lies outside the known road (0: on it): beyond the outer
    lane edges, or beyond the ends of a finite reference line."""
    lateral_m = road.outside_m(ego.d_m)
    line = getattr(frame, "line", None)
    along_m = 0.0
    if line is not None:
        along_m = max(0.0, line.start_s_m - ego.s_m, ego.s_m - line.end_s_m)
    return math.hypot(lateral_m, along_m)


def ego_jump_m(
    previous: EgoState, previous_stamp_ns: int, ego: EgoState, stamp_ns: int, checks: InputChecks
) -> float | None:
    """How far [m] the ego jumped beyond what its speed explains (None: no jump)."""
    dt_s = max(0.0, (stamp_ns - previous_stamp_ns) / NS_PER_S)
    moved_m = math.hypot(ego.s_m - previous.s_m, ego.d_m - previous.d_m)
    explained_m = max(abs(ego.speed_mps), abs(previous.speed_mps)) * dt_s
    excess_m = moved_m - explained_m
    return moved_m if excess_m > checks.max_ego_jump_m else None


@dataclass(frozen=True)
class ClockJump:
    """A jump of the node clock between two ticks (negative: backward)."""

    delta_s: float

    @property
    def backward(self) -> bool:
        return self.delta_s < 0.0

    def describe(self) -> str:
        return (
            f"node clock jumped {'back' if self.backward else 'forward'} {abs(self.delta_s):.1f} s"
        )


class ClockMonitor:
    """Sees clock jumps from tick to tick: the node clock against the monotonic wall clock."""

    def __init__(self) -> None:
        self._last: tuple[int, int] | None = None  # (node clock ns, monotonic ns) of last tick
        self.epoch = 0  # increments with every backward jump (inputs of older epochs are stale)

    def tick(self, now_ns: int, monotonic_ns: int) -> ClockJump | None:
        """Record one tick; returns the jump since the last tick, if any."""
        last, self._last = self._last, (now_ns, monotonic_ns)
        if last is None:
            return None
        node_step_s = (now_ns - last[0]) / NS_PER_S
        wall_step_s = (monotonic_ns - last[1]) / NS_PER_S
        if node_step_s < 0.0:
            self.epoch += 1
            return ClockJump(node_step_s)
        if node_step_s - wall_step_s > MIN_CLOCK_JUMP_S and node_step_s > 2.0 * wall_step_s:
            return ClockJump(node_step_s - wall_step_s)
        return None
