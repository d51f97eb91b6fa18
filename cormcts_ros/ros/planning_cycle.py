"""One planning cycle of the planner node, without rclpy: check inputs, plan or fall back.

The node's timer takes a snapshot of the newest cached messages and hands it here:
:func:`assess_inputs` decodes and checks them (missing, stale, non-finite, wrong frame),
:func:`run_cycle` then calls the core planner once with the remaining deadline, or builds
the documented fallback decision, and :func:`cycle_level` rates the cycle OK / WARN /
ERROR for /diagnostics.

Fallback (docs/ros_interface.md, "Fallback"): when the ego odometry or the object list
is missing, stale or invalid, or the planner raised, the node publishes
``fallback_maneuver`` (default KEEP_LANE_DECELERATE: brake gently, stay in the lane);
when the ego is known to stand still it publishes KEEP_LANE_SAME_SPEED (hold). When the
core itself finds no feasible maneuver it returns its own fallback (STOP / hold).
Planning resumes in the first cycle whose inputs are good again.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from nav_msgs.msg import Odometry
from visualization_msgs.msg import MarkerArray

from cormcts_ros.planner import (
    ALL_MANEUVERS,
    Agent,
    Decision,
    EgoState,
    Maneuver,
    ManeuverValue,
    Planner,
    Scene,
)
from cormcts_ros.planner.step_kernel import STANDSTILL_MPS
from cormcts_ros.ros.params import PlanningSettings, RoadSettings
from msg_adapters import AdapterError, Level, decode_objects, odometry_to_ego

NS_PER_S = 1e9  # [ns/s]
MIN_PLAN_BUDGET_S = 1e-3  # [s] the core always gets at least this much time


@dataclass(frozen=True)
class InputSnapshot:
    """The newest cached messages and when they arrived (node clock, ns)."""

    ego_msg: Odometry | None
    ego_received_ns: int | None
    objects_msg: MarkerArray | None
    objects_received_ns: int | None
    now_ns: int


@dataclass(frozen=True)
class InputAssessment:
    """Decoded inputs, their ages, and what is wrong with them."""

    ego: EgoState | None  # None when missing / stale / invalid
    agents: tuple[Agent, ...] | None  # None when missing / stale / invalid
    ego_age_s: float  # inf when never received
    objects_age_s: float
    level: Level  # OK, WARN (not received yet) or ERROR (stale / invalid)
    problems: tuple[str, ...] = ()
    ignored_markers: int = 0

    @property
    def usable(self) -> bool:
        return self.ego is not None and self.agents is not None


def _age_s(received_ns: int | None, now_ns: int) -> float:
    return math.inf if received_ns is None else max(0.0, (now_ns - received_ns) / NS_PER_S)


def _check_input(
    name: str, msg: Any, age_s: float, stale_s: float, decode: Callable[[Any], Any]
) -> tuple[Any, Level, str | None]:
    """(decoded value or None, level, problem) of one cached input."""
    if msg is None:
        return None, Level.WARN, f"{name}: not received yet"
    if age_s > stale_s:
        return None, Level.ERROR, f"{name}: stale (age {age_s:.2f} s > {stale_s:g} s)"
    try:
        return decode(msg), Level.OK, None
    except AdapterError as exc:
        return None, Level.ERROR, str(exc)


def assess_inputs(
    snapshot: InputSnapshot, road: RoadSettings, settings: PlanningSettings
) -> InputAssessment:
    """Decode and check the snapshot's inputs (pure; no exception escapes for bad input)."""
    ego_age = _age_s(snapshot.ego_received_ns, snapshot.now_ns)
    objects_age = _age_s(snapshot.objects_received_ns, snapshot.now_ns)
    ego, ego_level, ego_problem = _check_input(
        "ego odometry",
        snapshot.ego_msg,
        ego_age,
        settings.stale_timeout_s,
        lambda msg: odometry_to_ego(msg, road.frame),
    )
    decoded, objects_level, objects_problem = _check_input(
        "objects",
        snapshot.objects_msg,
        objects_age,
        settings.stale_timeout_s,
        lambda msg: decode_objects(msg, road.frame, settings.objects_namespace),
    )
    agents = decoded.agents if decoded is not None else None
    ignored = decoded.ignored_markers if decoded is not None else 0
    problems = tuple(p for p in (ego_problem, objects_problem) if p is not None)
    return InputAssessment(
        ego, agents, ego_age, objects_age, max(ego_level, objects_level), problems, ignored
    )


def scene_time_s(snapshot: InputSnapshot) -> float:
    """The time of the scene on the node clock [s]: when the ego odometry arrived (the ego
    state is the one the tree-reuse check compares with its prediction), else the tick."""
    received_ns = (
        snapshot.ego_received_ns if snapshot.ego_received_ns is not None else snapshot.now_ns
    )
    return received_ns / NS_PER_S


def fallback_decision(settings: PlanningSettings, ego: EgoState | None, reason: str) -> Decision:
    """The documented input fallback as a Decision (no maneuver evaluated: all values zero)."""
    maneuver = settings.fallback_maneuver
    if (
        ego is not None
        and ego.speed_mps < STANDSTILL_MPS
        and maneuver is not Maneuver.KEEP_LANE_SAME_SPEED
    ):
        maneuver = Maneuver.KEEP_LANE_SAME_SPEED
    values = tuple(ManeuverValue(m, False, 0.0, 0.0, 0.0, 0) for m in ALL_MANEUVERS)
    return Decision(
        maneuver,
        values,
        settings.planner_name,
        0,
        0,
        0,
        0.0,
        (maneuver,),
        "input_fallback",
        0.0,
        fallback=True,
        reason=reason,
    )


@dataclass
class CycleResult:
    """What one cycle decided and why."""

    decision: Decision
    assessment: InputAssessment
    level: Level
    problems: tuple[str, ...]
    plan_error: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    # the scene the planner planned on (None: input fallback / planner raised)
    scene: Scene | None = None


def run_cycle(
    snapshot: InputSnapshot,
    road: RoadSettings,
    settings: PlanningSettings,
    planner: Planner,
    tick_perf_s: float,
    clock: Callable[[], float] = time.perf_counter,
) -> CycleResult:
    """Assess the inputs and plan once within the deadline ``tick + time_budget_s``, or fall
    back."""
    assessment = assess_inputs(snapshot, road, settings)
    if not assessment.usable:
        reason = "; ".join(assessment.problems)
        return CycleResult(
            fallback_decision(settings, assessment.ego, reason),
            assessment,
            assessment.level,
            assessment.problems,
        )
    assert assessment.ego is not None and assessment.agents is not None
    scene = Scene.build(assessment.ego, assessment.agents, road.road, road.mission)
    remaining_s = settings.core.search.time_budget_s - (clock() - tick_perf_s)
    try:
        decision = planner.plan(
            scene, time_budget_s=max(MIN_PLAN_BUDGET_S, remaining_s), now_s=scene_time_s(snapshot)
        )
    except Exception as exc:  # noqa: BLE001 - the node must never crash on a planner bug
        error = f"planner raised {type(exc).__name__}: {exc}"
        return CycleResult(
            fallback_decision(settings, assessment.ego, error),
            assessment,
            Level.ERROR,
            assessment.problems + (error,),
            plan_error=error,
        )
    level, problems = cycle_level(decision, assessment, settings)
    return CycleResult(decision, assessment, level, problems, scene=scene)


def cycle_level(
    decision: Decision, assessment: InputAssessment, settings: PlanningSettings
) -> tuple[Level, tuple[str, ...]]:
    """OK, or WARN when the core fell back (nothing feasible) or stopped at the deadline."""
    problems = list(assessment.problems)
    level = assessment.level
    if decision.fallback:
        problems.append(f"planner: {decision.reason or 'no feasible maneuver'}")
        level = max(level, Level.WARN)
    if decision.stop_reason == "deadline":
        problems.append(
            f"planner: deadline reached after {decision.nodes} of "
            f"{settings.core.search.node_budget} nodes"
        )
        level = max(level, Level.WARN)
    return level, tuple(problems)


def diagnostic_summary(
    result: CycleResult, cycle: int, latency_ms: float, overruns: int, settings: PlanningSettings
) -> tuple[str, dict[str, Any]]:
    """Message and key/values of the planner's DiagnosticStatus for one cycle."""
    d, a = result.decision, result.assessment
    message = "planning" if not result.problems else "; ".join(result.problems)
    values: dict[str, Any] = {
        "cycle": cycle,
        "chosen": d.maneuver.name,
        "fallback": d.fallback,
        "planner": settings.planner_name,
        "planning_time_ms": 1000.0 * d.elapsed_s,
        "latency_ms": latency_ms,
        "nodes": d.nodes,
        "depth": d.depth,
        "iterations": d.iterations,
        "stop_reason": d.stop_reason,
        "ego_age_s": a.ego_age_s,
        "objects_age_s": a.objects_age_s,
        "objects": -1 if a.agents is None else len(a.agents),
        "overruns": overruns,
        "period_s": settings.period_s,
        "time_budget_s": settings.core.search.time_budget_s,
        "node_budget": settings.core.search.node_budget,
        "reason": d.reason,
    }
    return message, values


def ego_summary(ego: EgoState | None, road: RoadSettings) -> dict[str, Any] | None:
    """The ego as seen by the planner (for the values message and logs)."""
    if ego is None:
        return None
    return {
        "s_m": round(ego.s_m, 3),
        "d_m": round(ego.d_m, 3),
        "lane": road.road.lane_at_d(ego.d_m),
        "speed_mps": round(ego.speed_mps, 3),
    }
