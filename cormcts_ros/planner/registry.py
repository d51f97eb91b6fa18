"""Planners by name, optionally behind the tactical supervisor: the one decision pipeline.

The :class:`~cormcts_ros.planner.protocol.Planner` protocol and :func:`note_executed` are
re-exported here.
"""

from __future__ import annotations

import dataclasses
import time

from cormcts_ros.planner.baseline import CorMpPlanner
from cormcts_ros.planner.config import ConfigError, PlannerConfig
from cormcts_ros.planner.protocol import Planner, note_executed
from cormcts_ros.planner.search.mcts import Clock, CorMctsPlanner
from cormcts_ros.planner.supervised import make_decision_pipeline
from cormcts_ros.planner.supervisor import SupervisorConfig

PLANNER_NAMES: tuple[str, ...] = ("cor_mcts", "cor_mcts_no_pruning", "cor_mp")

__all__ = ["PLANNER_NAMES", "Planner", "make_planner", "note_executed"]


def make_planner(
    name: str,
    config: PlannerConfig | None = None,
    clock: Clock = time.perf_counter,
    supervisor: SupervisorConfig | None = None,
) -> Planner:
    """Build a planner by name: ``cor_mcts``, ``cor_mcts_no_pruning`` or ``cor_mp``.

    With ``supervisor`` its decisions go through the tactical supervisor
    (:func:`~cormcts_ros.planner.supervised.make_decision_pipeline`, gaps judged with
    ``config``); without, the planner's choice is the decision.
    """
    config = config or PlannerConfig()
    return make_decision_pipeline(_core_planner(name, config, clock), supervisor, config)


def _core_planner(name: str, config: PlannerConfig, clock: Clock) -> Planner:
    if name == "cor_mcts":
        return CorMctsPlanner(
            dataclasses.replace(config, search=dataclasses.replace(config.search, pruning=True)),
            clock,
        )
    if name == "cor_mcts_no_pruning":
        return CorMctsPlanner(
            dataclasses.replace(config, search=dataclasses.replace(config.search, pruning=False)),
            clock,
        )
    if name == "cor_mp":
        return CorMpPlanner(config, clock)
    raise ConfigError(f"planner: unknown planner {name!r} (known: {', '.join(PLANNER_NAMES)})")
