"""Pure conversions between ROS messages (common_interfaces only) and cormcts_ros core types.

This package is the only place that knows the wire encodings (see docs/ros_interface.md):

- ego: ``nav_msgs/Odometry`` <-> :class:`~cormcts_ros.planner.EgoState`
  (:func:`odometry_to_ego`, :func:`ego_to_odometry`);
- tracked objects: ``visualization_msgs/MarkerArray`` of CUBE markers, heading in the
  orientation, velocity (lateral motion included) in ``points[0]`` <->
  :class:`~cormcts_ros.planner.Agent` (:func:`encode_objects`,
  :func:`decode_objects`; the serialized form parsed by :mod:`msg_adapters.marker_cdr`);
- the road: ``visualization_msgs/MarkerArray`` of a reference line with a JSON road and
  mission <-> reference-line frame, Road, Mission (:func:`encode_road`, :func:`decode_road`);
- decisions: ``std_msgs/String`` maneuver name and a JSON values message
  (:func:`maneuver_to_msg`, :func:`maneuver_from_msg`, :func:`decision_to_values_msg`,
  :func:`values_from_msg`); RViz markers (:func:`decision_to_markers`);
- debug: the ``planner/debug`` JSON (:func:`debug_to_msg`, :func:`debug_from_msg`);
- diagnostics: :func:`status_msg`, :func:`diagnostics_msg`, :func:`status_values`.

No function here spins a node or imports rclpy; every one is unit-tested on messages.
Malformed input raises :class:`AdapterError`, never anything else.
"""

from msg_adapters.debug import DEBUG_SCHEMA, debug_dict, debug_from_msg, debug_to_msg, gate_dict
from msg_adapters.decision import (
    MANEUVER_NAMES,
    VALUES_SCHEMA,
    decision_to_values_dict,
    decision_to_values_msg,
    maneuver_from_msg,
    maneuver_to_msg,
    values_from_msg,
)
from msg_adapters.diagnostics import (
    Level,
    diagnostics_msg,
    status_level,
    status_msg,
    status_values,
)
from msg_adapters.ego import DEFAULT_CHILD_FRAME_ID, ego_to_odometry, odometry_to_ego
from msg_adapters.errors import AdapterError
from msg_adapters.markers import decision_to_markers
from msg_adapters.objects import OBJECTS_NAMESPACE, DecodedObjects, decode_objects, encode_objects
from msg_adapters.road import ROAD_SCHEMA, DecodedRoad, decode_road, encode_road
from msg_adapters.stamps import ns_from_time, time_from_ns

__all__ = [
    "AdapterError",
    "DEBUG_SCHEMA",
    "DEFAULT_CHILD_FRAME_ID",
    "DecodedObjects",
    "DecodedRoad",
    "Level",
    "MANEUVER_NAMES",
    "OBJECTS_NAMESPACE",
    "ROAD_SCHEMA",
    "VALUES_SCHEMA",
    "debug_dict",
    "debug_from_msg",
    "debug_to_msg",
    "decision_to_markers",
    "decision_to_values_dict",
    "decision_to_values_msg",
    "decode_objects",
    "decode_road",
    "diagnostics_msg",
    "ego_to_odometry",
    "encode_objects",
    "encode_road",
    "gate_dict",
    "maneuver_from_msg",
    "maneuver_to_msg",
    "ns_from_time",
    "odometry_to_ego",
    "status_level",
    "status_msg",
    "status_values",
    "time_from_ns",
    "values_from_msg",
]
