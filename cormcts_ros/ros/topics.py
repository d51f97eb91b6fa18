"""Topic names and QoS of the cormcts_ros nodes (one place, so every node and test agrees).

Names are relative (remappable with ``--ros-args -r old:=new`` and namespaced with
``-r __ns:=/vehicle``), except ``/diagnostics``, which is global by convention.

QoS per topic (see docs/ros_interface.md):

- perception inputs (ego odometry, objects): sensor-data QoS (best effort, keep last 5,
  volatile). A best-effort subscriber accepts both reliable and best-effort publishers;
  only the newest message matters.
- decisions, values and debug: reliable, keep last 10, volatile (every decision reaches every
  subscriber that keeps up; late joiners do not get old decisions); with
  ``maneuver_transient_local`` the maneuver is reliable, keep last 1, transient local.
- every topic's QoS can be overridden with ``qos_overrides.<topic>.publisher|subscription.
  <history|depth|reliability|durability>`` parameters (rclpy's QoS overriding).
- diagnostics: reliable, keep last 10 (what diagnostic aggregators expect).
- markers: reliable, keep last 1 (RViz' default is reliable; only the newest matters).
- fake perception outcome: reliable, keep last 1, transient local (a late subscriber
  still gets the latest outcome).
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

EGO_ODOMETRY_TOPIC = "ego/odometry"
OBJECTS_TOPIC = "perception/objects"
MANEUVER_TOPIC = "planner/maneuver"
VALUES_TOPIC = "planner/maneuver_values"
MARKERS_TOPIC = "planner/markers"
DEBUG_TOPIC = "planner/debug"
DIAGNOSTICS_TOPIC = "/diagnostics"
OUTCOME_TOPIC = "fake_perception/outcome"
ROAD_TOPIC = "road/lanes"  # road.source topic: the road ahead (msg_adapters.road)
GOAL_TOPIC = "goal_pose"  # road.source map without a route: RViz's "2D Goal Pose" topic

SENSOR_QOS: QoSProfile = qos_profile_sensor_data
DECISION_QOS = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# planner/maneuver with maneuver_transient_local: a late subscriber gets the last decision
LATCHED_DECISION_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
DIAGNOSTICS_QOS = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
MARKERS_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# the road: reliable, keep last 1, transient local (a late planner gets the current road)
ROAD_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# goal pose: reliable, volatile (matches RViz and latched publishers alike)
GOAL_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
OUTCOME_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
