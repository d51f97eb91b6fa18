"""RViz markers of a decision: one arrow and one label per maneuver, the chosen one highlighted.

Arrows start at the ego and point where the maneuver goes (a lane change to the
neighbouring lane's centre, keep-lane maneuvers along the lane with a length that grows
with the target speed); labels show the maneuver, its accumulated value U, its mean
U/m and its visits m. Colours: chosen = green, feasible = grey, infeasible = red.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from cormcts_ros.planner import Decision, EgoState, Maneuver, RoadFrame

DECISION_NAMESPACE = "planner"
ARROW_LENGTH_M = {  # [m] along the road, per maneuver
    Maneuver.CHANGE_LANE_LEFT: 20.0,
    Maneuver.CHANGE_LANE_RIGHT: 20.0,
    Maneuver.KEEP_LANE_ACCELERATE: 25.0,
    Maneuver.KEEP_LANE_SAME_SPEED: 18.0,
    Maneuver.KEEP_LANE_DECELERATE: 10.0,
    Maneuver.STOP: 4.0,
}
LANE_OFFSET_M = 3.5  # [m] lateral arrow offset of a lane change
LABEL_HEIGHT_M = 2.0  # [m] label text height above ground
LABEL_SPACING_M = 1.2  # [m] vertical spacing of the stacked labels
CHOSEN_RGBA = (0.1, 0.9, 0.1, 1.0)
FEASIBLE_RGBA = (0.7, 0.7, 0.7, 0.8)
INFEASIBLE_RGBA = (0.9, 0.1, 0.1, 0.5)


def _color(marker: Marker, rgba: tuple[float, float, float, float]) -> None:
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = rgba


def decision_to_markers(
    decision: Decision,
    ego: EgoState,
    frame: RoadFrame,
    stamp: Time,
    namespace: str = DECISION_NAMESPACE,
) -> MarkerArray:
    """Arrows and labels for every maneuver of ``decision``, drawn from the ego's position."""
    clear = Marker(ns=namespace, id=0, action=Marker.DELETEALL)
    clear.header.stamp, clear.header.frame_id = stamp, frame.frame_id
    markers = [clear]
    for value in decision.values:
        maneuver = value.maneuver
        chosen = maneuver == decision.maneuver
        rgba = CHOSEN_RGBA if chosen else FEASIBLE_RGBA if value.feasible else INFEASIBLE_RGBA
        start = frame.to_world(ego.s_m, ego.d_m)
        end = frame.to_world(
            ego.s_m + ARROW_LENGTH_M[maneuver], ego.d_m + LANE_OFFSET_M * maneuver.lane_offset
        )
        arrow = Marker(ns=namespace, id=1 + int(maneuver), type=Marker.ARROW, action=Marker.ADD)
        arrow.header.stamp, arrow.header.frame_id = stamp, frame.frame_id
        arrow.pose.orientation.w = 1.0
        arrow.points = [
            Point(x=float(start[0]), y=float(start[1]), z=0.5),
            Point(x=float(end[0]), y=float(end[1]), z=0.5),
        ]
        arrow.scale.x, arrow.scale.y, arrow.scale.z = (
            (0.5, 1.0, 1.0) if chosen else (0.25, 0.6, 0.6)
        )
        _color(arrow, rgba)
        label = Marker(
            ns=namespace, id=101 + int(maneuver), type=Marker.TEXT_VIEW_FACING, action=Marker.ADD
        )
        label.header.stamp, label.header.frame_id = stamp, frame.frame_id
        label.pose.position.x, label.pose.position.y = float(start[0]), float(start[1])
        label.pose.position.z = LABEL_HEIGHT_M + LABEL_SPACING_M * (
            len(decision.values) - int(maneuver)
        )
        label.pose.orientation.w = 1.0
        label.scale.z = 0.8
        label.text = (
            f"{'> ' if chosen else ''}{maneuver.name} U={value.accumulated_value:.2f} "
            f"U/m={value.mean_value:.2f} m={value.visits}"
            + ("" if value.feasible else " (infeasible)")
        )
        _color(label, rgba)
        markers += [arrow, label]
    return MarkerArray(markers=markers)
