"""RSS-style safety gate for lane changes, independent of the tree search.

Before a lane change is published, and while it runs, the gaps to the nearest vehicle
ahead (leader) and behind (follower) in the target lane are checked against the
Responsibility-Sensitive Safety longitudinal distance (Shalev-Shwartz, Shammah, Shashua
2017): the rear car may accelerate at ``max_accel_mps2`` during its reaction time
``reaction_time_s`` and then brakes at only ``min_brake_mps2``, while the front car
brakes at up to ``max_brake_mps2``:

    d_rss = v_r rho + a_acc rho^2 / 2 + (v_r + rho a_acc)^2 / (2 b_min) - v_f^2 / (2 b_max)
    required gap = max(d_rss, 0) + min_gap_m

It uses the current scene only (no prediction) so that it does not share the planner's
assumptions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.prediction import MAX_AGENT_SPEED_MPS
from cormcts_ros.planner.scene import Scene


@dataclass(frozen=True)
class SafetyGateConfig:
    """Assumptions of the RSS check (all documented in docs/ros_interface.md, "Supervisor")."""

    enabled: bool = True
    reaction_time_s: float = 0.5  # [s] rho, response time of the rear vehicle
    max_accel_mps2: float = 1.5  # [m/s^2] a_max,accel of the rear vehicle during rho
    min_brake_mps2: float = 3.0  # [m/s^2] b_min, braking the rear vehicle is sure to apply
    max_brake_mps2: float = 6.0  # [m/s^2] b_max, hardest braking the front vehicle may apply
    min_gap_m: float = 2.0  # [m] bumper-to-bumper gap required on top of d_rss

    def __post_init__(self) -> None:
        for name in (
            "reaction_time_s",
            "max_accel_mps2",
            "min_brake_mps2",
            "max_brake_mps2",
            "min_gap_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(
                    f"safety_gate.{name}: must be a finite number >= 0, got {value!r}"
                )
        if self.min_brake_mps2 <= 0.0 or self.max_brake_mps2 <= 0.0:
            raise ConfigError("safety_gate: braking decelerations must be > 0")
        if not isinstance(self.enabled, bool):
            raise ConfigError("safety_gate.enabled: must be a boolean")


def rss_safe_distance_m(
    rear_speed_mps: float, front_speed_mps: float, config: SafetyGateConfig
) -> float:
    """Required bumper-to-bumper gap between a rear and a front vehicle (RSS + min gap)."""
    rho, a_acc = config.reaction_time_s, config.max_accel_mps2
    # speeds beyond MAX_AGENT_SPEED_MPS are perception errors; clamping keeps the squares finite
    v_r = min(max(rear_speed_mps, 0.0), MAX_AGENT_SPEED_MPS)
    v_f = min(max(front_speed_mps, 0.0), MAX_AGENT_SPEED_MPS)
    d = (
        v_r * rho
        + 0.5 * a_acc * rho * rho
        + (v_r + rho * a_acc) ** 2 / (2.0 * config.min_brake_mps2)
        - v_f * v_f / (2.0 * config.max_brake_mps2)
    )
    return max(d, 0.0) + config.min_gap_m


@dataclass(frozen=True)
class GateResult:
    """Outcome of one lane-change check."""

    safe: bool
    target_lane: int
    leader_gap_m: float = math.inf  # bumper-to-bumper gap to the leader in the target lane
    leader_required_m: float = 0.0
    follower_gap_m: float = math.inf
    follower_required_m: float = 0.0
    reason: str = ""


def check_lane_change(
    scene: Scene,
    maneuver: Maneuver,
    config: SafetyGateConfig,
    ego_length_m: float,
    target_lane: int | None = None,
) -> GateResult:
    """RSS check of the gaps in the lane ``maneuver`` (or ``target_lane``) leads to."""
    road = scene.road
    ego = scene.ego
    own_lane = road.lane_at_d(ego.d_m)
    target = own_lane + maneuver.lane_offset if target_lane is None else target_lane
    if not config.enabled:
        return GateResult(True, target, reason="gate disabled")
    if not 0 <= target < road.lane_count or not road.lane_exists(target, ego.s_m):
        return GateResult(False, target, reason=f"lane {target} does not exist here")
    agents = scene.agents
    if len(agents) == 0:
        return GateResult(True, target, reason="target lane empty")
    finite = np.isfinite(agents.s_m) & np.isfinite(agents.d_m) & np.isfinite(agents.speed_mps)
    in_target = finite & (road.lane_index_array(np.where(finite, agents.d_m, 0.0)) == target)
    ds = agents.s_m - ego.s_m
    gap = np.abs(ds) - 0.5 * (agents.length_m + ego_length_m)
    result = {
        "leader_gap_m": math.inf,
        "leader_required_m": 0.0,
        "follower_gap_m": math.inf,
        "follower_required_m": 0.0,
    }
    problems = []
    ahead = np.flatnonzero(in_target & (ds >= 0.0))
    if ahead.size:
        j = ahead[np.argmin(ds[ahead])]
        need = rss_safe_distance_m(ego.speed_mps, float(agents.speed_mps[j]), config)
        result["leader_gap_m"], result["leader_required_m"] = float(gap[j]), need
        if gap[j] < need:
            problems.append(f"leader {int(agents.ids[j])} gap {gap[j]:.1f} m < {need:.1f} m")
    behind = np.flatnonzero(in_target & (ds < 0.0))
    if behind.size:
        j = behind[np.argmax(ds[behind])]
        need = rss_safe_distance_m(float(agents.speed_mps[j]), ego.speed_mps, config)
        result["follower_gap_m"], result["follower_required_m"] = float(gap[j]), need
        if gap[j] < need:
            problems.append(f"follower {int(agents.ids[j])} gap {gap[j]:.1f} m < {need:.1f} m")
    if problems:
        return GateResult(False, target, reason="; ".join(problems), **result)
    return GateResult(True, target, reason="gaps safe", **result)
