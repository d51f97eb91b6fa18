"""The COR-MCTS planner node: cached inputs, a planning timer, decisions out.

Subscriptions only cache the newest message (and its arrival time); the object list is
taken serialized (a ``raw`` subscription) and decoded vectorised in the cycle, only the
objects near the ego in full. A timer at ``planning_rate_hz`` snapshots the cache, runs
one planning cycle (:mod:`cormcts_ros.ros.planning_cycle`: decode, check stamps and
plausibility, plan once within ``core.search.time_budget_s`` of the tick, or fall back)
and publishes the maneuver, the per-maneuver values, /diagnostics and RViz markers. The
planner is the core's decision pipeline: every decision goes through the tactical
supervisor (:mod:`cormcts_ros.ros.cycle_supervision`). A wall-clock watchdog reports a node clock
that does not advance (``use_sim_time`` without ``/clock``). Topics, QoS, parameters and
the fallback are documented in docs/ros_interface.md.

Two executables share this behaviour (:class:`PlannerBehaviour`): ``planner_node``
(:class:`PlannerNode`, plans from startup) and ``planner_lifecycle_node``
(:mod:`cormcts_ros.ros.planner_lifecycle_node`, a managed node: configure, activate, ...).

Run: ``planner_node`` (console script) or ``python -m cormcts_ros.ros.planner_node``, with
``--ros-args --params-file config/planner.yaml`` or ``-p name:=value``.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.qos_overriding_options import QoSOverridingOptions, QoSPolicyKind
from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from cormcts_ros.planner import warm_up
from cormcts_ros.planner.search.tree import tree_to_dict
from cormcts_ros.planner.supervised import keep_supervision, reset_supervision
from cormcts_ros.ros import topics
from cormcts_ros.ros.cycle_supervision import Supervision, make_pipeline, supervise
from cormcts_ros.ros.gc_policy import collect_between_cycles
from cormcts_ros.ros.input_checks import ClockJump, ClockMonitor
from cormcts_ros.ros.node_main import run_node
from cormcts_ros.ros.params import (
    MANEUVER_TRANSIENT_LOCAL,
    STRICT_PARAMETERS,
    ParamsError,
    PlanningSettings,
    RoadSettings,
    check_unknown_parameters,
    declare_specs,
    explicit_parameter_names,
    planner_specs,
    planning_settings_from_values,
)
from cormcts_ros.ros.planning_cycle import (
    CachedInput,
    CycleResult,
    InputSnapshot,
    diagnostic_summary,
    ego_summary,
    run_cycle,
)
from cormcts_ros.ros.road_source import MapRoad, RoadUpdate, TopicRoad, make_road_source
from msg_adapters import (
    Level,
    debug_to_msg,
    decision_to_markers,
    decision_to_values_msg,
    diagnostics_msg,
    gate_dict,
    maneuver_to_msg,
    ns_from_time,
    status_msg,
)
from msg_adapters.marker_cdr import supports_representation, warm_up_marker_parser
from msg_adapters.objects import objects_stamp_ns

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # the cormcts_ros package (logged at startup)
NODE_NAME = "cormcts_planner"
DIAGNOSTIC_NAME = "cormcts_ros: planner"
WARN_THROTTLE_S = 2.0  # [s] per-tick warnings are logged at most this often
NS_PER_S = 1e9  # [ns/s]
NO_ROAD = (
    "no road: set road.source (scenario, parameters, map, topic) or the scenario parameter; "
    "nothing is planned or published to act on"
)
WATCHDOG_PERIOD_S = 1.0  # [s] wall-clock period of the no-clock watchdog
# [s] no planning tick for this long (and 3 periods) on the wall clock: the clock is missing
MIN_SILENCE_S = 2.0
# policies a qos_overrides.<topic>.publisher|subscription.<policy> parameter may set
OVERRIDABLE_POLICIES = (
    QoSPolicyKind.HISTORY,
    QoSPolicyKind.DEPTH,
    QoSPolicyKind.RELIABILITY,
    QoSPolicyKind.DURABILITY,
)


def qos_overrides() -> QoSOverridingOptions:
    """The QoS overriding options of every topic of the node (``qos_overrides.*`` params)."""
    return QoSOverridingOptions(policy_kinds=OVERRIDABLE_POLICIES)


class PlannerBehaviour:
    """The planner node's behaviour, mixed into an rclpy ``Node`` or ``LifecycleNode``.

    ``_declare`` (in the constructor) declares and checks parameters; ``_configure`` builds
    the planner and the topics; ``_activate`` starts the timers; ``_deactivate`` stops them;
    ``_cleanup`` releases everything ``_configure`` made.
    """

    _make_publisher: Callable[..., Any]

    def _declare(self: Any) -> None:
        specs = planner_specs()
        self._values = declare_specs(self, specs)
        check_unknown_parameters(self, specs, bool(self._values[STRICT_PARAMETERS]))
        self._settings: PlanningSettings | None = None
        self._road: RoadSettings | None = None
        self._pending: tuple[dict[str, Any], PlanningSettings] | None = None
        self._timer = self._watchdog = None
        self._road_problem: str | None = None
        self._own_publishers: list[Any] = []
        self._own_subscriptions: list[Any] = []
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)

    def _configure(self: Any) -> None:
        """Validate the parameters, warm the planner up, create the topics (ParamsError)."""
        self._road_source = make_road_source(self._values, explicit_parameter_names(self))
        self._road = self._road_source.update(None).road
        self._settings = planning_settings_from_values(self._values)
        warm_started = time.perf_counter()
        kernels = warm_up(self._settings.core.search.backend)  # compile now, not in cycle 1
        warm_up_marker_parser()
        warm_up_s = time.perf_counter() - warm_started
        self._planner = make_pipeline(self._settings)
        self._reset_inputs()
        self._create_topics()
        road = self._road
        where = (
            f"road from {self._road_source.description}"
            if road is None
            else f"road from {road.source}: {road.road.lane_count} lanes, mission "
            f"{road.mission.kind.value}, frame {road.frame.frame_id!r}"
        )
        self.get_logger().info(
            f"planning with {self._settings.planner_name} at "
            f"{self._settings.planning_rate_hz:g} Hz, budget "
            f"{self._settings.core.search.node_budget} nodes / "
            f"{self._settings.core.search.time_budget_s:g} s; {where}; "
            f"{kernels.name} backend ready in {warm_up_s:.1f} s; package at {PACKAGE_DIR}"
        )

    def _reset_inputs(self: Any) -> None:
        self._ego: CachedInput | None = None
        self._objects: CachedInput | None = None
        self._last_ego = None
        self._clock_monitor = ClockMonitor()
        self._cycle = self._overruns = 0
        self._dropped_total = self._out_of_order = 0
        self._was_degraded = False
        self._last_tick_monotonic_ns = time.monotonic_ns()

    def _create_topics(self: Any) -> None:
        maneuver_qos = copy.copy(topics.DECISION_QOS)
        if self._values[MANEUVER_TRANSIENT_LOCAL]:
            maneuver_qos = topics.LATCHED_DECISION_QOS
        pub = self._publisher
        self._maneuver_pub = pub(String, topics.MANEUVER_TOPIC, maneuver_qos)
        self._values_pub = pub(String, topics.VALUES_TOPIC, topics.DECISION_QOS)
        self._markers_pub = pub(MarkerArray, topics.MARKERS_TOPIC, topics.MARKERS_QOS)
        self._debug_pub = pub(String, topics.DEBUG_TOPIC, topics.DECISION_QOS)
        self._diag_pub = pub(DiagnosticArray, topics.DIAGNOSTICS_TOPIC, topics.DIAGNOSTICS_QOS)
        if isinstance(self._road_source, TopicRoad):
            self._own_subscriptions.append(
                self.create_subscription(
                    MarkerArray,
                    topics.ROAD_TOPIC,
                    self._on_road,
                    copy.copy(topics.ROAD_QOS),
                    qos_overriding_options=qos_overrides(),
                )
            )
        if isinstance(self._road_source, MapRoad):
            self._own_subscriptions.append(
                self.create_subscription(
                    PoseStamped,
                    topics.GOAL_TOPIC,
                    self._on_goal,
                    copy.copy(topics.GOAL_QOS),
                    qos_overriding_options=qos_overrides(),
                )
            )
        self._own_subscriptions += [
            self.create_subscription(
                Odometry,
                topics.EGO_ODOMETRY_TOPIC,
                self._on_ego,
                copy.copy(topics.SENSOR_QOS),
                qos_overriding_options=qos_overrides(),
            ),
            self.create_subscription(
                MarkerArray,
                topics.OBJECTS_TOPIC,
                self._on_objects,
                copy.copy(topics.SENSOR_QOS),
                qos_overriding_options=qos_overrides(),
                raw=True,
            ),
        ]

    def _publisher(self: Any, msg_type: Any, topic: str, qos: QoSProfile) -> Any:
        publisher = self._make_publisher(
            msg_type, topic, copy.copy(qos), qos_overriding_options=qos_overrides()
        )
        self._own_publishers.append(publisher)
        return publisher

    def _activate(self: Any) -> None:
        assert self._settings is not None
        self._last_tick_monotonic_ns = time.monotonic_ns()
        self._timer = self.create_timer(self._settings.period_s, self._on_timer)
        self._watchdog = self.create_timer(
            WATCHDOG_PERIOD_S, self._on_watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def _deactivate(self: Any) -> None:
        for timer in (self._timer, self._watchdog):
            if timer is not None:
                self.destroy_timer(timer)
        self._timer = self._watchdog = None

    def _cleanup(self: Any) -> None:
        self._deactivate()
        for subscription in self._own_subscriptions:
            self.destroy_subscription(subscription)
        for publisher in self._own_publishers:
            self.destroy_publisher(publisher)
        self._own_subscriptions, self._own_publishers = [], []
        self._settings = self._road = None
        self._planner = None

    @property
    def settings(self) -> PlanningSettings:
        """The planning settings in force (changes with valid parameter updates)."""
        assert self._settings is not None, "not configured"
        return self._settings

    @property
    def road_settings(self) -> RoadSettings | None:
        """Road, mission and frame (fixed at configuration; None: no road given)."""
        return self._road

    # --- callbacks: cache only ----------------------------------------------------------

    def _now_ns(self: Any) -> int:
        return self.get_clock().now().nanoseconds

    def _on_ego(self: Any, msg: Odometry) -> None:
        stamp_ns = ns_from_time(msg.header.stamp)
        if self._is_out_of_order(self._ego, stamp_ns):
            return
        self._ego = CachedInput(msg, self._now_ns(), self._clock_monitor.epoch, stamp_ns)

    def _on_objects(self: Any, data: bytes | MarkerArray) -> None:
        """Cache the serialized list (rclpy deserializes what the fast parser does not read)."""
        if isinstance(data, bytes) and not supports_representation(data):
            try:
                data = deserialize_message(data, MarkerArray)
            except Exception:  # noqa: BLE001 - unreadable: decoding reports it in the cycle
                pass
        stamp_ns = objects_stamp_ns(data)
        if self._is_out_of_order(self._objects, stamp_ns):
            return
        self._objects = CachedInput(data, self._now_ns(), self._clock_monitor.epoch, stamp_ns)

    def _on_road(self: Any, msg: MarkerArray) -> None:
        """A road message: the next cycles plan on it (a bad one is dropped, with a warning)."""
        problem = self._road_source.offer(msg)
        if problem is not None:
            self.get_logger().warning(
                f"road message dropped: {problem}", throttle_duration_sec=WARN_THROTTLE_S
            )

    def _on_goal(self: Any, msg: PoseStamped) -> None:
        """A goal pose: route to it on the map from the ego's next position."""
        frame_id = self._values["road_frame.frame_id"]
        if msg.header.frame_id != frame_id:
            problem = f"goal ignored: frame {msg.header.frame_id!r} is not {frame_id!r}"
        else:
            problem = self._road_source.set_goal(msg.pose.position.x, msg.pose.position.y)
        if problem is None:
            self.get_logger().info(
                f"goal ({msg.pose.position.x:.1f}, {msg.pose.position.y:.1f}): routing on the map"
            )
        else:
            self.get_logger().warning(problem, throttle_duration_sec=WARN_THROTTLE_S)

    def _is_out_of_order(self: Any, cached: CachedInput | None, stamp_ns: int | None) -> bool:
        """True (and counted) for a message stamped before the one already cached."""
        if cached is None or stamp_ns is None or cached.epoch != self._clock_monitor.epoch:
            return False
        cached_ns = cached.stamp_ns
        tolerance_ns = int(self._settings.inputs.stamp_tolerance_s * NS_PER_S)
        if cached_ns is None or cached_ns > self._now_ns() + tolerance_ns:
            return False  # the cached one is from the future: never let it block newer data
        if 0 < stamp_ns < cached_ns:
            self._out_of_order += 1
            return True
        return False

    # --- parameters ---------------------------------------------------------------------

    def _on_set_parameters(self: Any, parameters: list[Parameter]) -> SetParametersResult:
        """Validate the update as a whole; reject with the reason, keeping the old values.

        A list given to ``set_parameters_atomically`` is one update: all or nothing.
        """
        ours = [p for p in parameters if p.name in self._values]
        if not ours:  # e.g. rclpy declaring the qos_overrides.* parameters
            return SetParametersResult(successful=True)
        values = dict(self._values)
        for parameter in ours:
            values[parameter.name] = parameter.value
        try:
            settings = planning_settings_from_values(values)
        except ParamsError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (values, settings)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self: Any, parameters: list[Parameter]) -> None:
        if self._pending is None:
            return
        values, settings = self._pending
        self._pending = None
        old = self._settings
        self._values = values
        if old is None:  # not configured: the values are used at configuration
            return
        self._settings = settings
        planner = make_pipeline(settings)
        keep_supervision(planner, self._planner)  # same rules: the running lane change goes on
        self._planner = planner
        if settings.planning_rate_hz != old.planning_rate_hz and self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(settings.period_s, self._on_timer)
        self.get_logger().info(f"parameters updated: {', '.join(p.name for p in parameters)}")

    # --- the planning cycle -------------------------------------------------------------

    def _on_timer(self: Any) -> None:
        tick_perf_s = time.perf_counter()
        now = self.get_clock().now()
        self._last_tick_monotonic_ns = time.monotonic_ns()
        update = self._road_source.update(None if self._ego is None else self._ego.msg)
        self._follow_road(update)
        if self._road is None:
            self._publish_no_road(now, update.problem)
            return
        jump = self._clock_monitor.tick(now.nanoseconds, self._last_tick_monotonic_ns)
        if jump is not None:
            self._after_clock_jump(jump)
        snapshot = InputSnapshot(
            self._ego, self._objects, now.nanoseconds, self._clock_monitor.epoch, self._last_ego
        )
        settings, road = self._settings, self._road
        result = run_cycle(snapshot, road, settings, self._planner, tick_perf_s)
        notes = tuple(n for n in (jump and jump.describe(), self._road_problem) if n)
        if notes:
            result = dataclasses.replace(
                result, level=max(result.level, Level.WARN), problems=result.problems + notes
            )
        self._note_inputs(result)
        supervision = supervise(self._planner, result)
        self._maneuver_pub.publish(maneuver_to_msg(supervision.supervised.maneuver))
        latency_ms = 1000.0 * (time.perf_counter() - tick_perf_s)
        self._cycle += 1
        if latency_ms > 1000.0 * settings.period_s:
            self._overruns += 1
        self._publish_details(result, supervision, now, latency_ms, input_stamps_ns(result))
        self._log_cycle(supervision)
        collect_between_cycles()

    def _follow_road(self: Any, update: RoadUpdate) -> None:
        """Take this cycle's road; drop what holds the old stations or lane indices."""
        if update.restationed:
            drop = getattr(self._planner, "drop_tree", None)
            if drop is not None:
                drop("road window re-anchored")
        if update.restationed or update.relabelled:
            self._last_ego = None  # its stations are not this road's: no jump check across
        if update.relabelled:
            reset_supervision(self._planner)
        self._road = update.road
        self._road_problem = update.problem

    def _publish_no_road(self: Any, now: Any, reason: str | None) -> None:
        """Without a road there is nothing to act on: no maneuver, an ERROR that says why."""
        self._cycle += 1
        message = NO_ROAD if reason is None else f"{NO_ROAD}; {reason}"
        self.get_logger().error(message, throttle_duration_sec=WARN_THROTTLE_S)
        fields = {"cycle": self._cycle, "stamp_ns": now.nanoseconds, "level": "ERROR"}
        self._debug_pub.publish(String(data=json.dumps({**fields, "problems": [message]})))
        status = status_msg(
            DIAGNOSTIC_NAME, self.get_fully_qualified_name(), Level.ERROR, message, fields
        )
        self._diag_pub.publish(diagnostics_msg(now.to_msg(), [status]))

    def _after_clock_jump(self: Any, jump: ClockJump) -> None:
        """Time-based state is void after a jump: the kept tree, the supervisor's timers."""
        self.get_logger().warning(f"{jump.describe()}: inputs received before it are stale")
        assert self._settings is not None
        self._planner = make_pipeline(self._settings)  # a new tree and a fresh supervisor
        self._last_ego = None

    def _note_inputs(self: Any, result: CycleResult) -> None:
        """Remember the good ego (for jump checks); count dropped objects; drop the tree on a
        localization jump."""
        a = result.assessment
        if a.ego is not None and a.ego_stamp_ns is not None:
            self._last_ego = (a.ego, a.ego_stamp_ns)
        if a.ego_jump_m is not None:
            drop = getattr(self._planner, "drop_tree", None)
            if drop is not None:
                drop("ego position jumped")
        if a.objects is not None:
            self._dropped_total += a.objects.dropped_count

    def _on_watchdog(self: Any) -> None:
        """Report a planning timer that does not fire (no /clock, paused clock) on /diagnostics."""
        assert self._settings is not None
        silent_s = (time.monotonic_ns() - self._last_tick_monotonic_ns) / NS_PER_S
        if silent_s < max(MIN_SILENCE_S, 3.0 * self._settings.period_s):
            return
        now = self.get_clock().now()
        if self.get_parameter("use_sim_time").value:
            what = (
                "no clock: use_sim_time is true and /clock has not been received"
                if now.nanoseconds == 0
                else f"clock paused at {now.nanoseconds / NS_PER_S:.3f} s (use_sim_time)"
            )
        else:
            what = "planning timer stalled"
        message = f"{what}; no planning cycle for {silent_s:.1f} s"
        self.get_logger().error(message, throttle_duration_sec=WARN_THROTTLE_S)
        status = status_msg(
            DIAGNOSTIC_NAME,
            self.get_fully_qualified_name(),
            Level.ERROR,
            message,
            {"cycle": self._cycle, "silent_s": round(silent_s, 3)},
        )
        self._diag_pub.publish(diagnostics_msg(now.to_msg(), [status]))

    def _publish_details(
        self: Any,
        result: CycleResult,
        supervision: Supervision,
        now: Any,
        latency_ms: float,
        stamps_ns: dict[str, int | None],
    ) -> None:
        stamp = now.to_msg()
        settings, road = self._settings, self._road
        a, sup = result.assessment, supervision.supervised
        planned = sup.decision  # the planner's own decision (its choice, its values)
        chosen_value = planned.value_of(sup.maneuver)
        cycle_fields = {
            "chosen": sup.maneuver.name,
            # the lanes and speed of what is published (the supervisor may have overridden)
            "target_lane": chosen_value.target_lane,
            "target_speed_mps": chosen_value.target_speed_mps,
            "planner_maneuver": planned.maneuver.name,
            "supervisor_rule": sup.rule,
            "cycle": self._cycle,
            "stamp_ns": now.nanoseconds,
            "latency_ms": round(latency_ms, 4),
            "period_s": settings.period_s,
            "overruns": self._overruns,
            "level": supervision.level.name,
            "problems": list(supervision.problems),
            "ego": ego_summary(a.ego, road),
            "mission": road.mission.kind.value,
            "objects": None if a.agents is None else len(a.agents),
            "objects_in_message": None if a.objects is None else a.objects.object_count,
            "inputs_ms": round(result.inputs_ms, 4),
            "input_stamps_ns": stamps_ns,
        }
        self._values_pub.publish(decision_to_values_msg(planned, cycle_fields))
        self._debug_pub.publish(debug_to_msg(sup, cycle_fields, self._tree_dump(result)))
        message, values = diagnostic_summary(
            result, self._cycle, latency_ms, self._overruns, settings
        )
        if supervision.problems != result.problems:
            message = "; ".join(supervision.problems)
        values.update(supervision_diagnostics(supervision))
        values.update(self._input_counters(result))
        status = status_msg(
            DIAGNOSTIC_NAME, self.get_fully_qualified_name(), supervision.level, message, values
        )
        self._diag_pub.publish(diagnostics_msg(stamp, [status]))
        if a.ego is not None:
            self._markers_pub.publish(decision_to_markers(planned, a.ego, road.frame, stamp))

    def _input_counters(self: Any, result: CycleResult) -> dict[str, Any]:
        """The input checks' counts for /diagnostics (this cycle and since startup)."""
        decoded = result.assessment.objects
        values: dict[str, Any] = {
            "objects_dropped_total": self._dropped_total,
            "out_of_order_dropped_total": self._out_of_order,
        }
        if decoded is not None:
            values["objects_in_message"] = decoded.object_count
            values["objects_dropped"] = decoded.dropped_count
            values["objects_out_of_range"] = decoded.out_of_range
            values.update({f"dropped_{r}": n for r, n in (decoded.dropped or {}).items()})
        return values

    def _tree_dump(self: Any, result: CycleResult) -> dict[str, Any] | None:
        """The tree of this cycle's plan when ``debug.dump_tree`` is on (None otherwise / no
        tree)."""
        root = getattr(self._planner, "last_root", None)
        if not self._settings.dump_tree or result.scene is None or root is None:
            return None
        return tree_to_dict(root, self._settings.tree_max_depth)

    def _log_cycle(self: Any, supervision: Supervision) -> None:
        logger = self.get_logger()
        level, problems = supervision.level, supervision.problems
        maneuver = supervision.supervised.maneuver
        degraded = level >= Level.WARN
        if level is Level.ERROR:
            logger.error(
                f"fallback {maneuver.name}: {'; '.join(problems)}",
                throttle_duration_sec=WARN_THROTTLE_S,
            )
        elif degraded:
            logger.warning(
                f"{maneuver.name}: {'; '.join(problems)}", throttle_duration_sec=WARN_THROTTLE_S
            )
        elif self._was_degraded:
            logger.info("inputs OK: planning resumed")
        self._was_degraded = degraded
        planned = supervision.supervised.decision
        if self._settings.log_decisions and not planned.fallback:
            values = " ".join(
                f"{v.maneuver.name}={v.accumulated_value:.2f}/{v.visits}"
                for v in planned.values
                if v.feasible
            )
            rule = supervision.supervised.rule
            override = (
                ""
                if maneuver is planned.maneuver
                else f" (planner: {planned.maneuver.name}; {rule}: "
                f"{supervision.supervised.reason})"
            )
            logger.info(
                f"decision {maneuver.name}{override} [{values}] "
                f"{1000.0 * planned.elapsed_s:.1f} ms, {planned.nodes} nodes"
            )


class PlannerNode(PlannerBehaviour, Node):
    """Subscribes ego odometry + tracked objects; plans on a timer from startup; publishes the
    decision. A bad parameter at startup raises :class:`ParamsError`."""

    def __init__(self, **kwargs: Any) -> None:
        Node.__init__(self, NODE_NAME, **kwargs)
        self._make_publisher = self.create_publisher
        self._declare()
        self._configure()
        self._activate()


def input_stamps_ns(result: CycleResult) -> dict[str, int | None]:
    """Header stamps [ns] of the inputs this cycle used (bag replay matches decisions to inputs
    by them)."""
    a = result.assessment
    return {
        "ego": a.ego_stamp_ns,
        "objects": None if a.objects is None else a.objects.stamp_ns,
    }


def supervision_diagnostics(supervision: Supervision) -> dict[str, Any]:
    """The supervisor's part of the /diagnostics key/values (gate gaps in m; inf = no vehicle)."""
    sup = supervision.supervised
    values: dict[str, Any] = {
        "chosen": sup.maneuver.name,
        "planner_maneuver": sup.decision.maneuver.name,
        "supervisor_rule": sup.rule,
        "supervisor_reason": sup.reason,
        "stuck": sup.stuck,
        "lane_change_active": sup.lane_change_active,
    }
    gate = gate_dict(sup.gate)
    if gate is not None:
        values.update({f"gate_{k}": ("inf" if v is None else v) for k, v in gate.items()})
    return values


def main(args: list[str] | None = None) -> int:
    """Console entry point (``planner_node``); Jazzy shutdown idiom."""
    return run_node(PlannerNode, NODE_NAME, args)


if __name__ == "__main__":
    sys.exit(main())
