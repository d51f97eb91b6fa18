"""The COR-MCTS planner node: cached inputs, a planning timer, decisions out.

Subscriptions only cache the newest message (and its arrival time). A timer at
``planning_rate_hz`` snapshots the cache, runs one planning cycle
(:mod:`cormcts_ros.planning_cycle`: decode, check, plan once within
``core.search.time_budget_s`` of the tick, or fall back) and publishes the maneuver,
the per-maneuver values, /diagnostics and RViz markers. Topics, QoS, parameters and the
fallback are documented in docs/ros_interface.md.

Run: ``planner_node`` (console script) or ``python -m cormcts_ros.planner_node``, with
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

from cormcts_ros.planner import make_planner
from msg_adapters import (
    Level,
    decision_to_markers,
    decision_to_values_msg,
    diagnostics_msg,
    maneuver_to_msg,
    status_msg,
)

from . import ros_topics as topics
from .node_main import run_node
from .planning_cycle import CycleResult, InputSnapshot, diagnostic_summary, ego_summary, run_cycle
from .ros_params import (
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

PACKAGE_DIR = Path(__file__).resolve().parent
NODE_NAME = "cormcts_planner"
DIAGNOSTIC_NAME = "cormcts_ros: planner"
WARN_THROTTLE_S = 2.0  # [s] per-tick warnings are logged at most this often


class PlannerNode(Node):
    """Subscribes ego odometry + tracked objects; plans on a timer; publishes the decision."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._specs = planner_specs()
        self._values = declare_specs(self, self._specs)
        check_no_unknown_parameters(self)
        self._road = road_settings_from_values(self._values, explicit_parameter_names(self))
        self._settings = planning_settings_from_values(self._values)
        self._planner = make_planner(self._settings.planner_name, self._settings.core)
        self._pending: tuple[dict[str, Any], PlanningSettings] | None = None
        self._ego: tuple[Odometry, int] | None = None
        self._objects: tuple[MarkerArray, int] | None = None
        self._cycle = 0
        self._overruns = 0
        self._was_degraded = False

        self.create_subscription(Odometry, topics.EGO_ODOMETRY_TOPIC, self._on_ego, topics.SENSOR_QOS)
        self.create_subscription(MarkerArray, topics.OBJECTS_TOPIC, self._on_objects, topics.SENSOR_QOS)
        self._maneuver_pub = self.create_publisher(String, topics.MANEUVER_TOPIC, topics.DECISION_QOS)
        self._values_pub = self.create_publisher(String, topics.VALUES_TOPIC, topics.DECISION_QOS)
        self._markers_pub = self.create_publisher(MarkerArray, topics.MARKERS_TOPIC, topics.MARKERS_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS_TOPIC, topics.DIAGNOSTICS_QOS)
        self._timer = self.create_timer(self._settings.period_s, self._on_timer)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self.get_logger().info(
            f"planning with {self._settings.planner_name} at {self._settings.planning_rate_hz:g} Hz, budget "
            f"{self._settings.core.search.node_budget} nodes / {self._settings.core.search.time_budget_s:g} s; "
            f"road from {self._road.source}: {self._road.road.lane_count} lanes, mission "
            f"{self._road.mission.kind.value}, frame {self._road.frame.frame_id!r}; package at {PACKAGE_DIR}")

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
        self._values, self._settings = values, settings
        self._planner = make_planner(settings.planner_name, settings.core)
        if rate_changed:
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(settings.period_s, self._on_timer)
        self.get_logger().info(f"parameters updated: {', '.join(p.name for p in parameters)}")

    # --- the planning cycle -------------------------------------------------------------

    def _on_timer(self) -> None:
        tick_perf_s = time.perf_counter()
        tick_wall_ns = time.time_ns()
        ego, objects = self._ego, self._objects
        snapshot = InputSnapshot(ego[0] if ego else None, ego[1] if ego else None,
                                 objects[0] if objects else None, objects[1] if objects else None, self._now_ns())
        result = run_cycle(snapshot, self._road, self._settings, self._planner, tick_perf_s)
        self._maneuver_pub.publish(maneuver_to_msg(result.decision.maneuver))
        latency_ms = 1000.0 * (time.perf_counter() - tick_perf_s)
        self._cycle += 1
        if latency_ms > 1000.0 * self._settings.period_s:
            self._overruns += 1
        self._publish_details(result, tick_wall_ns, latency_ms)
        self._log_cycle(result)

    def _publish_details(self, result: CycleResult, tick_wall_ns: int, latency_ms: float) -> None:
        stamp = self.get_clock().now().to_msg()
        a = result.assessment
        cycle_fields = {
            "cycle": self._cycle, "stamp_ns": tick_wall_ns, "latency_ms": round(latency_ms, 4),
            "period_s": self._settings.period_s, "overruns": self._overruns, "level": result.level.name,
            "problems": list(result.problems), "ego": ego_summary(a.ego, self._road),
            "objects": None if a.agents is None else len(a.agents),
        }
        self._values_pub.publish(decision_to_values_msg(result.decision, cycle_fields))
        message, values = diagnostic_summary(result, self._cycle, latency_ms, self._overruns, self._settings)
        status = status_msg(DIAGNOSTIC_NAME, self.get_fully_qualified_name(), result.level, message, values)
        self._diag_pub.publish(diagnostics_msg(stamp, [status]))
        if a.ego is not None:
            self._markers_pub.publish(decision_to_markers(result.decision, a.ego, self._road.frame, stamp))

    def _log_cycle(self, result: CycleResult) -> None:
        logger = self.get_logger()
        degraded = result.level >= Level.WARN
        if result.level is Level.ERROR:
            logger.error(f"fallback {result.decision.maneuver.name}: {'; '.join(result.problems)}",
                         throttle_duration_sec=WARN_THROTTLE_S)
        elif degraded:
            logger.warning(f"{result.decision.maneuver.name}: {'; '.join(result.problems)}",
                           throttle_duration_sec=WARN_THROTTLE_S)
        elif self._was_degraded:
            logger.info("inputs OK: planning resumed")
        self._was_degraded = degraded
        if self._settings.log_decisions and not result.decision.fallback:
            values = " ".join(f"{v.maneuver.name}={v.accumulated_value:.2f}/{v.visits}"
                              for v in result.decision.values if v.feasible)
            logger.info(f"decision {result.decision.maneuver.name} [{values}] "
                        f"{1000.0 * result.decision.elapsed_s:.1f} ms, {result.decision.nodes} nodes")


def main(args: list[str] | None = None) -> int:
    """Console entry point (``planner_node``); Jazzy shutdown idiom."""
    return run_node(PlannerNode, NODE_NAME, args)


if __name__ == "__main__":
    sys.exit(main())
