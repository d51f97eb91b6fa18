"""The node's use of the core's TacticalSupervisor (no rclpy): every decision goes through it.

:func:`supervise` turns one planning cycle's result into the maneuver to command:

- planned normally and ``supervisor.enabled``: the supervisor's choice
  (commit / abort / gate / hold / hysteresis / recovery / planner);
- ``supervisor.enabled`` false: the planner's choice as is (rule ``disabled``);
- input fallback or planner error (no scene): the fallback decision (rule ``fallback``); the
  supervisor forgets its state, since a running lane change cannot be tracked blind;
- the supervisor itself raised (a core bug): the documented input fallback maneuver, rule
  ``supervisor_error``, level ERROR; the node never crashes on it.
"""

from __future__ import annotations

from dataclasses import dataclass

from cormcts_ros.planner.supervisor import SupervisedDecision, TacticalSupervisor
from cormcts_ros.ros.params import PlanningSettings
from cormcts_ros.ros.planning_cycle import CycleResult, fallback_decision
from msg_adapters import Level

RULE_DISABLED = "disabled"
RULE_FALLBACK = "fallback"
RULE_SUPERVISOR_ERROR = "supervisor_error"


@dataclass(frozen=True)
class Supervision:
    """The supervised output of one cycle and the cycle's (possibly raised) level."""

    supervised: SupervisedDecision
    level: Level
    problems: tuple[str, ...]


def make_supervisor(settings: PlanningSettings) -> TacticalSupervisor:
    """A fresh supervisor for the settings (ego length from the core's vehicle config)."""
    return TacticalSupervisor(settings.supervisor, ego_length_m=settings.core.vehicle.length_m)


def supervise(
    supervisor: TacticalSupervisor, result: CycleResult, settings: PlanningSettings, now_s: float
) -> Supervision:
    """The maneuver to command for ``result`` at time ``now_s`` [s] (node clock)."""
    decision = result.decision
    if result.scene is None:
        supervisor.reset()
        return Supervision(
            SupervisedDecision(decision.maneuver, decision, RULE_FALLBACK, decision.reason),
            result.level,
            result.problems,
        )
    if not settings.supervisor_enabled:
        return Supervision(
            SupervisedDecision(decision.maneuver, decision, RULE_DISABLED, decision.reason),
            result.level,
            result.problems,
        )
    try:
        return Supervision(
            supervisor.step(result.scene, decision, now_s), result.level, result.problems
        )
    except Exception as exc:  # noqa: BLE001 - a supervisor bug must not crash the node
        error = f"supervisor raised {type(exc).__name__}: {exc}"
        supervisor.reset()
        fallback = fallback_decision(settings, result.scene.ego, error)
        return Supervision(
            SupervisedDecision(fallback.maneuver, decision, RULE_SUPERVISOR_ERROR, error),
            Level.ERROR,
            result.problems + (error,),
        )
