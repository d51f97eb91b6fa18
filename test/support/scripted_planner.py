"""A planner that always proposes one maneuver and records what a pipeline tells it."""

from __future__ import annotations

from cormcts_ros.planner import Decision, Maneuver, ManeuverValue
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS


class ScriptedPlanner:
    """Always proposes ``maneuver``; records what it is told (a stateful planner's hooks)."""

    name = "scripted"

    def __init__(self, maneuver: Maneuver) -> None:
        self.maneuver = maneuver
        self.executed: list[Maneuver] = []
        self.dropped: list[str] = []

    def plan(self, scene, time_budget_s=None, now_s=None) -> Decision:
        values = tuple(
            ManeuverValue(m, True, 0.5, 0.9 if m is self.maneuver else 0.5, 4.5, 5)
            for m in ALL_MANEUVERS
        )
        return Decision(
            self.maneuver,
            values,
            self.name,
            7,
            1,
            6,
            0.001,
            (self.maneuver,),
            "node_budget",
            5.0,
            reason="scripted",
            extra={"tree_reuse": "rebuilt"},
        )

    def note_executed(self, maneuver: Maneuver) -> None:
        self.executed.append(maneuver)

    def drop_tree(self, reason: str) -> None:
        self.dropped.append(reason)
