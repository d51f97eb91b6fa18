"""Tracked objects: ``visualization_msgs/msg/MarkerArray`` <-> core :class:`Agent` list.

The encoding (documented in README.md and docs/ros_interface.md; this module is the only
code that knows it):

- One MarkerArray per perception cycle holds the *complete* object list at one time;
  an object that is not in it no longer exists.
- It starts with one ``DELETEALL`` marker (namespace ``objects``) that carries the
  header (stamp and frame) even when there are no objects, and makes RViz drop
  vanished boxes.
- Each object is one ``CUBE`` marker in namespace ``objects``: ``id`` = object id,
  ``header.frame_id`` = the world frame of the road (e.g. ``map``), ``pose`` = the box
  centre and heading, ``scale.x`` = length [m], ``scale.y`` = width [m],
  ``scale.z`` = height [m], and ``points[0]`` = the velocity (vx, vy, vz) [m/s] in the
  header frame (RViz ignores ``points`` for cubes, so the boxes still display).

Decoding is strict, so the planner never plans with a partial object list: a wrong
frame, a non-finite number, a missing velocity, a non-positive size or a duplicate id
rejects the whole message with :class:`AdapterError`. Markers of other namespaces, other
types and DELETE/DELETEALL markers are ignored (counted), so labels may travel along.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from cormcts_ros.planner import Agent, RoadFrame
from msg_adapters.errors import AdapterError
from msg_adapters.geometry import quaternion_from_yaw

OBJECTS_NAMESPACE = "objects"
DEFAULT_OBJECT_HEIGHT_M = 1.5  # [m] box height when encoding (the planner does not use it)
OBJECT_COLOR_RGBA = (0.2, 0.4, 1.0, 0.8)  # [-] blue boxes in RViz


@dataclass(frozen=True)
class DecodedObjects:
    """The agents of one objects message, in road coordinates."""

    agents: tuple[Agent, ...]
    frame_id: str  # "" when the message had no markers at all
    stamp: Time | None  # header stamp of the message (None when empty)
    ignored_markers: int  # markers of other namespaces / types / actions


def encode_objects(
    agents: Sequence[Agent],
    frame: RoadFrame,
    stamp: Time,
    height_m: float = DEFAULT_OBJECT_HEIGHT_M,
    namespace: str = OBJECTS_NAMESPACE,
) -> MarkerArray:
    """The MarkerArray encoding of ``agents`` (road coordinates, moving along the road)."""
    clear = Marker(ns=namespace, id=0, action=Marker.DELETEALL)
    clear.header.stamp = stamp
    clear.header.frame_id = frame.frame_id
    markers = [clear]
    for agent in agents:
        markers.append(_agent_marker(agent, frame, stamp, height_m, namespace))
    return MarkerArray(markers=markers)


def _agent_marker(
    agent: Agent, frame: RoadFrame, stamp: Time, height_m: float, namespace: str
) -> Marker:
    x_m, y_m, yaw_rad = frame.to_world(agent.s_m, agent.d_m)
    marker = Marker(ns=namespace, id=int(agent.agent_id), type=Marker.CUBE, action=Marker.ADD)
    marker.header.stamp = stamp
    marker.header.frame_id = frame.frame_id
    marker.pose.position.x, marker.pose.position.y = float(x_m), float(y_m)
    marker.pose.position.z = 0.5 * height_m
    qx, qy, qz, qw = quaternion_from_yaw(yaw_rad)
    marker.pose.orientation.x, marker.pose.orientation.y = qx, qy
    marker.pose.orientation.z, marker.pose.orientation.w = qz, qw
    marker.scale.x, marker.scale.y, marker.scale.z = (
        float(agent.length_m),
        float(agent.width_m),
        float(height_m),
    )
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = OBJECT_COLOR_RGBA
    marker.points = [
        Point(
            x=float(agent.speed_mps * math.cos(yaw_rad)),
            y=float(agent.speed_mps * math.sin(yaw_rad)),
            z=0.0,
        )
    ]
    return marker


def decode_objects(
    msg: MarkerArray, frame: RoadFrame, namespace: str = OBJECTS_NAMESPACE
) -> DecodedObjects:
    """The agents of an objects message; raises :class:`AdapterError` when it cannot be trusted.

    ``namespace`` selects the object markers; ``""`` accepts every namespace.
    """
    agents: list[Agent] = []
    seen: set[int] = set()
    ignored = 0
    frame_id = ""
    stamp: Time | None = None
    for marker in msg.markers:
        if namespace and marker.ns != namespace:
            ignored += 1
            continue
        if marker.header.frame_id != frame.frame_id:
            raise AdapterError(
                f"objects: marker {marker.id} is in frame {marker.header.frame_id!r}, "
                f"not the road frame {frame.frame_id!r}"
            )
        frame_id, stamp = marker.header.frame_id, stamp or marker.header.stamp
        if marker.action != Marker.ADD or marker.type != Marker.CUBE:
            ignored += 1
            continue
        if marker.id in seen:
            raise AdapterError(f"objects: duplicate object id {marker.id}")
        seen.add(marker.id)
        agents.append(_marker_agent(marker, frame))
    return DecodedObjects(tuple(agents), frame_id, stamp, ignored)


def _marker_agent(marker: Marker, frame: RoadFrame) -> Agent:
    p, s = marker.pose.position, marker.scale
    if not marker.points:
        raise AdapterError(f"objects: object {marker.id} has no velocity (points[0])")
    v = marker.points[0]
    if not all(math.isfinite(x) for x in (p.x, p.y, s.x, s.y, v.x, v.y)):
        raise AdapterError(f"objects: object {marker.id} has a non-finite pose, size or velocity")
    if s.x <= 0.0 or s.y <= 0.0:
        raise AdapterError(f"objects: object {marker.id} has a non-positive size {s.x} x {s.y} m")
    s_m, d_m = frame.to_road(p.x, p.y)
    heading = frame.road_heading_rad(s_m)
    speed_mps = v.x * math.cos(heading) + v.y * math.sin(heading)
    return Agent(int(marker.id), s_m, d_m, speed_mps, float(s.x), float(s.y))
