"""An in-process planner node with a feeder of ego/objects and a recorder, on one executor.

The feeder publishes on the real topics every 50 ms; tests spoil what it sends
(``corrupt`` for the odometry, ``corrupt_objects`` for the object list, ``stamp_ns`` for
the stamps) and wait for the planner's reaction by condition.
"""

from __future__ import annotations

from typing import Any, Callable

from cormcts_ros.planner import Agent, EgoState, StraightRoadFrame
from msg_adapters import Level, ego_to_odometry, encode_objects, time_from_ns
from support.ros import make_recorder, spin_until

# ROS args of the in-process tests: lane_end at 10 Hz, 50 ms deadline, stale after 0.3 s
FAST = [
    "-p",
    "scenario:=lane_end",
    "-p",
    "planning_rate_hz:=10.0",
    "-p",
    "core.search.time_budget_s:=0.05",
    "-p",
    "stale_timeout_s:=0.3",
    "-p",
    "log_decisions:=false",
]
WAIT_S = 20.0  # [s] deadline for conditions inside one process (generous on a loaded machine)
FEED_PERIOD_S = 0.05  # [s]
FRAME = StraightRoadFrame()


def make_planner_node(context: Any, lifecycle: bool = False) -> Any:
    if lifecycle:
        from cormcts_ros.ros.planner_lifecycle_node import PlannerLifecycleNode

        return PlannerLifecycleNode(context=context)
    from cormcts_ros.ros.planner_node import PlannerNode

    return PlannerNode(context=context)


class Harness:
    """Planner node + a feeder of ego/objects + a recorder, spun by one executor."""

    def __init__(self, context: Any, lifecycle: bool = False) -> None:
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from visualization_msgs.msg import MarkerArray

        from cormcts_ros.ros import topics

        self.planner = make_planner_node(context, lifecycle)
        self.feeder = Node("test_feeder", context=context)
        self.recorder = make_recorder(context)
        self.ego_pub = self.feeder.create_publisher(
            Odometry, topics.EGO_ODOMETRY_TOPIC, topics.SENSOR_QOS
        )
        self.objects_pub = self.feeder.create_publisher(
            MarkerArray, topics.OBJECTS_TOPIC, topics.SENSOR_QOS
        )
        self.ego = EgoState(0.0, 0.0, 20.0 / 3.6)
        self.agents = [Agent(1, 30.0, 0.0, 20.0 / 3.6)]
        self.feeding = True
        self.corrupt: Any = None  # a function that spoils the ego message
        self.corrupt_objects: Any = None  # a function that spoils the object list
        # the stamp [ns] of what is fed (default: the feeder's clock now)
        self.stamp_ns: Callable[[], int] | None = None
        self.feeder.create_timer(FEED_PERIOD_S, self._feed)
        self.executor = SingleThreadedExecutor(context=context)
        for node in (self.planner, self.feeder, self.recorder):
            self.executor.add_node(node)

    def _feed(self) -> None:
        if not self.feeding:
            return
        if self.stamp_ns is None:
            stamp = self.feeder.get_clock().now().to_msg()
        else:
            stamp = time_from_ns(self.stamp_ns())
        ego = ego_to_odometry(self.ego, FRAME, stamp)
        if self.corrupt is not None:
            self.corrupt(ego)
        self.ego_pub.publish(ego)
        objects = encode_objects(self.agents, FRAME, stamp)
        if self.corrupt_objects is not None:
            self.corrupt_objects(objects)
        self.objects_pub.publish(objects)

    def wait_for(self, predicate: Any, timeout_s: float = WAIT_S) -> bool:
        return spin_until(self.executor, predicate, timeout_s)

    def last_values(self) -> dict[str, Any]:
        return self.recorder.values[-1][1]

    def wait_level(self, level: Level, count: int = 2) -> list[dict[str, Any]]:
        """Wait for ``count`` consecutive decisions at ``level``; returns them."""
        start = len(self.recorder.values)

        def done() -> bool:
            tail = [v for _, v in self.recorder.values[start:]]
            return len(tail) >= count and all(v["level"] == level.name for v in tail[-count:])

        assert self.wait_for(done), (
            f"no {count} decisions at {level.name}; last: {self.recorder.values[-1:]}"
        )
        return [v for _, v in self.recorder.values[-count:]]

    def last_status(self) -> Any:
        return self.recorder.diagnostics[-1].status[0]

    def close(self) -> None:
        self.executor.shutdown()
        for node in (self.planner, self.feeder, self.recorder):
            node.destroy_node()
