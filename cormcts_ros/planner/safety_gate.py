"""The supervisor's safety gate: the lane-change gap model applied to the current scene.

Before a lane change is published, and while it runs, every vehicle in the target lane is
checked with the one gap model of :mod:`.gap_acceptance` (the braking a new follower would
need, the ego's braking toward its new leader, reaction times, time gap), with the
parameters the search uses (``PlannerConfig.gap``). So the gate refuses only what the
search, when ``gap.in_search`` is on, also saw as unsafe; it reads the current scene only
(no prediction), so a planner without the rule (the paper's profile) is still covered.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from cormcts_ros.planner.config import ConfigError, GapAcceptanceConfig, PlannerConfig
from cormcts_ros.planner.gap_acceptance import gaps_of_agents, lane_corridor_m
from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.prediction import MAX_AGENT_SPEED_MPS
from cormcts_ros.planner.scene import Scene
from cormcts_ros.planner.step_tables import agent_table


@dataclass(frozen=True)
class SafetyGateConfig:
    """Whether the supervisor gates lane changes (its gap model: ``PlannerConfig.gap``)."""

    enabled: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ConfigError("safety_gate.enabled: must be a boolean")


def committed_gap_config(gap: GapAcceptanceConfig) -> GapAcceptanceConfig:
    """The gap model once a lane change is under way (or the ego stands at a lane end).

    The other drivers have seen the ego move (or stand), so no reaction time and no time gap
    are left to cover: what remains is whether the new follower can still brake for the ego
    and the ego for its new leader. A running change is aborted, and a zipper merge from
    standstill refused, only when this fails.
    """
    return dataclasses.replace(gap, follower_reaction_s=0.0, ego_reaction_s=0.0, time_gap_s=0.0)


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
    planner_config: PlannerConfig,
    target_lane: int | None = None,
    gap: GapAcceptanceConfig | None = None,
) -> GateResult:
    """The gap model's verdict on the lane ``maneuver`` (or ``target_lane``) leads to.

    ``gap`` overrides ``planner_config.gap`` (e.g. :func:`committed_gap_config`); the ego's
    size and the lateral margin that makes a vehicle count as "in the lane" are the
    planner's, as in the search.
    """
    road = scene.road
    ego = scene.ego
    own_lane = road.lane_at_d(ego.d_m)
    target = own_lane + maneuver.lane_offset if target_lane is None else target_lane
    if not 0 <= target < road.lane_count or not road.lane_exists(target, ego.s_m):
        return GateResult(False, target, reason=f"lane {target} does not exist here")
    agents = scene.agents
    finite = np.isfinite(agents.s_m) & np.isfinite(agents.d_m) & np.isfinite(agents.speed_mps)
    finite &= np.isfinite(agents.length_m) & np.isfinite(agents.width_m)
    if not finite.any():
        return GateResult(True, target, reason="target lane empty")
    agents = agents.take(np.flatnonzero(finite))
    vehicle = planner_config.vehicle
    half_width_sum_m = 0.5 * (agents.width_m + vehicle.width_m)
    table = agent_table(
        agents.d_m,
        0.5 * (agents.length_m + vehicle.length_m),
        half_width_sum_m,
        half_width_sum_m + planner_config.profit.lateral_margin_m,
        lane_corridor_m=lane_corridor_m(agents.width_m, road.narrowest_lane_width_m),
    )
    gaps = gaps_of_agents(
        ego.s_m,
        min(max(ego.speed_mps, 0.0), MAX_AGENT_SPEED_MPS),
        road.lane_center_d_m(target),
        agents.s_m,
        np.clip(agents.speed_mps, 0.0, MAX_AGENT_SPEED_MPS),
        table,
        gap if gap is not None else planner_config.gap,
    )
    result = {
        "leader_gap_m": gaps.leader_gap_m,
        "leader_required_m": gaps.leader_needed_m,
        "follower_gap_m": gaps.follower_gap_m,
        "follower_required_m": gaps.follower_needed_m,
    }
    problems = []
    if gaps.leader >= 0 and gaps.leader_gap_m < gaps.leader_needed_m:
        problems.append(
            f"leader {int(agents.ids[gaps.leader])} gap {gaps.leader_gap_m:.1f} m "
            f"< {gaps.leader_needed_m:.1f} m"
        )
    if gaps.follower >= 0 and gaps.follower_gap_m < gaps.follower_needed_m:
        problems.append(
            f"follower {int(agents.ids[gaps.follower])} gap {gaps.follower_gap_m:.1f} m "
            f"< {gaps.follower_needed_m:.1f} m"
        )
    if problems:
        return GateResult(False, target, reason="; ".join(problems), **result)
    return GateResult(True, target, reason="gaps safe", **result)
