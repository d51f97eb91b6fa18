"""The planner's output: the chosen maneuver and everything that explains it."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Mapping

from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.road import Road

DEADLINE_STOP = "deadline"  # the stop_reason of a search cut at its wall-clock deadline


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
    target_lane: int | None = None  # the lane it ends in (None: no such lane there)
    target_speed_mps: float | None = None  # [m/s] speed at the end of its step (None: unknown)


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
    ego_lane: int | None = None  # the lane the planner assumed the ego in (None: unknown)

    def value_of(self, maneuver: Maneuver) -> ManeuverValue:
        return self.values[int(maneuver)]

    @property
    def target_lane(self) -> int | None:
        """The lane the chosen maneuver ends in."""
        return self.value_of(self.maneuver).target_lane

    @property
    def target_speed_mps(self) -> float | None:
        """[m/s] The speed the chosen maneuver ends its step at."""
        return self.value_of(self.maneuver).target_speed_mps

    def feasible_maneuvers(self) -> tuple[Maneuver, ...]:
        return tuple(v.maneuver for v in self.values if v.feasible)


def with_lanes(
    decision: Decision,
    road: Road,
    ego_s_m: float,
    ego_lane: int,
    ego_speed_mps: float,
    end_speeds_mps: Mapping[Maneuver, float],
) -> Decision:
    """``decision`` naming its lanes: the ego's, each maneuver's target lane and end speed.

    ``ego_lane`` is the lane the planner assumed (its root's: while a lane change runs, the
    lane being entered, :func:`.step_model.reference_lane`).

    ``end_speeds_mps`` are the planner's own step results; a maneuver it did not step gets
    the speed its definition implies where there is one (STOP: 0, same speed: the ego's).
    """
    implied = {Maneuver.STOP: 0.0, Maneuver.KEEP_LANE_SAME_SPEED: ego_speed_mps}
    values = []
    for value in decision.values:
        lane = ego_lane + value.maneuver.lane_offset
        speed = end_speeds_mps.get(value.maneuver, implied.get(value.maneuver))
        values.append(
            replace(
                value,
                target_lane=lane if road.lane_exists(lane, ego_s_m) else None,
                target_speed_mps=None if speed is None else float(speed),
            )
        )
    return replace(decision, values=tuple(values), ego_lane=ego_lane)
