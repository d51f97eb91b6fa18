"""The COR-MCTS planner node: cached inputs, a planning timer, decisions out.

Subscriptions only cache the newest message (and its arrival time). A timer at
``planning_rate_hz`` snapshots the cache, runs one planning cycle
(:mod:`cormcts_ros.ros.planning_cycle`: decode, check, plan once within
``core.search.time_budget_s`` of the tick, or fall back) and publishes the maneuver,
the per-maneuver values, /diagnostics and RViz markers. Every decision goes through the
core's TacticalSupervisor (:mod:`cormcts_ros.ros.cycle_supervision`: lane-change commitment, RSS
gate, hold time, hysteresis, stuck recovery; ``supervisor.*``); the supervised maneuver
is what ``planner/maneuver`` carries, and ``planner/debug`` explains it. Topics, QoS,
parameters and the fallback are documented in docs/ros_interface.md.

Run: ``planner_node`` (console script) or ``python -m cormcts_ros.ros.planner_node``, with
``--ros-args --params-file config/planner.yaml`` or ``-p name:=value``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from cormcts_ros.planner import make_planner, note_executed, warm_up
from cormcts_ros.planner.search.tree import tree_to_dict
from cormcts_ros.ros import topics
from cormcts_ros.ros.cycle_supervision import Supervision, make_supervisor, supervise
from cormcts_ros.ros.node_main import run_node
from cormcts_ros.ros.params import (
    ParamsError,
    PlanningSettings,
    RoadSettings,
    check_no_unknown_parameters,
    declare_specs,
    explicit_parameter_names,
    planner_specs,
    planning_settings_from_values,
    road_settings_from_values,
)
from cormcts_ros.ros.planning_cycle import (
    CycleResult,
    InputSnapshot,
    diagnostic_summary,
    ego_summary,
    run_cycle,
)
from msg_adapters import (
    Level,
    debug_to_msg,
    decision_to_markers,
    decision_to_values_msg,
    diagnostics_msg,
    gate_dict,
    maneuver_to_msg,
    status_msg,
)

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # the cormcts_ros package (logged at startup)
NODE_NAME = "cormcts_planner"
DIAGNOSTIC_NAME = "cormcts_ros: planner"
WARN_THROTTLE_S = 2.0  # [s] per-tick warnings are logged at most this often
NS_PER_S = 1e9  # [ns/s]


class PlannerNode(Node):
    """Subscribes ego odometry + tracked objects; plans on a timer; publishes the decision."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._specs = planner_specs()
        self._values = declare_specs(self, self._specs)
        check_no_unknown_parameters(self)
        self._road = road_settings_from_values(self._values, explicit_parameter_names(self))
        self._settings = planning_settings_from_values(self._values)
        warm_started = time.perf_counter()
        kernels = warm_up(
            self._settings.core.search.backend
        )  # compile now, not in the first cycle
        warm_up_s = time.perf_counter() - warm_started
        self._planner = make_planner(self._settings.planner_name, self._settings.core)
        self._supervisor = make_supervisor(self._settings)
        self._pending: tuple[dict[str, Any], PlanningSettings] | None = None
        self._ego: tuple[Odometry, int] | None = None
        self._objects: tuple[MarkerArray, int] | None = None
        self._cycle = 0
        self._overruns = 0
        self._was_degraded = False

        self.create_subscription(
            Odometry, topics.EGO_ODOMETRY_TOPIC, self._on_ego, topics.SENSOR_QOS
        )
        self.create_subscription(
            MarkerArray, topics.OBJECTS_TOPIC, self._on_objects, topics.SENSOR_QOS
        )
        self._maneuver_pub = self.create_publisher(
            String, topics.MANEUVER_TOPIC, topics.DECISION_QOS
        )
        self._values_pub = self.create_publisher(String, topics.VALUES_TOPIC, topics.DECISION_QOS)
        self._markers_pub = self.create_publisher(
            MarkerArray, topics.MARKERS_TOPIC, topics.MARKERS_QOS
        )
        self._debug_pub = self.create_publisher(String, topics.DEBUG_TOPIC, topics.DECISION_QOS)
        self._diag_pub = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS_TOPIC, topics.DIAGNOSTICS_QOS
        )
        self._timer = self.create_timer(self._settings.period_s, self._on_timer)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self.get_logger().info(
            f"planning with {self._settings.planner_name} at {self._settings.planning_rate_hz:g} "
            f"Hz, budget "
            f"{self._settings.core.search.node_budget} nodes / "
            f"{self._settings.core.search.time_budget_s:g} s; "
            f"road from {self._road.source}: {self._road.road.lane_count} lanes, mission "
            f"{self._road.mission.kind.value}, frame {self._road.frame.frame_id!r}; "
            f"{kernels.name} backend ready in "
            f"{warm_up_s:.1f} s; package at {PACKAGE_DIR}"
        )

    @property
    def settings(self) -> PlanningSettings:
        """The planning settings in force (changes with valid parameter updates)."""
        return self._settings

    @property
    def road_settings(self) -> RoadSettings:
        """Road, mission and frame (fixed at startup)."""
        return self._road

    # --- callbacks: cache only ----------------------------------------------------------

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_ego(self, msg: Odometry) -> None:
        self._ego = (msg, self._now_ns())

    def _on_objects(self, msg: MarkerArray) -> None:
        self._objects = (msg, self._now_ns())

    # --- parameters ---------------------------------------------------------------------

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate the update as a whole; reject with the reason, keeping the old values."""
        values = dict(self._values)
        for parameter in parameters:
            values[parameter.name] = parameter.value
        try:
            settings = planning_settings_from_values(values)
        except ParamsError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (values, settings)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, parameters: list[Parameter]) -> None:
        if self._pending is None:
            return
        values, settings = self._pending
        self._pending = None
        rate_changed = settings.planning_rate_hz != self._settings.planning_rate_hz
        supervisor_changed = (settings.supervisor, settings.core.vehicle) != (
            self._settings.supervisor,
            self._settings.core.vehicle,
        )
        self._values, self._settings = values, settings
        self._planner = make_planner(settings.planner_name, settings.core)
        if supervisor_changed:
            self._supervisor = make_supervisor(settings)  # new rules: start from a clean state
        if rate_changed:
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(settings.period_s, self._on_timer)
        self.get_logger().info(f"parameters updated: {', '.join(p.name for p in parameters)}")

    # --- the planning cycle -------------------------------------------------------------

    def _on_timer(self) -> None:
        tick_perf_s = time.perf_counter()
        tick_wall_ns = time.time_ns()
        ego, objects = self._ego, self._objects
        snapshot = InputSnapshot(
            ego[0] if ego else None,
            ego[1] if ego else None,
            objects[0] if objects else None,
            objects[1] if objects else None,
            self._now_ns(),
        )
        result = run_cycle(snapshot, self._road, self._settings, self._planner, tick_perf_s)
        supervision = supervise(
            self._supervisor, result, self._settings, snapshot.now_ns / NS_PER_S
        )
        note_executed(
            self._planner, supervision.supervised.maneuver
        )  # a kept tree must match what runs
        self._maneuver_pub.publish(maneuver_to_msg(supervision.supervised.maneuver))
        latency_ms = 1000.0 * (time.perf_counter() - tick_perf_s)
        self._cycle += 1
        if latency_ms > 1000.0 * self._settings.period_s:
            self._overruns += 1
        self._publish_details(
            result, supervision, tick_wall_ns, latency_ms, input_stamps_ns(snapshot)
        )
        self._log_cycle(result, supervision)

    def _publish_details(
        self,
        result: CycleResult,
        supervision: Supervision,
        tick_wall_ns: int,
        latency_ms: float,
        stamps_ns: dict[str, int | None],
    ) -> None:
        stamp = self.get_clock().now().to_msg()
        a, sup = result.assessment, supervision.supervised
        cycle_fields = {
            "chosen": sup.maneuver.name,
            "planner_maneuver": result.decision.maneuver.name,
            "supervisor_rule": sup.rule,
            "cycle": self._cycle,
            "stamp_ns": tick_wall_ns,
            "latency_ms": round(latency_ms, 4),
            "period_s": self._settings.period_s,
            "overruns": self._overruns,
            "level": supervision.level.name,
            "problems": list(supervision.problems),
            "ego": ego_summary(a.ego, self._road),
            "objects": None if a.agents is None else len(a.agents),
            "input_stamps_ns": stamps_ns,
        }
        self._values_pub.publish(decision_to_values_msg(result.decision, cycle_fields))
        self._debug_pub.publish(debug_to_msg(sup, cycle_fields, self._tree_dump(result)))
        message, values = diagnostic_summary(
            result, self._cycle, latency_ms, self._overruns, self._settings
        )
        if supervision.problems != result.problems:
            message = "; ".join(supervision.problems)
        values.update(supervision_diagnostics(supervision))
        status = status_msg(
            DIAGNOSTIC_NAME, self.get_fully_qualified_name(), supervision.level, message, values
        )
        self._diag_pub.publish(diagnostics_msg(stamp, [status]))
        if a.ego is not None:
            self._markers_pub.publish(
                decision_to_markers(result.decision, a.ego, self._road.frame, stamp)
            )

    def _tree_dump(self, result: CycleResult) -> dict[str, Any] | None:
        """The tree of this cycle's plan when ``debug.dump_tree`` is on (None otherwise / no
        tree)."""
        root = getattr(self._planner, "last_root", None)
        if not self._settings.dump_tree or result.scene is None or root is None:
            return None
        return tree_to_dict(root, self._settings.tree_max_depth)

    def _log_cycle(self, result: CycleResult, supervision: Supervision) -> None:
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
        if self._settings.log_decisions and not result.decision.fallback:
            values = " ".join(
                f"{v.maneuver.name}={v.accumulated_value:.2f}/{v.visits}"
                for v in result.decision.values
                if v.feasible
            )
            rule = supervision.supervised.rule
            override = (
                ""
                if maneuver is result.decision.maneuver
                else f" (planner: {result.decision.maneuver.name}; {rule}: "
                f"{supervision.supervised.reason})"
            )
            logger.info(
                f"decision {maneuver.name}{override} [{values}] "
                f"{1000.0 * result.decision.elapsed_s:.1f} ms, {result.decision.nodes} nodes"
            )


def input_stamps_ns(snapshot: InputSnapshot) -> dict[str, int | None]:
    """Header stamps [ns] of the inputs this cycle used (bag replay matches decisions to inputs by
    them)."""

    def stamp_ns(header: Any) -> int:
        return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)

    objects = snapshot.objects_msg
    return {
        "ego": None if snapshot.ego_msg is None else stamp_ns(snapshot.ego_msg.header),
        "objects": None
        if objects is None or not objects.markers
        else stamp_ns(objects.markers[0].header),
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
