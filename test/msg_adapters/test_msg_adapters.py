"""msg_adapters: round trips, frames, non-finite input, empty arrays, unknown ids and names."""

from __future__ import annotations

import json
import math

import pytest
from geometry_msgs.msg import Point
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from cormcts_ros.planner import (
    Agent,
    Decision,
    EgoState,
    Maneuver,
    ManeuverValue,
    PlannerConfig,
    ReferenceLineFrame,
    Scene,
    StraightRoadFrame,
    make_planner,
)
from cormcts_ros.planner.road_geometry import Placement, arc_line
from cormcts_ros.worlds.scenario import load_scenario
from msg_adapters import (
    MANEUVER_NAMES,
    AdapterError,
    Level,
    decision_to_markers,
    decision_to_values_msg,
    decode_objects,
    diagnostics_msg,
    ego_to_odometry,
    encode_objects,
    maneuver_from_msg,
    maneuver_to_msg,
    ns_from_time,
    odometry_to_ego,
    status_level,
    status_msg,
    status_values,
    time_from_ns,
    values_from_msg,
)
from msg_adapters.objects import RelevanceWindow, StampWindow, objects_stamp_ns

FRAME = StraightRoadFrame(origin_x_m=100.0, origin_y_m=-20.0, heading_rad=0.7, frame_id="map")
STAMP = time_from_ns(1_234_567_890_123)
finite = st.floats(min_value=-500.0, max_value=500.0, allow_nan=False)


def _decision() -> Decision:
    instance = load_scenario("lane_end").nominal()
    scene = Scene.build(instance.ego_state(), instance.agents(), instance.road, instance.mission)
    return make_planner("cor_mcts", PlannerConfig()).plan(scene)


# --- stamps -----------------------------------------------------------------------------


def test_stamp_round_trip() -> None:
    assert ns_from_time(time_from_ns(1_700_000_000_123_456_789)) == 1_700_000_000_123_456_789


# --- ego --------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    s=finite,
    d=st.floats(-10, 10),
    v=st.floats(0, 60),
    heading=st.floats(-0.5, 0.5),
    lat=st.floats(-3, 3),
)
def test_ego_round_trip(s: float, d: float, v: float, heading: float, lat: float) -> None:
    ego = EgoState(s, d, v, 0.0, heading)
    back = odometry_to_ego(ego_to_odometry(ego, FRAME, STAMP, lateral_speed_mps=lat), FRAME)
    assert back.s_m == pytest.approx(s, abs=1e-6)
    assert back.d_m == pytest.approx(d, abs=1e-6)
    assert back.speed_mps == pytest.approx(v, abs=1e-6)
    assert back.heading_rad == pytest.approx(heading, abs=1e-9)


def test_ego_odometry_is_in_the_road_frame() -> None:
    msg = ego_to_odometry(EgoState(10.0, 0.0, 5.0), FRAME, STAMP)
    assert msg.header.frame_id == "map" and msg.child_frame_id == "base_link"
    assert msg.pose.pose.position.x == pytest.approx(100.0 + 10.0 * math.cos(0.7))
    assert msg.pose.pose.position.y == pytest.approx(-20.0 + 10.0 * math.sin(0.7))
    assert msg.twist.twist.linear.x == pytest.approx(5.0)  # body frame: straight ahead
    assert ns_from_time(msg.header.stamp) == ns_from_time(STAMP)


def test_ego_wrong_frame_rejected() -> None:
    msg = ego_to_odometry(EgoState(10.0, 0.0, 5.0), FRAME, STAMP)
    msg.header.frame_id = "odom"
    with pytest.raises(AdapterError, match="frame 'odom'"):
        odometry_to_ego(msg, FRAME)


@pytest.mark.parametrize("field", ["x", "y", "vx", "qz"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_ego_non_finite_rejected(field: str, bad: float) -> None:
    msg = ego_to_odometry(EgoState(10.0, 0.0, 5.0), FRAME, STAMP)
    target = {
        "x": (msg.pose.pose.position, "x"),
        "y": (msg.pose.pose.position, "y"),
        "vx": (msg.twist.twist.linear, "x"),
        "qz": (msg.pose.pose.orientation, "z"),
    }[field]
    setattr(target[0], target[1], bad)
    with pytest.raises(AdapterError, match="non-finite"):
        odometry_to_ego(msg, FRAME)


# --- objects ----------------------------------------------------------------------------

agent_st = st.builds(
    Agent,
    agent_id=st.integers(0, 2**31 - 1),
    s_m=finite,
    d_m=st.floats(-10, 10),
    speed_mps=st.floats(-5, 60),
    length_m=st.floats(0.5, 20),
    width_m=st.floats(0.5, 4),
)


def _both_forms(msg: MarkerArray) -> list[MarkerArray | bytes]:
    """The message as rclpy hands it to a normal and to a raw subscription."""
    return [msg, serialize_message(msg)]


@settings(max_examples=60, deadline=None)
@given(agents=st.lists(agent_st, max_size=25, unique_by=lambda a: a.agent_id))
def test_objects_round_trip(agents: list[Agent]) -> None:
    for form in _both_forms(encode_objects(agents, FRAME, STAMP)):
        decoded = decode_objects(form, FRAME)
        assert [a.agent_id for a in decoded.agents] == [a.agent_id for a in agents]
        for got, want in zip(decoded.agents, agents):
            assert got.s_m == pytest.approx(want.s_m, abs=1e-6)
            assert got.d_m == pytest.approx(want.d_m, abs=1e-6)
            assert got.speed_mps == pytest.approx(want.speed_mps, abs=1e-6)
            assert (got.length_m, got.width_m) == pytest.approx((want.length_m, want.width_m))
        assert decoded.frame_id == "map" and decoded.stamp_ns == ns_from_time(STAMP)
        assert decoded.dropped_count == 0 and decoded.object_count == len(agents)
        assert objects_stamp_ns(form) == ns_from_time(STAMP)


def test_objects_encoding_is_cubes_with_velocity_in_points() -> None:
    msg = encode_objects([Agent(7, 30.0, 0.0, 5.0, 4.5, 1.8)], StraightRoadFrame(), STAMP)
    clear, cube = msg.markers
    assert clear.action == Marker.DELETEALL and clear.header.frame_id == "map"
    assert cube.type == Marker.CUBE and cube.ns == "objects" and cube.id == 7
    assert (cube.pose.position.x, cube.scale.x, cube.scale.y) == (30.0, 4.5, 1.8)
    assert (cube.points[0].x, cube.points[0].y) == pytest.approx((5.0, 0.0))


CURVED_FRAME = ReferenceLineFrame(  # bends left at R = 120 m from a road pointing near -x
    arc_line(
        120.0,
        Placement(
            origin_x_m=100.0, origin_y_m=-20.0, heading_rad=3.0, start_s_m=-50.0, length_m=400.0
        ),
    )
)
moving_agent_st = st.builds(
    Agent,
    agent_id=st.integers(0, 2**31 - 1),
    s_m=st.floats(-20.0, 300.0),
    d_m=st.floats(-5.0, 10.0),
    speed_mps=st.floats(-5.0, 60.0),
    heading_rad=st.floats(-1.2, 1.2),
    lateral_speed_mps=st.floats(-4.0, 4.0),
)


@pytest.mark.parametrize("frame", [FRAME, CURVED_FRAME], ids=["straight", "curved"])
@settings(max_examples=40, deadline=None)
@given(agents=st.lists(moving_agent_st, max_size=12, unique_by=lambda a: a.agent_id))
def test_objects_heading_and_lateral_speed_round_trip(
    frame: StraightRoadFrame | ReferenceLineFrame, agents: list[Agent]
) -> None:
    message, raw = _both_forms(encode_objects(agents, frame, STAMP))
    from_message = decode_objects(message, frame).agents
    assert decode_objects(raw, frame).agents == from_message  # the CDR path agrees exactly
    assert len(from_message) == len(agents)
    for got, want in zip(from_message, agents):
        assert got.heading_rad == pytest.approx(want.heading_rad, abs=1e-6)
        assert got.lateral_speed_mps == pytest.approx(want.lateral_speed_mps, abs=1e-6)
        assert got.speed_mps == pytest.approx(want.speed_mps, abs=1e-6)


def _moving_cube(yaw_rad: float, vx_mps: float, vy_mps: float) -> MarkerArray:
    """One object at the origin with box yaw ``yaw_rad`` and velocity (vx, vy)."""
    cube = Marker(ns="objects", id=5, type=Marker.CUBE, action=Marker.ADD)
    cube.header.frame_id = "map"
    cube.header.stamp = STAMP
    cube.pose.orientation.z, cube.pose.orientation.w = math.sin(yaw_rad / 2), math.cos(yaw_rad / 2)
    cube.scale.x, cube.scale.y, cube.scale.z = 4.5, 1.8, 1.5
    cube.points = [Point(x=vx_mps, y=vy_mps, z=0.0)]
    return MarkerArray(markers=[cube])


@pytest.mark.parametrize(
    "road_yaw_rad, box_yaw_rad, velocity, heading_rad, speed_mps, lateral_mps",
    [
        (math.pi / 2, math.pi / 2 + 0.05, (-1.0, 20.0), 0.05, 20.0, 1.0),  # road along +y
        (math.pi, -math.pi + 0.1, (-20.0, -1.0), 0.1, 20.0, 1.0),  # along -x: wraps
        (0.0, -0.2, (15.0, -2.0), -0.2, 15.0, -2.0),  # drifting right
    ],
)
def test_objects_heading_is_the_box_yaw_relative_to_the_road_and_lateral_speed_is_d_dot(
    road_yaw_rad: float,
    box_yaw_rad: float,
    velocity: tuple[float, float],
    heading_rad: float,
    speed_mps: float,
    lateral_mps: float,
) -> None:
    frame = StraightRoadFrame(heading_rad=road_yaw_rad)
    for form in _both_forms(_moving_cube(box_yaw_rad, *velocity)):
        (agent,) = decode_objects(form, frame).agents
        assert agent.heading_rad == pytest.approx(heading_rad, abs=1e-12)
        assert agent.speed_mps == pytest.approx(speed_mps, abs=1e-12)
        assert agent.lateral_speed_mps == pytest.approx(lateral_mps, abs=1e-12)


def test_objects_without_a_usable_orientation_keep_heading_zero_and_are_kept() -> None:
    nan_yaw = _moving_cube(0.3, 10.0, 0.0)
    nan_yaw.markers[0].pose.orientation.z = math.nan
    zero = _moving_cube(0.3, 10.0, 0.0)
    zero.markers[0].pose.orientation.z = zero.markers[0].pose.orientation.w = 0.0
    frame = StraightRoadFrame(heading_rad=0.4)
    for form in _both_forms(nan_yaw):
        (agent,) = decode_objects(form, frame).agents
        assert agent.heading_rad == 0.0  # unknown: along the road
    for form in _both_forms(zero):
        (agent,) = decode_objects(form, frame).agents
        assert agent.heading_rad == pytest.approx(-0.4)  # the identity, as RViz reads it


def test_objects_encoding_carries_heading_and_lateral_speed() -> None:
    msg = encode_objects(
        [Agent(7, 30.0, 0.0, 5.0, 4.5, 1.8, 0.1, 1.0)], StraightRoadFrame(), STAMP
    )
    cube = msg.markers[1]
    q = cube.pose.orientation
    assert 2.0 * math.atan2(q.z, q.w) == pytest.approx(0.1)
    assert (cube.points[0].x, cube.points[0].y) == pytest.approx((5.0, 1.0))


def test_objects_empty_list_and_empty_message() -> None:
    for form in _both_forms(encode_objects([], FRAME, STAMP)):
        decoded = decode_objects(form, FRAME)
        assert decoded.agents == () and decoded.frame_id == "map"
    for form in _both_forms(MarkerArray()):
        empty = decode_objects(form, FRAME)
        assert empty.agents == () and empty.stamp_ns is None and objects_stamp_ns(form) is None


GOOD = [Agent(1, 30.0, 0.0, 5.0), Agent(2, 60.0, 3.5, 5.0), Agent(3, 90.0, 0.0, 8.0)]


def _spoil(marker: Marker, fault: str) -> str:
    """Make one object marker bad in the way ``fault`` names; returns the expected reason."""
    position, scale, velocity = marker.pose.position, marker.scale, marker.points[0]
    if fault == "frame":
        marker.header.frame_id = "odom"
        return "wrong_frame"
    if fault == "no_velocity":
        marker.points = []
        return "no_velocity"
    if fault.startswith("nan_") or fault.startswith("inf_"):
        target = {"position": position, "scale": scale, "velocity": velocity}[fault[4:]]
        target.x = math.nan if fault.startswith("nan") else math.inf
        return "non_finite"
    if fault in ("zero_width", "huge_size"):
        scale.x, scale.y = (4.5, 0.0) if fault == "zero_width" else (1e6, 1e6)
        return "implausible_size"
    if fault == "huge_speed":
        velocity.x = 1e6
        return "implausible_speed"
    if fault == "far_away":
        position.x = 1e300
        return "implausible_position"
    raise ValueError(fault)


FAULTS = [
    "frame",
    "no_velocity",
    "nan_position",
    "inf_scale",
    "nan_velocity",
    "zero_width",
    "huge_size",
    "huge_speed",
    "far_away",
]


@pytest.mark.parametrize("fault", FAULTS)
def test_one_bad_object_is_dropped_and_the_others_are_kept(fault: str) -> None:
    msg = encode_objects(GOOD, FRAME, STAMP)
    reason = _spoil(msg.markers[2], fault)  # object 2
    for form in _both_forms(msg):
        decoded = decode_objects(form, FRAME)
        assert [a.agent_id for a in decoded.agents] == [1, 3]
        assert decoded.dropped == {reason: 1} and decoded.object_count == 3
        assert reason in decoded.dropped_summary()


def test_duplicate_ids_keep_the_first_and_count_the_rest() -> None:
    agents = [Agent(4, 30.0, 0.0, 5.0), Agent(4, 50.0, 0.0, 5.0), Agent(5, 70.0, 0.0, 5.0)]
    for form in _both_forms(encode_objects(agents + [Agent(4, 90.0, 0.0, 5.0)], FRAME, STAMP)):
        decoded = decode_objects(form, FRAME)
        assert [(a.agent_id, a.s_m) for a in decoded.agents] == [
            (4, pytest.approx(30.0)),
            (5, pytest.approx(70.0)),
        ]
        assert decoded.dropped == {"duplicate_id": 2}


def test_a_bad_duplicate_does_not_hide_its_good_twin() -> None:
    msg = encode_objects([Agent(4, 30.0, 0.0, 5.0), Agent(4, 50.0, 0.0, 5.0)], FRAME, STAMP)
    _spoil(msg.markers[1], "nan_position")  # the first copy is bad: the second one is used
    decoded = decode_objects(msg, FRAME)
    assert [a.s_m for a in decoded.agents] == [pytest.approx(50.0)]
    assert decoded.dropped == {"non_finite": 1}


def test_objects_outside_the_stamp_window_are_dropped() -> None:
    msg = encode_objects(GOOD, FRAME, STAMP)
    now_ns = ns_from_time(STAMP)
    msg.markers[1].header.stamp = time_from_ns(now_ns - 3_000_000_000)  # object 1: 3 s old
    msg.markers[3].header.stamp = time_from_ns(now_ns + 3_000_000_000)  # object 3: 3 s ahead
    window = StampWindow(now_ns - 500_000_000, now_ns + 200_000_000)
    for form in _both_forms(msg):
        decoded = decode_objects(form, FRAME, stamps=window)
        assert [a.agent_id for a in decoded.agents] == [2]
        assert decoded.dropped == {"stale_stamp": 1, "future_stamp": 1}


def test_relevance_window_keeps_the_nearest_objects_around_the_ego() -> None:
    agents = [Agent(i, 10.0 * i - 200.0, 0.0, 5.0) for i in range(60)]  # s = -200 .. 390 m
    agents.append(Agent(100, 15.0, 40.0, 5.0))  # beside the road, far off it
    window = RelevanceWindow(
        ego_s_m=0.0, ahead_m=150.0, behind_m=50.0, d_min_m=-12.0, d_max_m=15.0, max_count=8
    )
    for form in _both_forms(encode_objects(agents, FRAME, STAMP)):
        decoded = decode_objects(form, FRAME, relevance=window)
        kept = sorted(round(a.s_m) for a in decoded.agents)
        assert kept == [-40, -30, -20, -10, 0, 10, 20, 30]  # the 8 nearest by |s|
        assert decoded.out_of_range == 61 - 8 and decoded.dropped_count == 0


def test_objects_other_namespaces_and_types_ignored() -> None:
    msg = encode_objects([Agent(1, 30.0, 0.0, 5.0)], FRAME, STAMP)
    label = Marker(ns="labels", id=1, type=Marker.TEXT_VIEW_FACING, text="car 1")
    label.header.frame_id = "somewhere_else"  # ignored before any frame check
    arrow = Marker(ns="objects", id=99, type=Marker.ARROW)
    arrow.header.frame_id = "map"
    msg.markers += [label, arrow]
    for form in _both_forms(msg):
        decoded = decode_objects(form, FRAME)
        assert [a.agent_id for a in decoded.agents] == [1]
        assert decoded.ignored_markers == 3  # DELETEALL, the label, the arrow
        assert decoded.dropped_count == 0
        assert len(decode_objects(form, FRAME, namespace="other").agents) == 0


def test_unreadable_bytes_raise_adapter_error() -> None:
    data = serialize_message(encode_objects(GOOD, FRAME, STAMP))
    with pytest.raises(AdapterError):
        decode_objects(data[: len(data) // 2], FRAME)
    with pytest.raises(AdapterError):
        decode_objects("not a message", FRAME)  # type: ignore[arg-type]


# --- decisions --------------------------------------------------------------------------


@pytest.mark.parametrize("maneuver", list(Maneuver))
def test_maneuver_round_trip(maneuver: Maneuver) -> None:
    msg = maneuver_to_msg(maneuver)
    assert msg.data == maneuver.name
    assert maneuver_from_msg(msg) is maneuver


@pytest.mark.parametrize("name", ["", "TURN_AROUND", "keep_lane_same_speed", "3"])
def test_unknown_maneuver_name_rejected(name: str) -> None:
    with pytest.raises(AdapterError, match="unknown maneuver"):
        maneuver_from_msg(String(data=name))


def test_values_message_is_labelled_and_round_trips() -> None:
    decision = _decision()
    payload = values_from_msg(decision_to_values_msg(decision, {"cycle": 3, "stamp_ns": 5}))
    assert payload["chosen"] == decision.maneuver.name
    assert [e["maneuver"] for e in payload["maneuvers"]] == list(MANEUVER_NAMES)
    for entry, value in zip(payload["maneuvers"], decision.values):
        assert entry["accumulated_value"] == pytest.approx(value.accumulated_value)
        assert entry["visits"] == value.visits and entry["feasible"] == value.feasible
    assert payload["cycle"] == 3 and payload["nodes"] == decision.nodes


def test_values_non_finite_numbers_travel_as_null() -> None:
    decision = _decision()
    values = list(decision.values)
    values[0] = ManeuverValue(Maneuver.CHANGE_LANE_LEFT, True, math.nan, math.inf, 1.0, 1)
    bad = Decision(
        decision.maneuver, tuple(values), "cor_mcts", 1, 1, 1, 0.0, (), "node_budget", 3.0
    )
    text = decision_to_values_msg(bad).data
    assert "NaN" not in text and "Infinity" not in text
    entry = json.loads(text)["maneuvers"][0]
    assert entry["immediate_value"] is None and entry["mean_value"] is None


@pytest.mark.parametrize(
    "data",
    [
        "not json",
        "[]",
        json.dumps({"schema": "other"}),
        json.dumps({"schema": "cormcts_ros/maneuver_values/1", "maneuvers": []}),
    ],
)
def test_values_malformed_rejected(data: str) -> None:
    with pytest.raises(AdapterError):
        values_from_msg(String(data=data))


def test_decision_markers_one_arrow_and_label_per_maneuver() -> None:
    decision = _decision()
    msg = decision_to_markers(decision, EgoState(0.0, 0.0, 5.0), FRAME, STAMP)
    assert msg.markers[0].action == Marker.DELETEALL
    arrows = [m for m in msg.markers if m.type == Marker.ARROW and m.action == Marker.ADD]
    labels = [m for m in msg.markers if m.type == Marker.TEXT_VIEW_FACING]
    assert len(arrows) == len(labels) == 6
    assert len({m.id for m in msg.markers}) == len(msg.markers)
    chosen = [m for m in labels if m.text.startswith("> ")]
    assert len(chosen) == 1 and decision.maneuver.name in chosen[0].text
    assert all(m.header.frame_id == "map" for m in msg.markers)


# --- diagnostics ------------------------------------------------------------------------


def test_diagnostics_levels_and_values() -> None:
    status = status_msg(
        "cormcts_ros: planner",
        "/planner",
        Level.ERROR,
        "ego odometry: stale",
        {"planning_time_ms": 12.3456789, "fallback": True, "nodes": 50},
    )
    msg = diagnostics_msg(STAMP, [status])
    assert status_level(msg.status[0]) is Level.ERROR
    assert status_values(msg.status[0]) == {
        "planning_time_ms": "12.3457",
        "fallback": "true",
        "nodes": "50",
    }
