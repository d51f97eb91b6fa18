"""The planner interface every caller (ROS node, simulator, SUMO harness) uses."""

from __future__ import annotations

from typing import Protocol

from cormcts_ros.planner.decision import Decision
from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.scene import Scene


class Planner(Protocol):
    """Anything that turns a scene into a decision within a time budget."""

    name: str

    def plan(
        self, scene: Scene, time_budget_s: float | None = None, now_s: float | None = None
    ) -> Decision:
        """Plan once; ``time_budget_s`` overrides the configured wall-clock budget.

        ``now_s`` is the time of the scene on the caller's clock [s]; planners that keep
        state between cycles (COR-MCTS with tree reuse, the supervised planner) anchor on
        it, others ignore it.
        """


def note_executed(planner: Planner, maneuver: Maneuver) -> None:
    """Tell a stateful planner which maneuver was actually commanded this cycle.

    A supervisor may replace the planner's choice; COR-MCTS with tree reuse then drops
    the tree it kept for its own choice. Planners without state ignore it.
    """
    hook = getattr(planner, "note_executed", None)
    if hook is not None:
        hook(maneuver)
