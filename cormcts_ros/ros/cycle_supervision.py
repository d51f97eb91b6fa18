"""The node's decision pipeline (no rclpy): the planner behind the core's supervisor.

:func:`make_pipeline` builds it from the settings (the core's
:func:`~cormcts_ros.planner.registry.make_planner`, the one factory every caller uses);
:func:`supervise` reads what one planning cycle commands:

- planned normally and ``supervisor.enabled``: the supervisor's choice
  (commit / abort / gate / margin / hold / hysteresis / recovery / planner), from the executed
  decision's supervision record;
- ``supervisor.enabled`` false: the planner's choice as is (rule ``disabled``);
- input fallback or planner error (no scene): the fallback decision (rule ``fallback``); the
  supervisor forgets its state, since a running lane change cannot be tracked blind;
- the supervisor itself raised (a core bug): the documented input fallback maneuver, rule
  ``supervisor_error``, level ERROR; the node never crashes on it.
"""

from __future__ import annotations

from dataclasses import dataclass

from cormcts_ros.planner import Planner, make_planner, note_executed
from cormcts_ros.planner.supervised import reset_supervision, supervision_of
from cormcts_ros.planner.supervisor import SupervisedDecision
from cormcts_ros.ros.params import PlanningSettings
from cormcts_ros.ros.planning_cycle import CycleResult
from msg_adapters import Level

RULE_DISABLED = "disabled"
RULE_FALLBACK = "fallback"
RULE_SUPERVISOR_ERROR = "supervisor_error"


@dataclass(frozen=True)
class Supervision:
    """The supervised output of one cycle and the cycle's (possibly raised) level.

    ``supervised.decision`` is the planner's own decision (the fallback decision when the
    cycle fell back).
    """

    supervised: SupervisedDecision
    level: Level
    problems: tuple[str, ...]


def make_pipeline(settings: PlanningSettings) -> Planner:
    """The configured planner, behind the supervisor unless ``supervisor.enabled`` is false
    (ego length from the core's vehicle config)."""
    return make_planner(
        settings.planner_name,
        settings.core,
        supervisor=settings.supervisor if settings.supervisor_enabled else None,
    )


def supervise(pipeline: Planner, result: CycleResult) -> Supervision:
    """What the cycle of ``result`` commands; a fallback is told to ``pipeline``."""
    decision = result.decision
    if result.scene is None:
        reset_supervision(pipeline)
        note_executed(pipeline, decision.maneuver)  # a kept tree must match
        rule = RULE_SUPERVISOR_ERROR if result.supervisor_error else RULE_FALLBACK
        supervised = SupervisedDecision(decision.maneuver, decision, rule, decision.reason)
        return Supervision(supervised, result.level, result.problems)
    record = supervision_of(decision)
    if record is None:
        record = SupervisedDecision(decision.maneuver, decision, RULE_DISABLED, decision.reason)
    return Supervision(record, result.level, result.problems)
