"""The node that puts a world on the planner's topics: perception out, maneuvers in.

:class:`WorldBridgeNode` is what ``fake_perception`` (the fake world) and ``sumo_bridge``
(SUMO) have in common: it publishes the ego's odometry (``ego/odometry``) and the objects
(``perception/objects``, the MarkerArray encoding of :mod:`msg_adapters.objects`) with
sensor-data QoS, the road on ``road/lanes`` (:mod:`msg_adapters.road`; reliable, transient
local), subscribes to ``planner/maneuver``, and publishes the episode's outcome
as JSON (reliable, transient local: a late subscriber still gets it), every
``OUTCOME_PERIOD_S`` and on every change. Subclasses step their world on a timer.
"""

from __future__ import annotations

import json
from typing import Any

from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from cormcts_ros.planner import Agent, EgoState, Maneuver, Mission, Road
from cormcts_ros.planner.road import RoadFrame
from cormcts_ros.ros import topics
from msg_adapters import AdapterError, ego_to_odometry, encode_objects, maneuver_from_msg
from msg_adapters.road import encode_road

OUTCOME_PERIOD_S = 0.5  # [s] the outcome is republished this often (and on every change)
WARN_THROTTLE_S = 2.0  # [s]


class WorldBridgeNode(Node):
    """Perception publishers, the maneuver subscription and the outcome topic of a world."""

    def __init__(self, name: str, outcome_topic: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._ego_pub = self.create_publisher(
            Odometry, topics.EGO_ODOMETRY_TOPIC, topics.SENSOR_QOS
        )
        self._objects_pub = self.create_publisher(
            MarkerArray, topics.OBJECTS_TOPIC, topics.SENSOR_QOS
        )
        self._outcome_pub = self.create_publisher(String, outcome_topic, topics.OUTCOME_QOS)
        self._road_pub = self.create_publisher(MarkerArray, topics.ROAD_TOPIC, topics.ROAD_QOS)
        self.create_subscription(
            String, topics.MANEUVER_TOPIC, self._on_maneuver_msg, topics.DECISION_QOS
        )
        self.create_timer(OUTCOME_PERIOD_S, self.publish_outcome)

    def _on_maneuver_msg(self, msg: String) -> None:
        try:
            maneuver = maneuver_from_msg(msg)
        except AdapterError as exc:
            self.get_logger().warning(str(exc), throttle_duration_sec=WARN_THROTTLE_S)
            return
        self.on_maneuver(maneuver)

    def on_maneuver(self, maneuver: Maneuver) -> None:
        """A maneuver arrived on ``planner/maneuver`` (the subclass applies it)."""
        raise NotImplementedError

    def outcome_dict(self) -> dict[str, Any]:
        """The outcome payload (the subclass says what it is)."""
        raise NotImplementedError

    def publish_perception(
        self, ego: EgoState, agents: list[Agent], frame: RoadFrame, lateral_speed_mps: float
    ) -> None:
        """The ego's odometry and the objects, stamped now, in ``frame``."""
        stamp = self.get_clock().now().to_msg()
        self._ego_pub.publish(
            ego_to_odometry(ego, frame, stamp, lateral_speed_mps=lateral_speed_mps)
        )
        self._objects_pub.publish(encode_objects(agents, frame, stamp))

    def publish_road(
        self, frame: RoadFrame, road: Road, mission: Mission, s_from_m: float, s_to_m: float
    ) -> None:
        """The road between two stations on ``road/lanes`` (latched)."""
        stamp = self.get_clock().now().to_msg()
        self._road_pub.publish(encode_road(frame, road, mission, stamp, s_from_m, s_to_m))

    def publish_outcome(self) -> None:
        self._outcome_pub.publish(
            String(data=json.dumps(self.outcome_dict(), separators=(",", ":")))
        )
