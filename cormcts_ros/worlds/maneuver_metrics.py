"""Lane-change and speed-command metrics of an episode, the same in every world (pure functions).

Every world reports these per episode from what it observed, through
:func:`maneuver_metrics`, and the evaluation aggregates them with
:func:`aggregate_maneuver_metrics` (docs/evaluation.md, "Metrics"):

- ``lane_change_starts``: lane changes the ego started (:class:`LaneChangeEvent`: the own
  world's controller starting a lateral move; SUMO: the ego's centre crossing into
  another lane, the only start SUMO shows, since it completes every change it begins).
- ``lane_change_aborts``: running lane changes reversed before they ended (the own
  world's controller; 0 in SUMO, which completes every started change).
- ``lane_change_reversals``: a lane change followed by one in the opposite direction
  that starts at most ``LANE_CHANGE_REVERSAL_WINDOW_S`` (10 s) after it (A -> B -> A of
  lanes); an abort is not a lane change and is counted apart.
- ``speed_command_changes_per_min``: executed decisions whose longitudinal command
  (:func:`speed_command`: accelerate, hold, decelerate, stop, or a lane change's merge
  speed) differs from the previous decision's, per minute of world time; None when no
  decisions were made (SUMO's own driver).
- ``max_abs_jerk_mps3``: largest finite difference of the ego's executed longitudinal
  acceleration per world step.

The A -> B -> A flicker of the decision stream (``decision_changes``,
``count_reversals``: B held at most 2 s) is defined here too; the own world's records
use it for ``decision_changes_per_min`` and ``reversals``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from cormcts_ros.planner.maneuvers import Maneuver

REVERSAL_WINDOW_S = 2.0  # [s] B must not last longer than this for a decision A -> B -> A
LANE_CHANGE_REVERSAL_WINDOW_S = 10.0  # [s] opposite lane change within this = a reversal
TIME_TOLERANCE_S = 1e-9  # [s] windows are inclusive up to float noise
SECONDS_PER_MINUTE = 60.0  # [s/min]
MANEUVER_METRIC_KEYS: tuple[str, ...] = (
    "lane_change_starts",
    "lane_change_aborts",
    "lane_change_reversals",
    "speed_command_changes_per_min",
    "max_abs_jerk_mps3",
)

# The longitudinal command each maneuver gives the executor (both lane changes: the same
# merge-speed law toward the target lane's speed).
SPEED_COMMANDS: dict[Maneuver, str] = {
    Maneuver.KEEP_LANE_ACCELERATE: "accelerate",
    Maneuver.KEEP_LANE_SAME_SPEED: "hold",
    Maneuver.KEEP_LANE_DECELERATE: "decelerate",
    Maneuver.STOP: "stop",
    Maneuver.CHANGE_LANE_LEFT: "merge_speed",
    Maneuver.CHANGE_LANE_RIGHT: "merge_speed",
}


@dataclass(frozen=True)
class LaneChangeEvent:
    """A lane change the ego started: when, and to which side (+1 left, -1 right)."""

    time_s: float
    direction: int

    def __post_init__(self) -> None:
        if self.direction not in (-1, 1):
            raise ValueError(f"LaneChangeEvent.direction: must be +1 or -1, got {self.direction}")


def decision_changes(maneuvers: Sequence[int]) -> int:
    """Number of decisions that differ from the previous one."""
    return sum(1 for a, b in zip(maneuvers[:-1], maneuvers[1:]) if a != b)


def count_reversals(
    times_s: Sequence[float], maneuvers: Sequence[int], window_s: float = REVERSAL_WINDOW_S
) -> int:
    """A -> B -> A in the decision stream with B held for at most ``window_s``."""
    runs: list[tuple[int, float]] = []  # (maneuver, start time) of each run of equal decisions
    for t, m in zip(times_s, maneuvers):
        if not runs or runs[-1][0] != m:
            runs.append((m, t))
    return sum(
        1
        for k in range(1, len(runs) - 1)
        if runs[k - 1][0] == runs[k + 1][0]
        and runs[k + 1][1] - runs[k][1] <= window_s + TIME_TOLERANCE_S
    )


def lane_change_reversals(
    events: Sequence[LaneChangeEvent], window_s: float = LANE_CHANGE_REVERSAL_WINDOW_S
) -> int:
    """Lane changes followed by the opposite one starting within ``window_s`` after them."""
    ordered = sorted(events, key=lambda e: e.time_s)
    return sum(
        1
        for a, b in zip(ordered[:-1], ordered[1:])
        if b.direction == -a.direction and b.time_s - a.time_s <= window_s + TIME_TOLERANCE_S
    )


def speed_command(maneuver: int) -> str:
    """The longitudinal command of a maneuver (see :data:`SPEED_COMMANDS`)."""
    return SPEED_COMMANDS[Maneuver(maneuver)]


def speed_command_changes_per_min(maneuvers: Sequence[int], duration_s: float) -> float | None:
    """Changes of the longitudinal command in the executed decisions, per minute; None
    without decisions."""
    if not maneuvers:
        return None
    commands = [speed_command(m) for m in maneuvers]
    changes = sum(1 for a, b in zip(commands[:-1], commands[1:]) if a != b)
    return changes / (max(duration_s, TIME_TOLERANCE_S) / SECONDS_PER_MINUTE)


def max_abs_jerk_mps3(accel_mps2: Sequence[float], dt_s: float) -> float:
    """Largest |finite difference| of the acceleration samples, per ``dt_s``."""
    if len(accel_mps2) < 2:
        return 0.0
    return float(np.max(np.abs(np.diff(np.asarray(accel_mps2, dtype=float)))) / dt_s)


def maneuver_metrics(
    lane_changes: Sequence[LaneChangeEvent],
    lane_change_aborts: int,
    executed_maneuvers: Sequence[int],
    duration_s: float,
    accel_mps2: Sequence[float],
    dt_s: float,
) -> dict[str, Any]:
    """The per-episode keys of :data:`MANEUVER_METRIC_KEYS` (JSON-ready)."""
    return {
        "lane_change_starts": len(lane_changes),
        "lane_change_aborts": int(lane_change_aborts),
        "lane_change_reversals": lane_change_reversals(lane_changes),
        "speed_command_changes_per_min": speed_command_changes_per_min(
            executed_maneuvers, duration_s
        ),
        "max_abs_jerk_mps3": max_abs_jerk_mps3(accel_mps2, dt_s),
    }


def _mean(values: Iterable[float | None]) -> float | None:
    kept = [v for v in values if v is not None]
    return float(np.mean(kept)) if kept else None


def aggregate_maneuver_metrics(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One row's view of the per-episode keys (records without them are skipped).

    ``lane_change_starts_per_episode`` (mean), ``lane_change_aborts`` and
    ``lane_change_reversals`` (sums), ``lane_change_reversals_per_100_episodes``,
    ``speed_command_changes_per_min`` (mean over episodes with decisions),
    ``max_abs_jerk_mps3`` (max).
    """
    kept = [r for r in records if "lane_change_starts" in r]
    if not kept:
        return {}
    reversals = sum(r["lane_change_reversals"] for r in kept)
    return {
        "lane_change_starts_per_episode": float(np.mean([r["lane_change_starts"] for r in kept])),
        "lane_change_aborts": sum(r.get("lane_change_aborts", 0) for r in kept),
        "lane_change_reversals": reversals,
        "lane_change_reversals_per_100_episodes": 100.0 * reversals / len(kept),
        "speed_command_changes_per_min": _mean(r["speed_command_changes_per_min"] for r in kept),
        "max_abs_jerk_mps3": max(r["max_abs_jerk_mps3"] for r in kept),
    }
