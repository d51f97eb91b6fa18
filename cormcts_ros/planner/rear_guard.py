"""The rear guard across plans: after the ego enters a lane, its new followers are its care.

A vehicle the ego cuts in front of may not react to it at all (a driver looking elsewhere,
recorded traffic replayed). From the start of the ego's lane change until
``gap.rear_guard_s`` after its end, the planner therefore does not count on the new
followers braking: the forecast lets them follow their own leaders, their gap behind the
ego enters the safety level, and in a lane change overlapping one is a collision
(:func:`.step_kernel.rear_guard_row`), so the ego keeps them off by its own motion
(accelerating away, not braking in front of them, or not changing lanes).
Within a plan the search applies the guard to every lane change it simulates; this module
carries it across plans, for the lane change the vehicle is executing or has just done.
"""

from __future__ import annotations

import math

import numpy as np

# [m] a lane whose centre moved less than this between plans is the same lane (lane indices
# can change when a map's lane appears or ends; the lateral frame does not)
SAME_LANE_TOLERANCE_M = 1.0
# [s] lane observations further apart than this do not tell a lane change (a gap in planning)
MAX_OBSERVATION_GAP_S = 1.0


class RearGuard:
    """The guard of the ego's last lane change, from the reference lane of each plan's root.

    The reference lane switches to the lane being entered as soon as the ego leaves its lane's
    centre (``step_model.reference_lane``), so the switch marks the start of the change: the
    guard lasts ``lane_change_s + guard_s`` from it. Without a time (``now_s`` None), or with
    ``guard_s`` 0, there is no guard.
    """

    def __init__(self, lane_change_s: float, guard_s: float) -> None:
        self.lane_change_s = lane_change_s
        self.guard_s = guard_s
        self._center_d_m: float | None = None  # the root lane's centre at the last plan
        self._time_s = -math.inf
        self._guard: tuple[float, float] | None = None  # (lane centre [m], end [s])

    def observe(self, lane_center_d_m: float, now_s: float | None) -> float | None:
        """Note the root lane (its centre) at ``now_s``; the end of the guard over it [s], or
        None when it is not guarded. Idempotent for repeated calls at the same time."""
        if self.guard_s <= 0.0 or now_s is None or not math.isfinite(lane_center_d_m):
            return None
        if now_s < self._time_s:  # the clock went back: nothing before it holds
            self.reset()
        previous = self._center_d_m
        if (
            previous is not None
            and abs(lane_center_d_m - previous) >= SAME_LANE_TOLERANCE_M
            and now_s - self._time_s <= MAX_OBSERVATION_GAP_S
        ):
            self._guard = (lane_center_d_m, now_s + self.lane_change_s + self.guard_s)
        self._center_d_m, self._time_s = lane_center_d_m, now_s
        guard = self._guard
        if (
            guard is not None
            and abs(guard[0] - lane_center_d_m) < SAME_LANE_TOLERANCE_M
            and now_s < guard[1]
        ):
            return guard[1]
        return None

    def reset(self) -> None:
        self._center_d_m, self._time_s, self._guard = None, -math.inf, None


def guard_samples(duration_s: float, dt_s: float) -> int:
    """Forecast samples that cover ``duration_s`` (0 for none)."""
    return int(math.ceil(duration_s / dt_s - 1e-9)) if duration_s > 0.0 else 0


def unaware_until_samples(
    agent_s_m: np.ndarray,
    agent_lane: np.ndarray,
    ego_s_m: float,
    guarded_lane: int,
    guard_left_s: float,
    dt_s: float,
) -> np.ndarray:
    """Per agent, the forecast sample until which it is under the guard: the agents behind the
    ego in the guarded lane, for the ``guard_left_s`` the guard still lasts (others: 0)."""
    samples = guard_samples(guard_left_s, dt_s)
    guarded = (agent_lane == guarded_lane) & (agent_s_m < ego_s_m)
    return np.where(guarded, samples, 0).astype(np.int64)
