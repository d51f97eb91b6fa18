"""Decisions from simple rules: helpers for the rule-based driver and scripted test policies.

A scripted policy has the planner interface (``name``, ``plan(scene, time_budget_s) ->
Decision``) but decides by a fixed rule; the tests use deliberately bad ones (always
change left, always accelerate) to check that the world detects what they cause.
"""

from __future__ import annotations

import time
from typing import Callable

from cormcts_ros.planner.decision import Decision, ManeuverValue
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS, Maneuver
from cormcts_ros.planner.scene import Scene


def rule_decision(maneuver: Maneuver, planner: str, elapsed_s: float, reason: str = "",
                  feasible: frozenset[Maneuver] | None = None) -> Decision:
    """A Decision for a rule-based choice: value 1 for the chosen maneuver, 0 for the others."""
    allowed = feasible if feasible is not None else frozenset(ALL_MANEUVERS)
    values = tuple(ManeuverValue(m, m in allowed, float(m is maneuver), float(m is maneuver),
                                 float(m is maneuver), int(m is maneuver)) for m in ALL_MANEUVERS)
    return Decision(maneuver, values, planner, 1, 1, 1, elapsed_s, (maneuver,), "single_step", 0.0, reason=reason)


class ScriptedPolicy:
    """A planner stand-in that applies ``rule(scene, time_s)`` (time since its first call)."""

    def __init__(self, rule: Callable[[Scene, float], Maneuver], name: str = "scripted") -> None:
        self.rule = rule
        self.name = name
        self._calls = 0
        self.period_s = 0.2  # [s] assumed replanning period, for ``time_s`` (set by the caller if different)

    def plan(self, scene: Scene, time_budget_s: float | None = None, now_s: float | None = None) -> Decision:
        start = time.perf_counter()
        maneuver = self.rule(scene, self._calls * self.period_s)
        self._calls += 1
        return rule_decision(maneuver, self.name, time.perf_counter() - start, "scripted")


def constant_policy(maneuver: Maneuver, name: str | None = None) -> ScriptedPolicy:
    """A policy that always returns ``maneuver``."""
    return ScriptedPolicy(lambda scene, t: maneuver, name or f"always_{maneuver.name.lower()}")
