"""A hostile perception stand-in (run as its own process): a burst of messages (aimed at ~1 kHz).

``python test/support/burst_publisher.py RATE_HZ DURATION_S OBJECTS`` publishes ego odometry and
object lists at ``RATE_HZ`` for ``DURATION_S`` seconds, mixing in-order stamps,
out-of-order stamps (1 s in the past), duplicate stamps and wrong frame ids (``odom``),
then prints one JSON line with what it sent. Messages are built once and only restamped,
so that the publisher itself can reach the rate in Python.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from builtin_interfaces.msg import Time

from cormcts_ros.planner import Agent, EgoState, StraightRoadFrame
from cormcts_ros.ros import topics
from msg_adapters import ego_to_odometry, encode_objects

WRONG_FRAME = "odom"
PATTERN = ("in_order", "out_of_order", "duplicate", "wrong_frame")  # cycled message by message
PAST_NS = 1_000_000_000  # [ns] out-of-order stamps lie this far in the past
DISCOVERY_WAIT_S = 15.0  # [s] longest wait for the planner's subscriptions before the burst


def _restamp(ego, objects, stamp: Time, frame_id: str) -> None:
    ego.header.stamp = stamp
    ego.header.frame_id = frame_id
    for marker in objects.markers:
        marker.header.stamp = stamp
        marker.header.frame_id = frame_id


def main(rate_hz: float, duration_s: float, n_objects: int) -> dict:
    rclpy.init()
    node = rclpy.create_node("burst_publisher")
    frame = StraightRoadFrame()
    ego = ego_to_odometry(EgoState(0.0, 0.0, 8.0), frame, Time())
    objects = encode_objects(
        [Agent(i + 1, 20.0 + 8.0 * i, 3.5 * (i % 2), 6.0) for i in range(n_objects)], frame, Time()
    )
    ego_pub = node.create_publisher(type(ego), topics.EGO_ODOMETRY_TOPIC, topics.SENSOR_QOS)
    objects_pub = node.create_publisher(type(objects), topics.OBJECTS_TOPIC, topics.SENSOR_QOS)
    # Discovery takes up to ~3 s here: wait (with a deadline) until the planner's
    # subscriptions are matched, so that the burst is not sent into the void.
    deadline = time.monotonic() + DISCOVERY_WAIT_S
    while (
        ego_pub.get_subscription_count() == 0 or objects_pub.get_subscription_count() == 0
    ) and time.monotonic() < deadline:
        time.sleep(0.01)
    counts = {k: 0 for k in PATTERN}
    period_s = 1.0 / rate_hz
    start = time.perf_counter()
    next_s = start
    last_ns = node.get_clock().now().nanoseconds
    sent = 0
    while time.perf_counter() - start < duration_s:
        kind = PATTERN[sent % len(PATTERN)]
        now_ns = node.get_clock().now().nanoseconds
        stamp_ns = {
            "in_order": now_ns,
            "out_of_order": now_ns - PAST_NS,
            "duplicate": last_ns,
            "wrong_frame": now_ns,
        }[kind]
        last_ns = stamp_ns if kind == "in_order" else last_ns
        stamp = Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
        _restamp(ego, objects, stamp, WRONG_FRAME if kind == "wrong_frame" else frame.frame_id)
        ego_pub.publish(ego)
        objects_pub.publish(objects)
        counts[kind] += 1
        sent += 1
        next_s += period_s
        delay = next_s - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    elapsed = time.perf_counter() - start
    node.destroy_node()
    rclpy.try_shutdown()
    return {"sent": sent, "elapsed_s": elapsed, "rate_hz": sent / elapsed, "counts": counts}


if __name__ == "__main__":
    print(json.dumps(main(float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]))), flush=True)
