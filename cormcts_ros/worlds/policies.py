"""Decisions from simple rules: helpers for the rule-based driver and scripted test policies.

A scripted policy has the planner interface (``name``, ``plan(scene, time_budget_s) ->
Decision``) but decides by a fixed rule. :data:`SCRIPTED_RULES` are the named ones any
world runs (``eval --planners scripted_ram``), some deliberately bad, so tests can prove
that a world detects every failure kind: ``scripted_keep_lane`` (follows its leader,
never changes lane: a sensible, timid driver), ``scripted_always_left`` (overtakes into
the left lane and stays: stuck at a lane end, misses the exit), ``scripted_always_right``
(leaves the left-turn lane: misses the turn), ``scripted_ram`` (always accelerates:
rear-ends the lead), ``scripted_stop`` (stops and stands: stuck).
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from cormcts_ros.planner.decision import Decision, ManeuverValue
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS, Maneuver
from cormcts_ros.planner.scene import Scene


def rule_decision(
    maneuver: Maneuver,
    planner: str,
    elapsed_s: float,
    reason: str = "",
    feasible: frozenset[Maneuver] | None = None,
) -> Decision:
    """A Decision for a rule-based choice: value 1 for the chosen maneuver, 0 for the others."""
    allowed = feasible if feasible is not None else frozenset(ALL_MANEUVERS)
    values = tuple(
        ManeuverValue(
            m,
            m in allowed,
            float(m is maneuver),
            float(m is maneuver),
            float(m is maneuver),
            int(m is maneuver),
        )
        for m in ALL_MANEUVERS
    )
    return Decision(
        maneuver,
        values,
        planner,
        1,
        1,
        1,
        elapsed_s,
        (maneuver,),
        "single_step",
        0.0,
        reason=reason,
    )


class ScriptedPolicy:
    """A planner stand-in that applies ``rule(scene, time_s)`` (time since its first call)."""

    def __init__(self, rule: Callable[[Scene, float], Maneuver], name: str = "scripted") -> None:
        self.rule = rule
        self.name = name
        self._calls = 0
        # [s] assumed replanning period, for ``time_s`` (set by the caller if different)
        self.period_s = 0.2

    def plan(
        self, scene: Scene, time_budget_s: float | None = None, now_s: float | None = None
    ) -> Decision:
        start = time.perf_counter()
        maneuver = self.rule(scene, self._calls * self.period_s)
        self._calls += 1
        return rule_decision(maneuver, self.name, time.perf_counter() - start, "scripted")


def constant_policy(maneuver: Maneuver, name: str | None = None) -> ScriptedPolicy:
    """A policy that always returns ``maneuver``."""
    return ScriptedPolicy(lambda scene, t: maneuver, name or f"always_{maneuver.name.lower()}")


# scripted follower thresholds (bumper-to-bumper gap to the leader in the ego's lane)
FOLLOW_STOP_GAP_M = 2.0  # [m] + FOLLOW_STOP_HEADWAY_S * v: brake hard below this
FOLLOW_STOP_HEADWAY_S = 0.5  # [s]
FOLLOW_MIN_GAP_M = 5.0  # [m] + FOLLOW_HEADWAY_S * v: decelerate below this when closing in
FOLLOW_HEADWAY_S = 1.5  # [s]
FOLLOW_FREE_GAP_M = 10.0  # [m] + FOLLOW_FREE_HEADWAY_S * v: accelerate above this
FOLLOW_FREE_HEADWAY_S = 2.5  # [s]
EGO_LENGTH_M = 4.5  # [m] the scripted follower's own length


def leader_gap_m(scene: Scene) -> tuple[float, float]:
    """(bumper gap [m], speed [m/s]) of the nearest agent ahead in the ego's lane; (inf, 0) if
    none."""
    ego, agents, road = scene.ego, scene.agents, scene.road
    if len(agents) == 0:
        return float("inf"), 0.0
    lane = road.lane_at_d(ego.d_m)
    same = road.lane_index_array(agents.d_m) == lane
    ahead = same & (agents.s_m > ego.s_m)
    if not ahead.any():
        return float("inf"), 0.0
    gaps = np.where(ahead, agents.s_m - ego.s_m - 0.5 * (agents.length_m + EGO_LENGTH_M), np.inf)
    j = int(np.argmin(gaps))
    return float(gaps[j]), float(agents.speed_mps[j])


def follow_rule(scene: Scene, time_s: float = 0.0) -> Maneuver:
    """Keep the lane, follow the leader with a time headway (a sensible, timid driver)."""
    gap, lead_speed = leader_gap_m(scene)
    v = scene.ego.speed_mps
    if gap < FOLLOW_STOP_GAP_M + FOLLOW_STOP_HEADWAY_S * v:
        return Maneuver.STOP
    if gap < FOLLOW_MIN_GAP_M + FOLLOW_HEADWAY_S * v and v > lead_speed:
        return Maneuver.KEEP_LANE_DECELERATE
    if gap > FOLLOW_FREE_GAP_M + FOLLOW_FREE_HEADWAY_S * v or v < lead_speed:
        return Maneuver.KEEP_LANE_ACCELERATE
    return Maneuver.KEEP_LANE_SAME_SPEED


def change_lane_rule(offset: int) -> Callable[[Scene, float], Maneuver]:
    """Change lanes toward ``offset`` whenever that lane exists, else accelerate."""

    def rule(scene: Scene, time_s: float = 0.0) -> Maneuver:
        road, ego = scene.road, scene.ego
        target = road.lane_at_d(ego.d_m) + offset
        if road.lane_exists(target, ego.s_m):
            return Maneuver.CHANGE_LANE_LEFT if offset > 0 else Maneuver.CHANGE_LANE_RIGHT
        return Maneuver.KEEP_LANE_ACCELERATE

    return rule


SCRIPTED_RULES: dict[str, Callable[[Scene, float], Maneuver]] = {
    "scripted_keep_lane": follow_rule,
    "scripted_always_left": change_lane_rule(+1),
    "scripted_always_right": change_lane_rule(-1),
    "scripted_ram": lambda scene, time_s: Maneuver.KEEP_LANE_ACCELERATE,
    "scripted_stop": lambda scene, time_s: Maneuver.STOP,
}
