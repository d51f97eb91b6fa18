"""The one decision pipeline: any planner behind the tactical supervisor.

:class:`SupervisedPlanner` is a :class:`~cormcts_ros.planner.protocol.Planner`: each
``plan`` asks the wrapped planner, runs its decision through the
:class:`~cormcts_ros.planner.supervisor.TacticalSupervisor` at the scene's time, tells a
stateful planner what will be executed (:func:`note_executed`: COR-MCTS drops a kept tree
the supervisor overrode), and returns the *executed* decision: the planner's decision with
the supervised maneuver, its :class:`SupervisedDecision` (rule, reason, gate result, the
planner's own decision) in ``extra[SUPERVISION_KEY]`` (:func:`supervision_of`).

:func:`make_decision_pipeline` is the only place that builds a supervisor; the node, the
own world, the SUMO harness and the tools all get their pipeline from it (through
:func:`~cormcts_ros.planner.registry.make_planner` or the evaluation's planner factory).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from cormcts_ros.planner.config import PlannerConfig
from cormcts_ros.planner.decision import Decision
from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.protocol import Planner, note_executed
from cormcts_ros.planner.scene import Scene
from cormcts_ros.planner.supervisor import (
    SupervisedDecision,
    SupervisorConfig,
    TacticalSupervisor,
)

SUPERVISION_KEY = "supervision"  # Decision.extra key of the SupervisedDecision


class SupervisorError(RuntimeError):
    """The supervisor raised (a core bug); the planner's decision is not executable."""


class SupervisedPlanner:
    """A planner whose every decision goes through a :class:`TacticalSupervisor` (one per ego)."""

    def __init__(
        self,
        inner: Planner,
        config: SupervisorConfig | None = None,
        planner_config: PlannerConfig | None = None,
    ) -> None:
        """``planner_config``: the wrapped planner's (the gate judges gaps with its gap model
        and the ego's size)."""
        self.inner = inner
        self.name: str = inner.name
        self._supervisor = TacticalSupervisor(config, planner_config)
        self.last_supervision: SupervisedDecision | None = None

    @property
    def supervisor(self) -> TacticalSupervisor:
        return self._supervisor

    def plan(
        self, scene: Scene, time_budget_s: float | None = None, now_s: float | None = None
    ) -> Decision:
        """The executed decision for ``scene`` at ``now_s`` [s] (required: the supervisor's
        timers run on it)."""
        if now_s is None:
            raise ValueError("a supervised planner needs the scene's time now_s")
        planned = self.inner.plan(scene, time_budget_s, now_s=now_s)
        try:
            supervised = self._supervisor.step(scene, planned, now_s)
        except Exception as exc:
            raise SupervisorError(f"supervisor raised {type(exc).__name__}: {exc}") from exc
        note_executed(self.inner, supervised.maneuver)
        self.last_supervision = supervised
        return executed_decision(supervised)

    def note_executed(self, maneuver: Maneuver) -> None:
        """A caller commanded ``maneuver`` instead (e.g. the node's input fallback)."""
        note_executed(self.inner, maneuver)

    def reset_supervision(self) -> None:
        """Forget the supervisor's state only (the ego was not tracked: inputs lost, lanes
        relabelled); the wrapped planner keeps its own."""
        self._supervisor.reset()
        self.last_supervision = None

    def reset(self) -> None:
        """Forget all state: the supervisor's and the wrapped planner's kept tree."""
        self.reset_supervision()
        self.drop_tree("decision pipeline reset")

    def drop_tree(self, reason: str) -> None:
        """Forward to a planner that keeps a search tree (others have none)."""
        drop = getattr(self.inner, "drop_tree", None)
        if drop is not None:
            drop(reason)

    @property
    def last_root(self) -> Any:
        """The wrapped planner's last search tree (None: it has none)."""
        return getattr(self.inner, "last_root", None)

    def supervises_like(self, other: SupervisedPlanner) -> bool:
        """Both apply the same rules with the same planner configuration."""
        mine, theirs = self._supervisor, other.supervisor
        return mine.config == theirs.config and mine.planner_config == theirs.planner_config

    def keep_supervision_of(self, previous: SupervisedPlanner) -> None:
        """Take over ``previous``'s supervisor (running lane change, timers): a rebuilt
        pipeline with the same rules must not forget what the vehicle is doing."""
        if self.supervises_like(previous):
            self._supervisor = previous.supervisor


def make_decision_pipeline(
    planner: Planner, supervisor: SupervisorConfig | None, planner_config: PlannerConfig
) -> Planner:
    """``planner`` behind a supervisor with ``supervisor``'s rules (gaps judged with
    ``planner_config``, the planner's own); ``planner`` unchanged for None."""
    if supervisor is None:
        return planner
    return SupervisedPlanner(planner, supervisor, planner_config)


def executed_decision(supervised: SupervisedDecision) -> Decision:
    """The planner's decision with the supervised maneuver and the supervision record."""
    planned = supervised.decision
    return dataclasses.replace(
        planned,
        maneuver=supervised.maneuver,
        extra={**planned.extra, SUPERVISION_KEY: supervised},
    )


def supervision_of(decision: Decision) -> SupervisedDecision | None:
    """The supervision record of an executed decision (None: not supervised)."""
    return decision.extra.get(SUPERVISION_KEY)


def is_supervised(planner: Planner) -> bool:
    """The planner's decisions go through a supervisor."""
    return isinstance(planner, SupervisedPlanner)


def reset_supervision(planner: Planner) -> None:
    """Forget a supervised planner's supervisor state; other planners have none."""
    if isinstance(planner, SupervisedPlanner):
        planner.reset_supervision()


def keep_supervision(planner: Planner, previous: Planner | None) -> None:
    """A rebuilt ``planner`` keeps ``previous``'s supervisor when both supervise by the
    same rules; otherwise it starts clean."""
    if isinstance(planner, SupervisedPlanner) and isinstance(previous, SupervisedPlanner):
        planner.keep_supervision_of(previous)
