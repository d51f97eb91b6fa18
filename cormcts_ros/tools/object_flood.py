"""A perception stand-in for load tests: ``python -m cormcts_ros.tools.object_flood --objects N``.

Publishes ego odometry (50 Hz) and one object list of ``N`` tracked objects at
``--rate-hz`` on the planner's input topics, like a city-scale tracker: a few dozen
objects on the road around the ego and the rest scattered up to kilometres away. The
list is serialized once; each cycle only its stamps are rewritten in the CDR bytes and
the bytes are published raw, so a Python process can keep 10,000 objects at 10 Hz. The
scene is static (positions do not change): this measures throughput, not driving.
"""

from __future__ import annotations

import argparse
import copy
import sys
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.qos import ReliabilityPolicy

from cormcts_ros.planner import Agent, EgoState, StraightRoadFrame
from msg_adapters import ego_to_odometry, encode_objects

EGO_RATE_HZ = 50.0  # [Hz]
NEAR_OBJECTS = 30  # objects on the road around the ego, NEAR_GAP_M apart per side
NEAR_GAP_M = 25.0  # [m] spacing of the near objects along the road (per side)
EGO_SPEED_MPS = 13.0  # [m/s] the ego's speed (open_road's limit is 50 km/h)
NEAR_SPEED_MPS = (11.0, 15.0)  # [m/s] speeds of the near objects, around the ego's
FAR_FROM_M = 600.0  # [m] the other objects lie at least this far along the road
FAR_RANGE_M = 5000.0  # [m] the other objects lie up to this far along and beside the road
LANE_WIDTH_M = 3.5  # [m]
ROAD_LANES = 2  # open_road's lanes (the scene bench_ros plans on)
SEED = 7  # the scene is the same in every run


def flood_agents(count: int, seed: int = SEED) -> list[Agent]:
    """``count`` objects: the first ones on the road near the ego, the rest far away."""
    rng = np.random.default_rng(seed)
    near = min(count, NEAR_OBJECTS)
    agents = []
    for i in range(near):  # a plausible traffic scene on both lanes, none on the ego
        ahead = i % 2 == 0
        gap_m = NEAR_GAP_M * (1 + i // 2)
        agents.append(
            Agent(
                i + 1,
                gap_m if ahead else -gap_m,
                LANE_WIDTH_M * ((i // 2) % ROAD_LANES),
                float(rng.uniform(*NEAR_SPEED_MPS)),
            )
        )
    for i in range(near, count):
        s_m = float(rng.uniform(-FAR_RANGE_M, FAR_RANGE_M))
        d_m = (
            float(rng.uniform(-FAR_RANGE_M, FAR_RANGE_M))
            if i % 2
            else float(rng.uniform(-5.0, 12.0))
        )
        if abs(s_m) < FAR_FROM_M:  # the far ones stay clear of the near scene
            s_m += np.sign(s_m or 1.0) * FAR_FROM_M
        agents.append(Agent(i + 1, s_m, d_m, float(rng.uniform(0.0, 30.0))))
    return agents


def stamp_offsets(agents: list[Agent], frame: Any) -> tuple[bytes, np.ndarray]:
    """The serialized list and the byte offsets of every marker's header stamp in it.

    The list is serialized with stamps whose every byte is 1, 2 and 3: the stamp bytes are
    where the three serializations hold exactly those (padding bytes are not zeroed by the
    serializer, so a plain difference of two serializations would also find padding).
    """
    from rclpy.serialization import serialize_message

    copies = [
        np.frombuffer(
            serialize_message(
                encode_objects(agents, frame, Time(sec=0x01010101 * k, nanosec=0x01010101 * k))
            ),
            np.uint8,
        )
        for k in (1, 2, 3)
    ]
    marks = np.flatnonzero((copies[0] == 1) & (copies[1] == 2) & (copies[2] == 3))
    starts = marks[::8]  # 4 bytes sec + 4 bytes nanosec per header
    if marks.size != 8 * (len(agents) + 1) or not np.all(
        marks.reshape(-1, 8) - starts[:, None] == np.arange(8)
    ):
        raise RuntimeError("could not locate the stamps in the serialized object list")
    return copies[0].tobytes(), starts


class FloodPublisher:
    """Publishes the ego and the restamped, pre-serialized object list."""

    def __init__(self, node: Any, count: int, rate_hz: float, reliable: bool = False) -> None:
        from nav_msgs.msg import Odometry
        from visualization_msgs.msg import MarkerArray

        from cormcts_ros.ros import topics

        self._node = node
        self._frame = StraightRoadFrame()
        self._ego = EgoState(0.0, 0.0, EGO_SPEED_MPS)
        data, self._starts = stamp_offsets(flood_agents(count), self._frame)
        self._buffer = np.frombuffer(bytearray(data), np.uint8).copy()
        self._index = (self._starts[:, None] + np.arange(8)).ravel()
        self._ego_pub = node.create_publisher(
            Odometry, topics.EGO_ODOMETRY_TOPIC, topics.SENSOR_QOS
        )
        objects_qos = copy.copy(topics.SENSOR_QOS)
        if reliable:  # large lists: lost fragments are resent (with a reliable subscriber)
            objects_qos.reliability = ReliabilityPolicy.RELIABLE
        self._objects_pub = node.create_publisher(MarkerArray, topics.OBJECTS_TOPIC, objects_qos)
        node.create_timer(1.0 / EGO_RATE_HZ, self._publish_ego)
        node.create_timer(1.0 / rate_hz, self._publish_objects)
        self.sent = 0

    def _publish_ego(self) -> None:
        stamp = self._node.get_clock().now().to_msg()
        self._ego_pub.publish(ego_to_odometry(self._ego, self._frame, stamp))

    def _publish_objects(self) -> None:
        now_ns = self._node.get_clock().now().nanoseconds
        stamp = np.array([now_ns // 1_000_000_000, now_ns % 1_000_000_000], "<u4").view(np.uint8)
        self._buffer[self._index] = np.tile(stamp, self._starts.size)
        self._objects_pub.publish(self._buffer.tobytes())
        self.sent += 1


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    parser = argparse.ArgumentParser(prog="object_flood", description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=10_000, help="objects per list")
    parser.add_argument("--rate-hz", type=float, default=10.0, help="lists per second")
    parser.add_argument(
        "--reliable", action="store_true", help="publish the object list reliable (QoS)"
    )
    args, ros_args = parser.parse_known_args(argv)
    rclpy.init(args=ros_args)
    node = rclpy.create_node("cormcts_object_flood")
    FloodPublisher(node, args.objects, args.rate_hz, args.reliable)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
