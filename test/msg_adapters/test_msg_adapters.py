"""msg_adapters: round trips, frames, non-finite input, empty arrays, unknown ids and names."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from std_msgs.msg import String
from visualization_msgs.msg import Marker

from cormcts_ros.planner import (
    Agent,
    Decision,
    EgoState,
    Maneuver,
    ManeuverValue,
    PlannerConfig,
    Scene,
    StraightRoadFrame,
    make_planner,
)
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


@settings(max_examples=60, deadline=None)
@given(agents=st.lists(agent_st, max_size=25, unique_by=lambda a: a.agent_id))
def test_objects_round_trip(agents: list[Agent]) -> None:
    decoded = decode_objects(encode_objects(agents, FRAME, STAMP), FRAME)
    assert [a.agent_id for a in decoded.agents] == [a.agent_id for a in agents]
    for got, want in zip(decoded.agents, agents):
        assert got.s_m == pytest.approx(want.s_m, abs=1e-6)
        assert got.d_m == pytest.approx(want.d_m, abs=1e-6)
        assert got.speed_mps == pytest.approx(want.speed_mps, abs=1e-6)
        assert (got.length_m, got.width_m) == pytest.approx((want.length_m, want.width_m))
    assert decoded.frame_id == "map" and ns_from_time(decoded.stamp) == ns_from_time(STAMP)


def test_objects_encoding_is_cubes_with_velocity_in_points() -> None:
    msg = encode_objects([Agent(7, 30.0, 0.0, 5.0, 4.5, 1.8)], StraightRoadFrame(), STAMP)
    clear, cube = msg.markers
    assert clear.action == Marker.DELETEALL and clear.header.frame_id == "map"
    assert cube.type == Marker.CUBE and cube.ns == "objects" and cube.id == 7
    assert (cube.pose.position.x, cube.scale.x, cube.scale.y) == (30.0, 4.5, 1.8)
    assert (cube.points[0].x, cube.points[0].y) == pytest.approx((5.0, 0.0))


def test_objects_empty_list_and_empty_message() -> None:
    decoded = decode_objects(encode_objects([], FRAME, STAMP), FRAME)
    assert decoded.agents == () and decoded.frame_id == "map"
    empty = decode_objects(encode_objects([], FRAME, STAMP).__class__(), FRAME)
    assert empty.agents == () and empty.stamp is None


def test_objects_wrong_frame_rejected() -> None:
    msg = encode_objects([Agent(1, 30.0, 0.0, 5.0)], FRAME, STAMP)
    msg.markers[1].header.frame_id = "odom"
    with pytest.raises(AdapterError, match="frame 'odom'"):
        decode_objects(msg, FRAME)


@pytest.mark.parametrize("where", ["position", "scale", "velocity"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_objects_non_finite_rejects_whole_message(where: str, bad: float) -> None:
    msg = encode_objects([Agent(1, 30.0, 0.0, 5.0), Agent(2, 60.0, 3.5, 5.0)], FRAME, STAMP)
    cube = msg.markers[2]
    target = {"position": cube.pose.position, "scale": cube.scale, "velocity": cube.points[0]}[
        where
    ]
    target.x = bad
    with pytest.raises(AdapterError, match="object 2 has a non-finite"):
        decode_objects(msg, FRAME)


def test_objects_bad_size_missing_velocity_duplicate_id_rejected() -> None:
    msg = encode_objects([Agent(1, 30.0, 0.0, 5.0)], FRAME, STAMP)
    msg.markers[1].scale.y = 0.0
    with pytest.raises(AdapterError, match="non-positive size"):
        decode_objects(msg, FRAME)
    msg = encode_objects([Agent(1, 30.0, 0.0, 5.0)], FRAME, STAMP)
    msg.markers[1].points = []
    with pytest.raises(AdapterError, match="no velocity"):
        decode_objects(msg, FRAME)
    msg = encode_objects([Agent(4, 30.0, 0.0, 5.0), Agent(4, 50.0, 0.0, 5.0)], FRAME, STAMP)
    with pytest.raises(AdapterError, match="duplicate object id 4"):
        decode_objects(msg, FRAME)


def test_objects_other_namespaces_and_types_ignored() -> None:
    msg = encode_objects([Agent(1, 30.0, 0.0, 5.0)], FRAME, STAMP)
    label = Marker(ns="labels", id=1, type=Marker.TEXT_VIEW_FACING, text="car 1")
    label.header.frame_id = "somewhere_else"  # ignored before any frame check
    arrow = Marker(ns="objects", id=99, type=Marker.ARROW)
    arrow.header.frame_id = "map"
    msg.markers += [label, arrow]
    decoded = decode_objects(msg, FRAME)
    assert [a.agent_id for a in decoded.agents] == [1]
    assert decoded.ignored_markers == 3  # DELETEALL, the label, the arrow
    assert len(decode_objects(msg, FRAME, namespace="other").agents) == 0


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
