"""The planner's output: the chosen maneuver and everything that explains it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from cormcts_ros.planner.maneuvers import Maneuver


@dataclass(frozen=True)
class ManeuverValue:
    """What the planner knows about one root maneuver.

    ``mean_value`` is U/m in [0, 1] (for COR-MP: the profit v of the maneuver);
    ``accumulated_value`` is U, the quantity of the paper's decision rule (eq. 3).
    Infeasible maneuvers (pruned) have ``feasible=False``, zero visits and values.
    """

    maneuver: Maneuver
    feasible: bool
    immediate_value: float  # v of the state reached by this maneuver
    mean_value: float  # U / m
    accumulated_value: float  # U
    visits: int  # m
    # the maneuver ends the episode (collision, off road, mission failed/done)
    terminal: bool = False


@dataclass(frozen=True)
class Decision:
    """One planning result. Deterministic for a given seed, scene and configuration."""

    maneuver: Maneuver
    values: tuple[ManeuverValue, ...]  # all six maneuvers, in Maneuver order
    planner: str  # "cor_mcts", "cor_mcts_no_pruning", "cor_mp", ...
    nodes: int  # nodes in the tree, root included (COR-MP: 1 + maneuvers evaluated)
    depth: int  # deepest tree level reached (COR-MP: 1)
    iterations: int  # search iterations run
    elapsed_s: float  # wall-clock time of the plan call
    best_sequence: tuple[Maneuver, ...]  # most promising maneuver sequence from the root
    # "node_budget", "deadline", "exhausted", "iteration_cap", "single_step", "invalid_input"
    stop_reason: str
    horizon_s: float  # time covered by best_sequence
    fallback: bool = False  # True when no maneuver was feasible and a safe default was returned
    reason: str = ""  # short human-readable explanation (which resource decided)
    extra: dict[str, Any] = field(default_factory=dict)

    def value_of(self, maneuver: Maneuver) -> ManeuverValue:
        return self.values[int(maneuver)]

    def feasible_maneuvers(self) -> tuple[Maneuver, ...]:
        return tuple(v.maneuver for v in self.values if v.feasible)
