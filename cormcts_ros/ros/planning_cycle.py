"""One planning cycle of the planner node, without rclpy: check inputs, plan or fall back.

The node's timer takes a snapshot of the newest cached messages and hands it here:
:func:`assess_inputs` decodes and checks them (missing, stale by arrival or header
stamp, from before a clock jump, non-finite, wrong frame, implausible, off the road; bad
objects are dropped one by one and only the relevant ones are kept,
:mod:`cormcts_ros.ros.input_checks`), :func:`run_cycle` then calls the core planner once
with the remaining deadline, or builds the documented fallback decision, and
:func:`cycle_level` rates the cycle OK / WARN / ERROR for /diagnostics.

Fallback (docs/ros_interface.md, "Fallback"): when the ego odometry or the object list
as a whole is missing, stale or invalid, or the planner (or its supervisor) raised, the
node publishes ``fallback_maneuver`` (default KEEP_LANE_DECELERATE: brake gently, stay in
the lane);
when the ego is known to stand still it publishes KEEP_LANE_SAME_SPEED (hold). When the
core itself finds no feasible maneuver it returns its own fallback (STOP / hold).
Planning resumes in the first cycle whose inputs are good again.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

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
from cormcts_ros.planner.decision import DEADLINE_STOP
from cormcts_ros.planner.search.mcts import MISSION_UNREACHABLE
from cormcts_ros.planner.step_kernel import STANDSTILL_MPS
from cormcts_ros.planner.supervised import SupervisorError
from cormcts_ros.ros.input_checks import (
    InputChecks,
    ego_jump_m,
    ego_problem,
    off_road_m,
    stamp_age_s,
)
from cormcts_ros.ros.params import PlanningSettings, RoadSettings
from msg_adapters import (
    AdapterError,
    DecodedObjects,
    Level,
    decode_objects,
    ns_from_time,
    odometry_to_ego,
)
from msg_adapters.objects import RelevanceWindow, StampWindow

NS_PER_S = 1e9  # [ns/s]
MIN_PLAN_BUDGET_S = 1e-3  # [s] the core always gets at least this much time
INPUT_FALLBACK_STOP = "input_fallback"  # the stop_reason of a cycle whose inputs were unusable


@dataclass(frozen=True)
class CachedInput:
    """The newest message of one input (an rclpy message or serialized bytes) and its arrival."""

    msg: Any
    received_ns: int  # node clock
    epoch: int = 0  # the ClockMonitor epoch it arrived in (older epochs: before a jump back)
    stamp_ns: int | None = None  # its header stamp (None: none readable)


@dataclass(frozen=True)
class InputSnapshot:
    """The newest cached inputs, the tick's time (node clock, ns) and the last good ego."""

    ego: CachedInput | None
    objects: CachedInput | None
    now_ns: int
    epoch: int = 0
    last_ego: tuple[EgoState, int] | None = None  # the previous good ego and its stamp [ns]


@dataclass(frozen=True)
class InputAssessment:
    """Decoded inputs, their ages, and what is wrong with them."""

    ego: EgoState | None  # None when missing / stale / invalid
    agents: tuple[Agent, ...] | None  # None when missing / stale / invalid
    ego_age_s: float  # inf when never received
    objects_age_s: float
    level: Level  # OK, WARN (not received yet, objects dropped, ego jumped) or ERROR
    problems: tuple[str, ...] = ()
    ignored_markers: int = 0
    ego_stamp_ns: int | None = None
    objects: DecodedObjects | None = None  # what decoding kept and dropped
    ego_jump_m: float | None = None  # [m] a localization jump seen this cycle

    @property
    def usable(self) -> bool:
        return self.ego is not None and self.agents is not None


@dataclass(frozen=True)
class _Checked:
    """One input after its checks."""

    value: Any
    age_s: float
    level: Level
    problems: tuple[str, ...] = ()


def _arrival_problem(
    name: str, cached: CachedInput | None, snapshot: InputSnapshot, stale_s: float
) -> _Checked | None:
    """The problem of an input's presence and arrival time (None: go on and decode it)."""
    if cached is None:
        return _Checked(None, math.inf, Level.WARN, (f"{name}: not received yet",))
    age_s = max(0.0, (snapshot.now_ns - cached.received_ns) / NS_PER_S)
    if cached.epoch != snapshot.epoch:
        return _Checked(
            None, math.inf, Level.ERROR, (f"{name}: received before the node clock jumped back",)
        )
    if age_s > stale_s:
        return _Checked(
            None, age_s, Level.ERROR, (f"{name}: stale (age {age_s:.2f} s > {stale_s:g} s)",)
        )
    return None


def _assess_ego(
    snapshot: InputSnapshot, road: RoadSettings, settings: PlanningSettings
) -> tuple[_Checked, int | None, float | None]:
    """(checked ego, its stamp [ns], the jump [m] seen) of the snapshot."""
    name, checks = "ego odometry", settings.inputs
    early = _arrival_problem(name, snapshot.ego, snapshot, settings.stale_timeout_s)
    if early is not None:
        return early, None, None
    assert snapshot.ego is not None
    msg = snapshot.ego.msg
    arrival_s = max(0.0, (snapshot.now_ns - snapshot.ego.received_ns) / NS_PER_S)
    try:
        ego = odometry_to_ego(msg, road.frame)
        stamp_ns = ns_from_time(msg.header.stamp)
    except (AdapterError, AttributeError, TypeError) as exc:
        return _Checked(None, arrival_s, Level.ERROR, (str(exc),)), None, None
    age_s, stamp_problem = stamp_age_s(
        name, stamp_ns, snapshot.now_ns, settings.stale_timeout_s, checks.stamp_tolerance_s
    )
    problem = stamp_problem or ego_problem(ego, checks)
    outside_m = off_road_m(ego, road.road, road.frame)
    if problem is None and outside_m > 0.0:
        problem = (
            f"{name}: the ego is {outside_m:.1f} m off the known road (s = {ego.s_m:.1f} m, "
            f"d = {ego.d_m:.1f} m)"
        )
    if problem is not None:
        return _Checked(None, max(arrival_s, age_s), Level.ERROR, (problem,)), stamp_ns, None
    jump = None
    if snapshot.last_ego is not None:
        jump = ego_jump_m(*snapshot.last_ego, ego, stamp_ns, checks)
    if jump is not None:
        note = f"{name}: position jumped {jump:.1f} m (localization reset?); tree dropped"
        return _Checked(ego, max(arrival_s, age_s), Level.WARN, (note,)), stamp_ns, jump
    return _Checked(ego, max(arrival_s, age_s), Level.OK), stamp_ns, None


def relevance_window(ego: EgoState, road: RoadSettings, checks: InputChecks) -> RelevanceWindow:
    """The objects kept around ``ego``: along the road ahead/behind, within the road's band."""
    right_edge_m, left_edge_m = road.road.edges_d_m
    return RelevanceWindow(
        ego.s_m,
        checks.range_ahead_m,
        checks.range_behind_m,
        right_edge_m - checks.lateral_margin_m,
        left_edge_m + checks.lateral_margin_m,
        checks.max_objects,
    )


def _assess_objects(
    snapshot: InputSnapshot,
    road: RoadSettings,
    settings: PlanningSettings,
    ego: EgoState | None,
) -> tuple[_Checked, DecodedObjects | None]:
    """(checked agents, what decoding kept and dropped) of the snapshot's object list."""
    name, checks = "objects", settings.inputs
    early = _arrival_problem(name, snapshot.objects, snapshot, settings.stale_timeout_s)
    if early is not None:
        return early, None
    assert snapshot.objects is not None
    stale_ns = int(settings.stale_timeout_s * NS_PER_S)
    window = StampWindow(
        snapshot.now_ns - stale_ns, snapshot.now_ns + int(checks.stamp_tolerance_s * NS_PER_S)
    )
    arrival_s = max(0.0, (snapshot.now_ns - snapshot.objects.received_ns) / NS_PER_S)
    try:
        decoded = decode_objects(
            snapshot.objects.msg,
            road.frame,
            settings.objects_namespace,
            checks.object_limits(),
            window,
            None if ego is None else relevance_window(ego, road, checks),
        )
    except AdapterError as exc:
        return _Checked(None, arrival_s, Level.ERROR, (str(exc),)), None
    age_s = arrival_s
    if decoded.stamp_ns is not None:
        stamp_age, problem = stamp_age_s(
            name,
            decoded.stamp_ns,
            snapshot.now_ns,
            settings.stale_timeout_s,
            checks.stamp_tolerance_s,
        )
        age_s = max(arrival_s, stamp_age)
        if problem is not None:
            return _Checked(None, age_s, Level.ERROR, (problem,)), decoded
    dropped, total = decoded.dropped_count, decoded.object_count
    if not dropped:
        return _Checked(decoded.agents, age_s, Level.OK), decoded
    detail = f"{dropped} of {total} objects dropped ({decoded.dropped_summary()})"
    if decoded.frame_id not in ("", road.frame.frame_id):
        detail += (
            f"; list in frame {decoded.frame_id!r}, not the road frame {road.frame.frame_id!r}"
        )
    if dropped > checks.max_dropped_fraction * total:
        return _Checked(None, age_s, Level.ERROR, (f"{name}: unusable, {detail}",)), decoded
    return _Checked(decoded.agents, age_s, Level.WARN, (f"{name}: {detail}",)), decoded


def assess_inputs(
    snapshot: InputSnapshot, road: RoadSettings, settings: PlanningSettings
) -> InputAssessment:
    """Decode and check the snapshot's inputs (pure; no exception escapes for bad input)."""
    ego, ego_stamp_ns, jump_m = _assess_ego(snapshot, road, settings)
    objects, decoded = _assess_objects(snapshot, road, settings, ego.value)
    return InputAssessment(
        ego.value,
        objects.value,
        ego.age_s,
        objects.age_s,
        max(ego.level, objects.level),
        ego.problems + objects.problems,
        decoded.ignored_markers if decoded is not None else 0,
        ego_stamp_ns,
        decoded,
        jump_m,
    )


def scene_time_s(snapshot: InputSnapshot) -> float:
    """The time of the scene on the node clock [s]: when the ego odometry arrived (the ego
    state is the one the tree-reuse check compares with its prediction), else the tick."""
    received_ns = snapshot.ego.received_ns if snapshot.ego is not None else snapshot.now_ns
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
        INPUT_FALLBACK_STOP,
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
    inputs_ms: float = 0.0  # [ms] decoding and checking the inputs (tick -> scene)
    supervisor_error: bool = False  # the supervisor of the pipeline raised (plan_error says how)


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
    inputs_ms = 1000.0 * (clock() - tick_perf_s)
    if not assessment.usable:
        reason = "; ".join(assessment.problems)
        return CycleResult(
            fallback_decision(settings, assessment.ego, reason),
            assessment,
            assessment.level,
            assessment.problems,
            inputs_ms=inputs_ms,
        )
    assert assessment.ego is not None and assessment.agents is not None
    scene = Scene.build(assessment.ego, assessment.agents, road.road, road.mission)
    remaining_s = settings.core.search.time_budget_s - (clock() - tick_perf_s)
    try:
        decision = planner.plan(
            scene, time_budget_s=max(MIN_PLAN_BUDGET_S, remaining_s), now_s=scene_time_s(snapshot)
        )
    except Exception as exc:  # noqa: BLE001 - the node must never crash on a planner bug
        supervisor_error = isinstance(exc, SupervisorError)
        error = str(exc) if supervisor_error else f"planner raised {type(exc).__name__}: {exc}"
        return CycleResult(
            fallback_decision(settings, assessment.ego, error),
            assessment,
            Level.ERROR,
            assessment.problems + (error,),
            plan_error=error,
            inputs_ms=inputs_ms,
            supervisor_error=supervisor_error,
        )
    level, problems = cycle_level(decision, assessment, settings)
    return CycleResult(decision, assessment, level, problems, scene=scene, inputs_ms=inputs_ms)


def cycle_level(
    decision: Decision, assessment: InputAssessment, settings: PlanningSettings
) -> tuple[Level, tuple[str, ...]]:
    """OK, or WARN when the core fell back (nothing feasible), gave up an unreachable mission
    or stopped at the deadline."""
    problems = list(assessment.problems)
    level = assessment.level
    unreachable = decision.extra.get(MISSION_UNREACHABLE)
    if unreachable:
        problems.append(f"planner: mission unreachable ({unreachable}): driving on")
        level = max(level, Level.WARN)
    if decision.fallback:
        problems.append(f"planner: {decision.reason or 'no feasible maneuver'}")
        level = max(level, Level.WARN)
    if decision.stop_reason == DEADLINE_STOP:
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
    lane = road.road.lane_at_d(ego.d_m)
    summary: dict[str, Any] = {
        "s_m": round(ego.s_m, 3),
        "d_m": round(ego.d_m, 3),
        "lane": lane,
        "speed_mps": round(ego.speed_mps, 3),
    }
    if road.lane_ids is not None:  # a map road: the lanelets of the ego's lane
        summary["lane_ids"] = list(road.lane_ids[lane])
    return summary
