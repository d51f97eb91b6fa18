"""Ego odometry: ``nav_msgs/msg/Odometry`` <-> :class:`EgoState` (road coordinates).

Convention (REP-105): ``header.frame_id`` is the world frame the road is described in
(the road frame's ``frame_id``, e.g. ``map``); ``child_frame_id`` is the vehicle body
(``base_link``); the pose is in the header frame, the twist in the body frame. The ego's
``speed_mps`` is the velocity component along the road direction.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry

from cormcts_ros.planner import EgoState, RoadFrame
from msg_adapters.errors import AdapterError
from msg_adapters.geometry import quaternion_from_yaw, wrap_angle_rad, yaw_from_quaternion

DEFAULT_CHILD_FRAME_ID = "base_link"


def odometry_to_ego(msg: Odometry, frame: RoadFrame, accel_mps2: float = 0.0) -> EgoState:
    """The ego in road coordinates; raises :class:`AdapterError` on a wrong frame or non-finite
    data."""
    if msg.header.frame_id != frame.frame_id:
        raise AdapterError(
            f"ego odometry: frame {msg.header.frame_id!r} is not the road frame {frame.frame_id!r}"
        )
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    v = msg.twist.twist.linear
    numbers = (p.x, p.y, q.x, q.y, q.z, q.w, v.x, v.y, accel_mps2)
    if not all(math.isfinite(x) for x in numbers):
        raise AdapterError("ego odometry: non-finite position, orientation or velocity")
    yaw_rad = yaw_from_quaternion(q.x, q.y, q.z, q.w)
    s_m, d_m = frame.to_road(p.x, p.y)
    heading_rad = wrap_angle_rad(yaw_rad - frame.road_heading_rad(s_m))
    speed_mps = v.x * math.cos(heading_rad) - v.y * math.sin(heading_rad)
    return EgoState(s_m, d_m, speed_mps, accel_mps2, heading_rad)


def ego_to_odometry(
    ego: EgoState,
    frame: RoadFrame,
    stamp: Time,
    lateral_speed_mps: float = 0.0,
    child_frame_id: str = DEFAULT_CHILD_FRAME_ID,
) -> Odometry:
    """Odometry of the ego (inverse of :func:`odometry_to_ego`).

    ``lateral_speed_mps`` is the road-frame d rate (e.g. during a lane change); it is
    carried in the body-frame twist so that decoding gives back ``ego.speed_mps``.
    """
    x_m, y_m, road_yaw_rad = frame.to_world(ego.s_m, ego.d_m)
    rel = ego.heading_rad
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = frame.frame_id
    msg.child_frame_id = child_frame_id
    msg.pose.pose.position.x = float(x_m)
    msg.pose.pose.position.y = float(y_m)
    qx, qy, qz, qw = quaternion_from_yaw(road_yaw_rad + rel)
    msg.pose.pose.orientation.x, msg.pose.pose.orientation.y = qx, qy
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = qz, qw
    msg.twist.twist.linear.x = float(
        ego.speed_mps * math.cos(rel) + lateral_speed_mps * math.sin(rel)
    )
    msg.twist.twist.linear.y = float(
        -ego.speed_mps * math.sin(rel) + lateral_speed_mps * math.cos(rel)
    )
    return msg
