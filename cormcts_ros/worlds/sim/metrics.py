"""Per-episode metrics and their aggregation into result rows (pure functions).

Episode records and rows are plain JSON-ready dictionaries, so other harnesses (SUMO)
can produce the same keys. Definitions (docs/evaluation.md, "Metrics"):

- ``mean_speed_mps``: distance along the road / episode duration.
- ``time_to_complete_s``: episode duration of successful episodes (None otherwise).
- ``lane_changes_per_km``: lane changes started by the ego per km driven.
- ``max_abs_accel_mps2``: of the ego's executed longitudinal acceleration.
- lane-change starts, aborts and reversals, speed-command changes per minute and
  ``max_abs_jerk_mps3``: :mod:`cormcts_ros.worlds.maneuver_metrics` (every world's).
- ``min_ttc_s``: smallest time-to-collision with a vehicle in the ego's path, ahead or
  behind, over the episode (None when nothing ever closed in).
- ``decision_changes_per_min``: executed decisions (the supervisor's output when it is in
  the loop, else the planner's) that differ from the previous one, per minute of world
  time; ``reversals``: A -> B -> A where B lasted at most 2 s. The planner's own stream
  is kept as ``planner_decision_changes_per_min`` / ``planner_reversals``.
- ``plan_nodes_median``: median tree size the decisions rested on (Decision.nodes);
  ``tree_reuse_share``: share of plans that kept the tree (continued or advanced; None
  when tree reuse is off).
- ``supervisor_rules``: planning cycles decided by each supervisor rule (gate, abort,
  hold, hysteresis, recovery, commit).
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

import numpy as np

from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.supervisor import OVERRIDE_RULES
from cormcts_ros.worlds.episode import PlanRecord, decision_digest
from cormcts_ros.worlds.maneuver_metrics import (  # noqa: F401 - re-exported
    REVERSAL_WINDOW_S,
    LaneChangeEvent,
    count_reversals,
    decision_changes,
    maneuver_metrics,
    max_abs_jerk_mps3,
)
from cormcts_ros.worlds.sim.episode import EpisodeRun

SUPERVISOR_RULES = OVERRIDE_RULES  # counted per episode


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def supervisor_rule_counts(rules: Sequence[str]) -> dict[str, int]:
    """Planning cycles decided by each supervisor rule (zeros without a supervisor)."""
    return {name: sum(1 for r in rules if r == name) for name in SUPERVISOR_RULES}


def lane_change_events(plans: Sequence[PlanRecord]) -> list[LaneChangeEvent]:
    """The lane changes the ego's controller started (their decision's time and side)."""
    return [
        LaneChangeEvent(p.time_s, Maneuver(p.maneuver).lane_offset)
        for p in plans
        if p.lane_change_started and Maneuver(p.maneuver).is_lane_change
    ]


def episode_record(
    run: EpisodeRun, dt_s: float, nominal: bool, episode: int = 0
) -> dict[str, Any]:
    """The JSON-ready summary of one episode (one line of episodes.jsonl)."""
    trace = run.trace
    distance_m = trace.s_m[-1] - trace.s_m[0]
    duration = max(run.duration_s, dt_s)
    times = [p.time_s for p in run.plans]
    maneuvers = [p.maneuver for p in run.plans]
    planner_maneuvers = [
        p.planner_maneuver if p.planner_maneuver >= 0 else p.maneuver for p in run.plans
    ]
    plan_ms = np.array([p.elapsed_ms for p in run.plans], dtype=float)
    ttc = min(trace.ttc_s) if trace.ttc_s else math.inf
    return {
        "scenario": run.instance.name,
        "planner": run.planner,
        "nominal": nominal,
        "episode": episode,
        "seed": run.instance.seed,
        "outcome": run.outcome.value,
        "success": run.outcome.success,
        "duration_s": round(run.duration_s, 3),
        "distance_m": round(distance_m, 3),
        "mean_speed_mps": distance_m / duration,
        "time_to_complete_s": round(run.duration_s, 3) if run.outcome.success else None,
        "lane_changes": run.lane_changes,
        "lane_changes_per_km": run.lane_changes / (distance_m / 1000.0)
        if distance_m > 1.0
        else 0.0,
        "max_abs_accel_mps2": float(np.max(np.abs(trace.accel_mps2))) if trace.accel_mps2 else 0.0,
        "min_ttc_s": _finite_or_none(ttc),
        "decision_changes_per_min": decision_changes(maneuvers) / (duration / 60.0),
        "reversals": count_reversals(times, maneuvers),
        "planner_decision_changes_per_min": decision_changes(planner_maneuvers)
        / (duration / 60.0),
        "planner_reversals": count_reversals(times, planner_maneuvers),
        "supervisor": run.supervised,
        **maneuver_metrics(
            lane_change_events(run.plans),
            run.lane_change_aborts,
            maneuvers,
            duration,
            trace.accel_mps2,
            dt_s,
        ),
        "supervisor_rules": supervisor_rule_counts([p.rule for p in run.plans]),
        "aeb_interventions": run.aeb_interventions,
        "aeb_time_s": round(run.aeb_time_s, 3),
        "traffic_collisions": run.traffic_collisions,
        "collision_kind": run.collision_kind,
        "at_fault": run.at_fault,
        "contacts_not_at_fault": len(run.contacts_not_at_fault),
        "contact_kinds": list(run.contacts_not_at_fault),
        "fallbacks": sum(1 for p in run.plans if p.fallback),
        "plans": len(run.plans),
        "final_lane": run.instance.road.lane_at_d(trace.d_m[-1]),
        "final_s_m": round(trace.s_m[-1], 3),
        "plan_time_median_ms": float(np.median(plan_ms)) if plan_ms.size else None,
        "plan_time_p95_ms": float(np.percentile(plan_ms, 95)) if plan_ms.size else None,
        "plan_time_max_ms": float(np.max(plan_ms)) if plan_ms.size else None,
        "plan_times_ms": [round(float(x), 3) for x in plan_ms],
        "plan_nodes": [p.nodes for p in run.plans],
        "tree_reuse": [p.tree_reuse for p in run.plans],
        "decision_digest": decision_digest(run.plans),
    }


def tree_reuse_share(modes: Sequence[str]) -> float | None:
    """Share of plans that kept the tree; None when no plan used tree reuse."""
    used = [m for m in modes if m]
    return sum(1 for m in used if m != "rebuilt") / len(used) if used else None


def _mean(values: Iterable[float | None]) -> float | None:
    kept = [v for v in values if v is not None]
    return float(np.mean(kept)) if kept else None


def aggregate(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The own world's aggregates of the records of one scenario x planner x nominal/family.

    (Success, outcomes, speed and planning times, common to every world, are
    :func:`cormcts_ros.tools.evaluate.results.common_row`.)
    """
    if not records:
        raise ValueError("aggregate: no episode records")
    nodes = np.concatenate([np.asarray(r.get("plan_nodes", []), dtype=float) for r in records])
    ttcs = [r["min_ttc_s"] for r in records if r["min_ttc_s"] is not None]
    return {
        "max_abs_accel_mps2": max(r["max_abs_accel_mps2"] for r in records),
        "min_ttc_s": min(ttcs) if ttcs else None,
        "decision_changes_per_min": _mean(r["decision_changes_per_min"] for r in records),
        "reversals": sum(r["reversals"] for r in records),
        "supervisor_rules": {
            name: sum(r.get("supervisor_rules", {}).get(name, 0) for r in records)
            for name in SUPERVISOR_RULES
        },
        "aeb_interventions": sum(r["aeb_interventions"] for r in records),
        "traffic_collisions": sum(r["traffic_collisions"] for r in records),
        "at_fault_collisions": sum(1 for r in records if r.get("at_fault")),
        "not_at_fault_collisions": sum(1 for r in records if r.get("at_fault") is False),
        "contacts_not_at_fault": sum(r.get("contacts_not_at_fault", 0) for r in records),
        "plan_nodes_median": float(np.median(nodes)) if nodes.size else None,
        "tree_reuse_share": tree_reuse_share(
            [m for r in records for m in r.get("tree_reuse", [])]
        ),
    }
