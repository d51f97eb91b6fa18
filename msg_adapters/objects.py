"""Tracked objects: ``visualization_msgs/msg/MarkerArray`` <-> core :class:`Agent` list.

The encoding (documented in docs/ros_interface.md; this module is the only code that
knows it):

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
- Road coordinates of an object (:func:`decode_objects`): ``s, d`` = the road frame's
  projection of the box centre; the velocity projected on the road direction at ``s``
  gives the speed along the road and the lateral speed (d-dot, positive to the left);
  ``heading_rad`` = the box yaw minus the road direction's yaw at ``s``, wrapped to
  [-pi, pi) (a non-finite orientation gives 0, a zero quaternion is the identity).
  :func:`encode_objects` writes the inverse, so a round trip keeps all of them.

Decoding checks every object on its own: one in another frame, without a velocity, with a
non-finite or implausible size, speed or position, with a stamp outside the accepted
window, or repeating an earlier id is dropped and counted by reason
(:data:`DROP_REASONS`); the others are used. Markers of other namespaces, other types and
DELETE/DELETEALL markers are ignored (counted), so labels may travel along. A relevance
window then keeps the nearest objects around the ego. The message may come as an rclpy
message or as its serialized CDR bytes (a ``raw`` subscription): both become the same
per-marker arrays (:class:`~msg_adapters.marker_cdr.MarkerFields`) and pass the same
vectorised checks.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from cormcts_ros.planner import Agent, RoadFrame
from cormcts_ros.planner.reference_line import wrap_angle_array_rad
from msg_adapters.errors import AdapterError
from msg_adapters.geometry import quaternion_from_yaw, yaw_from_quaternion_array
from msg_adapters.marker_cdr import MarkerFields, first_stamp_ns, parse_marker_array
from msg_adapters.stamps import ns_from_time

OBJECTS_NAMESPACE = "objects"
DEFAULT_OBJECT_HEIGHT_M = 1.5  # [m] box height when encoding (the planner does not use it)
OBJECT_COLOR_RGBA = (0.2, 0.4, 1.0, 0.8)  # [-] blue boxes in RViz

# why an object was dropped, in the order they are checked (an object counts once, first reason)
WRONG_FRAME = "wrong_frame"
NO_VELOCITY = "no_velocity"
NON_FINITE = "non_finite"
IMPLAUSIBLE_SIZE = "implausible_size"
IMPLAUSIBLE_SPEED = "implausible_speed"
IMPLAUSIBLE_POSITION = "implausible_position"
STALE_STAMP = "stale_stamp"
FUTURE_STAMP = "future_stamp"
DUPLICATE_ID = "duplicate_id"
DROP_REASONS: tuple[str, ...] = (
    WRONG_FRAME,
    NO_VELOCITY,
    NON_FINITE,
    IMPLAUSIBLE_SIZE,
    IMPLAUSIBLE_SPEED,
    IMPLAUSIBLE_POSITION,
    STALE_STAMP,
    FUTURE_STAMP,
    DUPLICATE_ID,
)


@dataclass(frozen=True)
class ObjectLimits:
    """Bounds beyond which an object is not a road user but a perception error."""

    max_length_m: float = 40.0  # [m] longer than any road train's single body
    max_width_m: float = 6.0  # [m] wider than any wide load on a public road
    max_speed_mps: float = 100.0  # [m/s] 360 km/h
    max_abs_coordinate_m: float = 1.0e7  # [m] beyond any map frame (UTM northing < 1e7 m)

    def __post_init__(self) -> None:
        for name in ("max_length_m", "max_width_m", "max_speed_mps", "max_abs_coordinate_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}: must be a positive number, got {value!r}")


@dataclass(frozen=True)
class StampWindow:
    """Accepted header stamps [ns] of objects: ``oldest_ns <= stamp <= newest_ns``."""

    oldest_ns: int
    newest_ns: int


@dataclass(frozen=True)
class RelevanceWindow:
    """The objects the planner needs: around the ego along the road, at most ``max_count``."""

    ego_s_m: float  # [m]
    ahead_m: float  # [m] farthest station ahead of the ego that is kept
    behind_m: float  # [m] farthest station behind the ego that is kept
    d_min_m: float  # [m] lateral band kept (the road's edges plus a margin)
    d_max_m: float  # [m]
    max_count: int  # nearest by |s - ego_s|


@dataclass(frozen=True)
class DecodedObjects:
    """The usable agents of one objects message, in road coordinates, and what was dropped."""

    agents: tuple[Agent, ...]
    frame_id: str  # "" when the message had no markers at all
    stamp_ns: int | None  # header stamp of the list (its first marker; None when empty)
    ignored_markers: int  # markers of other namespaces / types / actions
    object_count: int = 0  # object markers in the message (before any check)
    dropped: Mapping[str, int] | None = None  # reason -> count of dropped objects
    out_of_range: int = 0  # valid objects outside the relevance window or beyond max_count

    @property
    def dropped_count(self) -> int:
        return sum((self.dropped or {}).values())

    def dropped_summary(self) -> str:
        """``"duplicate_id: 1, wrong_frame: 2"`` (reasons in check order)."""
        counts = self.dropped or {}
        return ", ".join(f"{r}: {counts[r]}" for r in DROP_REASONS if counts.get(r))


def encode_objects(
    agents: Sequence[Agent],
    frame: RoadFrame,
    stamp: Time,
    height_m: float = DEFAULT_OBJECT_HEIGHT_M,
    namespace: str = OBJECTS_NAMESPACE,
) -> MarkerArray:
    """The MarkerArray encoding of ``agents`` (road coordinates; box yaw = road yaw plus the
    agent's heading, velocity = its speed along the road plus its lateral speed)."""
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
    x_m, y_m, road_yaw_rad = frame.to_world(agent.s_m, agent.d_m)
    marker = Marker(ns=namespace, id=int(agent.agent_id), type=Marker.CUBE, action=Marker.ADD)
    marker.header.stamp = stamp
    marker.header.frame_id = frame.frame_id
    marker.pose.position.x, marker.pose.position.y = float(x_m), float(y_m)
    marker.pose.position.z = 0.5 * height_m
    qx, qy, qz, qw = quaternion_from_yaw(road_yaw_rad + agent.heading_rad)
    marker.pose.orientation.x, marker.pose.orientation.y = qx, qy
    marker.pose.orientation.z, marker.pose.orientation.w = qz, qw
    marker.scale.x, marker.scale.y, marker.scale.z = (
        float(agent.length_m),
        float(agent.width_m),
        float(height_m),
    )
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = OBJECT_COLOR_RGBA
    cos_road, sin_road = math.cos(road_yaw_rad), math.sin(road_yaw_rad)
    marker.points = [  # along the road's tangent plus along its left normal (-sin, cos)
        Point(
            x=float(agent.speed_mps * cos_road - agent.lateral_speed_mps * sin_road),
            y=float(agent.speed_mps * sin_road + agent.lateral_speed_mps * cos_road),
            z=0.0,
        )
    ]
    return marker


def fields_from_message(msg: MarkerArray) -> MarkerFields:
    """The per-marker arrays of an rclpy MarkerArray (the same as parsing its CDR bytes)."""
    markers = msg.markers
    frames: dict[str, int] = {}
    namespaces: dict[str, int] = {}
    rows = []
    for m in markers:
        p, q, s = m.pose.position, m.pose.orientation, m.scale
        v = m.points[0] if len(m.points) else None
        rows.append(
            (
                m.id,
                m.type,
                m.action,
                p.x,
                p.y,
                p.z,
                q.x,
                q.y,
                q.z,
                q.w,
                s.x,
                s.y,
                s.z,
                math.nan if v is None else v.x,
                math.nan if v is None else v.y,
                math.nan if v is None else v.z,
                v is not None,
                ns_from_time(m.header.stamp),
                frames.setdefault(m.header.frame_id, len(frames)),
                namespaces.setdefault(m.ns, len(namespaces)),
            )
        )
    columns = list(zip(*rows)) if rows else [()] * 20

    def col(i: int, dtype: type) -> np.ndarray:
        return np.asarray(columns[i], dtype=dtype)

    return MarkerFields(
        id=col(0, np.int32),
        type=col(1, np.int32),
        action=col(2, np.int32),
        x=col(3, np.float64),
        y=col(4, np.float64),
        z=col(5, np.float64),
        qx=col(6, np.float64),
        qy=col(7, np.float64),
        qz=col(8, np.float64),
        qw=col(9, np.float64),
        length_m=col(10, np.float64),
        width_m=col(11, np.float64),
        height_m=col(12, np.float64),
        vx=col(13, np.float64),
        vy=col(14, np.float64),
        vz=col(15, np.float64),
        has_velocity=col(16, np.bool_),
        stamp_ns=col(17, np.int64),
        frame_index=col(18, np.int32),
        ns_index=col(19, np.int32),
        frames=tuple(frames),
        namespaces=tuple(namespaces),
    )


def objects_stamp_ns(msg: MarkerArray | bytes | memoryview) -> int | None:
    """The list's stamp [ns] (its first marker's header) without decoding the list; None when
    there is no marker (or the bytes are not little-endian CDR)."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        return first_stamp_ns(msg)
    markers = getattr(msg, "markers", None)
    return ns_from_time(markers[0].header.stamp) if markers else None


def marker_fields(msg: MarkerArray | bytes | memoryview) -> MarkerFields:
    """Per-marker arrays of an objects message given as a message or as serialized bytes."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        return parse_marker_array(msg)
    if not hasattr(msg, "markers"):
        raise AdapterError(f"objects: expected a MarkerArray, got {type(msg).__name__}")
    return fields_from_message(msg)


def decode_objects(
    msg: MarkerArray | bytes | memoryview,
    frame: RoadFrame,
    namespace: str = OBJECTS_NAMESPACE,
    limits: ObjectLimits = ObjectLimits(),
    stamps: StampWindow | None = None,
    relevance: RelevanceWindow | None = None,
) -> DecodedObjects:
    """The usable agents of an objects message; bad objects are dropped and counted.

    ``namespace`` selects the object markers (``""`` accepts every namespace); ``stamps``
    (optional) is the accepted stamp window of each object; ``relevance`` (optional) keeps
    only the nearest objects around the ego. Raises :class:`AdapterError` only when the
    message as a whole cannot be read.
    """
    f = marker_fields(msg)
    selected = _namespace_mask(f, namespace)
    header = np.flatnonzero(selected)
    frame_id = f.frames[f.frame_index[header[0]]] if header.size else ""
    stamp_ns = int(f.stamp_ns[header[0]]) if header.size else None
    is_object = selected & (f.action == Marker.ADD) & (f.type == Marker.CUBE)
    ignored = int(f.id.size - np.count_nonzero(is_object))
    reason = _drop_reasons(f, is_object, frame.frame_id, limits, stamps)
    valid = is_object & (reason < 0)
    index = np.flatnonzero(valid)
    s_m, d_m = frame.to_road_array(f.x[index], f.y[index])
    keep = np.arange(index.size)
    if relevance is not None:
        keep = _relevant(s_m, d_m, relevance)
    kept = index[keep]
    s_m, d_m = s_m[keep], d_m[keep]
    speed_mps, lateral_speed_mps = frame.velocity_to_road_array(s_m, f.vx[kept], f.vy[kept])
    heading_rad = _relative_heading_rad(f, kept, frame.heading_array(s_m))
    agents = tuple(
        map(
            Agent,
            f.id[kept].tolist(),
            s_m.tolist(),
            d_m.tolist(),
            speed_mps.tolist(),
            f.length_m[kept].tolist(),
            f.width_m[kept].tolist(),
            heading_rad.tolist(),
            lateral_speed_mps.tolist(),
        )
    )
    counts = Counter(DROP_REASONS[r] for r in reason[is_object & (reason >= 0)].tolist())
    return DecodedObjects(
        agents,
        frame_id,
        stamp_ns,
        ignored,
        int(np.count_nonzero(is_object)),
        dict(counts),
        int(index.size - len(keep)),
    )


def _relative_heading_rad(
    f: MarkerFields, index: np.ndarray, road_yaw_rad: np.ndarray
) -> np.ndarray:
    """Box yaws of the markers at ``index`` relative to the road's yaw there, wrapped to
    [-pi, pi); 0 (along the road) where the orientation is not finite."""
    yaw_rad = yaw_from_quaternion_array(f.qx[index], f.qy[index], f.qz[index], f.qw[index])
    with np.errstate(invalid="ignore"):
        relative_rad = wrap_angle_array_rad(yaw_rad - road_yaw_rad)
    return np.where(np.isfinite(relative_rad), relative_rad, 0.0)


def _namespace_mask(f: MarkerFields, namespace: str) -> np.ndarray:
    if not namespace:
        return np.ones(f.id.size, dtype=bool)
    if namespace not in f.namespaces:
        return np.zeros(f.id.size, dtype=bool)
    return f.ns_index == f.namespaces.index(namespace)


def _drop_reasons(
    f: MarkerFields,
    is_object: np.ndarray,
    frame_id: str,
    limits: ObjectLimits,
    stamps: StampWindow | None,
) -> np.ndarray:
    """Index into DROP_REASONS of each marker's first failed check (-1: passes them all)."""
    good_frame = f.frames.index(frame_id) if frame_id in f.frames else -1
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.isfinite(np.stack([f.x, f.y, f.length_m, f.width_m, f.vx, f.vy])).all(axis=0)
        speed = np.hypot(f.vx, f.vy)
        failed = [
            f.frame_index != good_frame,
            ~f.has_velocity,
            ~finite,
            (f.length_m <= 0.0)
            | (f.width_m <= 0.0)
            | (f.length_m > limits.max_length_m)
            | (f.width_m > limits.max_width_m),
            speed > limits.max_speed_mps,
            (np.abs(f.x) > limits.max_abs_coordinate_m)
            | (np.abs(f.y) > limits.max_abs_coordinate_m),
            np.zeros(f.id.size, bool) if stamps is None else f.stamp_ns < stamps.oldest_ns,
            np.zeros(f.id.size, bool) if stamps is None else f.stamp_ns > stamps.newest_ns,
        ]
    reason = np.full(f.id.size, -1, dtype=np.int64)
    for code in range(len(failed) - 1, -1, -1):  # the first failed check wins
        reason[failed[code]] = code
    reason[~is_object] = -1
    reason[_later_duplicates(f.id, is_object & (reason < 0))] = DROP_REASONS.index(DUPLICATE_ID)
    return reason


def _later_duplicates(ids: np.ndarray, candidate: np.ndarray) -> np.ndarray:
    """Mask of candidates whose id already appeared on an earlier candidate."""
    index = np.flatnonzero(candidate)
    _, first = np.unique(ids[index], return_index=True)
    duplicate = np.zeros(ids.size, dtype=bool)
    duplicate[index] = True
    duplicate[index[first]] = False
    return duplicate


def _relevant(s_m: np.ndarray, d_m: np.ndarray, window: RelevanceWindow) -> np.ndarray:
    """Indices of the kept objects: inside the window, nearest first, at most max_count."""
    ds_m = s_m - window.ego_s_m
    inside = (
        (ds_m <= window.ahead_m)
        & (ds_m >= -window.behind_m)
        & (d_m >= window.d_min_m)
        & (d_m <= window.d_max_m)
    )
    index = np.flatnonzero(inside)
    if index.size > window.max_count:
        nearest = np.argsort(np.abs(ds_m[index]), kind="stable")[: window.max_count]
        index = np.sort(index[nearest])
    return index
