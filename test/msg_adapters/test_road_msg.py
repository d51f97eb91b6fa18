"""The road topic's encoding: round trips on straight and curved roads, and bad messages."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from visualization_msgs.msg import Marker

from cormcts_ros.worlds.scenario import load_scenario
from msg_adapters import AdapterError, time_from_ns
from msg_adapters.road import LANES_NAMESPACE, decode_road, encode_road

STAMP = time_from_ns(5_000_000_000)


@pytest.mark.parametrize("name", ["lane_end", "exit_curved", "intersection_left_turn_curved"])
def test_round_trip_keeps_road_mission_and_frame(name: str) -> None:
    instance = load_scenario(name).nominal()
    s_from, s_to = instance.ego_s_m - 100.0, instance.goal_s_m + 100.0
    msg = encode_road(instance.frame, instance.road, instance.mission, STAMP, s_from, s_to)
    decoded = decode_road(msg, instance.frame.frame_id)
    assert decoded.road == instance.road and decoded.mission == instance.mission
    assert decoded.stamp_ns == 5_000_000_000
    s_m = np.linspace(s_from, s_to, 50)
    for d in (0.0, 3.5):
        x, y, _ = instance.frame.to_world_array(s_m, np.full_like(s_m, d))
        s_back, d_back = decoded.frame.to_road_array(x, y)
        assert np.abs(s_back - s_m).max() < 0.05 and np.abs(d_back - d).max() < 0.05
    lanes = [m for m in msg.markers if m.ns == LANES_NAMESPACE]
    assert [m.id for m in lanes] == list(range(instance.road.lane_count))  # RViz lines


def _message():
    instance = load_scenario("exit").nominal()
    return encode_road(instance.frame, instance.road, instance.mission, STAMP, -50.0, 400.0)


def _spoil_text(msg, **changes) -> None:
    data = json.loads(msg.markers[0].text)
    data.update(changes)
    msg.markers[0].text = json.dumps(data)


@pytest.mark.parametrize(
    "spoil, reason",
    [
        (lambda m: setattr(m.markers[0].header, "frame_id", "odom"), "frame 'odom'"),
        (lambda m: m.markers.pop(0), "no reference line"),
        (lambda m: setattr(m.markers[0], "points", m.markers[0].points[:1]), "at least 2"),
        (lambda m: setattr(m.markers[0].points[3], "x", math.nan), "finite"),
        (lambda m: setattr(m.markers[0], "points", m.markers[0].points[::5]), "apart"),
        (lambda m: setattr(m.markers[0], "text", "not json"), "JSONDecodeError"),
        (lambda m: _spoil_text(m, schema="other/1"), "schema"),
        (lambda m: _spoil_text(m, lanes=[]), "lanes"),
        (lambda m: _spoil_text(m, lanes=[{"width_m": 0.1, "speed_limit_mps": 10.0}]), "width"),
        (lambda m: _spoil_text(m, mission={"kind": "fly"}), "fly"),
    ],
)
def test_bad_road_messages_are_refused_with_the_reason(spoil, reason: str) -> None:
    msg = _message()
    spoil(msg)
    with pytest.raises(AdapterError, match=reason):
        decode_road(msg, "map")


def test_other_markers_are_ignored() -> None:
    msg = _message()
    msg.markers.append(Marker(ns="labels", id=0, type=Marker.TEXT_VIEW_FACING, text="hi"))
    assert decode_road(msg, "map").road.lane_count == 2
