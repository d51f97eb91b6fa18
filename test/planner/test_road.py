"""Road model and road frame."""

import math

import numpy as np
import pytest

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.road import ExitRamp, Lane, Road, StraightRoadFrame


def two_lanes(left_end_m=math.inf):
    return Road((Lane(width_m=3.5), Lane(width_m=3.0, end_s_m=left_end_m)))


def test_lane_centres_and_lookup():
    road = two_lanes()
    assert road.lane_center_d_m(0) == 0.0
    assert road.lane_center_d_m(1) == pytest.approx(3.25)  # half of 3.5 + half of 3.0
    assert road.lane_at_d(0.4) == 0 and road.lane_at_d(2.9) == 1 and road.lane_at_d(40.0) == 1
    assert list(road.lane_index_array(np.array([-1.0, 1.0, 2.0, 5.0]))) == [0, 0, 1, 1]
    assert (
        road.on_road(-1.7)
        and not road.on_road(-1.8)
        and road.on_road(4.75)
        and not road.on_road(4.8)
    )
    assert road.edges_d_m == (-1.75, pytest.approx(4.75))
    assert road.outside_m(1.0) == 0.0 and road.outside_m(-2.75) == pytest.approx(1.0)
    assert road.outside_m(6.75) == pytest.approx(2.0) and road.outside_m(math.nan) == math.inf


def test_lane_ends_and_continuation():
    road = two_lanes(left_end_m=110.0)
    assert road.lane_exists(1, 110.0) and not road.lane_exists(1, 110.1)
    assert not road.lane_exists(2, 0.0) and not road.lane_exists(-1, 0.0)
    assert road.continuing_lane_toward(1, 50.0) == 0
    assert (
        road.continuing_lane_toward(0, 50.0) is None
    )  # lane 0 does not end: nothing continues longer


def test_invalid_roads_are_rejected():
    with pytest.raises(ConfigError):
        Road(())
    with pytest.raises(ConfigError):
        Road((Lane(),), exits=(ExitRamp(from_lane=3, diverge_start_s_m=1.0, diverge_end_s_m=2.0),))
    with pytest.raises(ConfigError):
        Lane(start_s_m=10.0, end_s_m=5.0)


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_straight_frame_round_trip(heading):
    frame = StraightRoadFrame(origin_x_m=10.0, origin_y_m=-4.0, heading_rad=heading)
    x, y, yaw = frame.to_world(25.0, 3.5)
    s, d = frame.to_road(x, y)
    assert (s, d) == pytest.approx((25.0, 3.5))
    assert yaw == heading
    # d is to the left of the direction of travel
    x0, y0, _ = frame.to_world(0.0, 0.0)
    assert (x - x0) * math.sin(heading) - (y - y0) * math.cos(heading) < 0.0
