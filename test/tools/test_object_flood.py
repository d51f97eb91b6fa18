"""The load-test publisher's scene and its in-place restamping of the serialized list."""

from __future__ import annotations

import numpy as np

from cormcts_ros.planner import StraightRoadFrame
from cormcts_ros.tools.object_flood import (
    FAR_FROM_M,
    NEAR_GAP_M,
    NEAR_OBJECTS,
    flood_agents,
    stamp_offsets,
)
from msg_adapters import decode_objects
from msg_adapters.marker_cdr import parse_marker_array


def test_restamped_bytes_carry_the_new_stamp_on_every_marker() -> None:
    agents = flood_agents(500)
    data, starts = stamp_offsets(agents, StraightRoadFrame())
    assert starts.size == len(agents) + 1  # the DELETEALL header and every object
    buffer = np.frombuffer(bytearray(data), np.uint8).copy()
    stamp_ns = 1_797_000_000_123_456_789
    stamp = np.array([stamp_ns // 10**9, stamp_ns % 10**9], "<u4").view(np.uint8)
    buffer[(starts[:, None] + np.arange(8)).ravel()] = np.tile(stamp, starts.size)
    fields = parse_marker_array(buffer.tobytes())
    assert np.all(fields.stamp_ns == stamp_ns)
    original = parse_marker_array(data)
    np.testing.assert_array_equal(fields.x, original.x)  # nothing else changed
    np.testing.assert_array_equal(fields.id, original.id)


def test_flood_scene_is_plausible_near_the_ego_and_unique() -> None:
    agents = flood_agents(2000)
    assert len({a.agent_id for a in agents}) == 2000
    near = [a for a in agents if abs(a.s_m) < FAR_FROM_M and -2.0 <= a.d_m <= 5.5]
    assert len(near) == NEAR_OBJECTS
    assert min(abs(a.s_m) for a in near) == NEAR_GAP_M  # nobody on top of the ego
    decoded = decode_objects(stamp_offsets(agents, StraightRoadFrame())[0], StraightRoadFrame())
    assert decoded.dropped_count == 0 and len(decoded.agents) == 2000
