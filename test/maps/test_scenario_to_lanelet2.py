"""Scenario -> Lanelet2 map -> road window: the map reproduces the scenario's road.

Every shipped scenario and curved variant is converted, written, read back with
:class:`RoadWindowBuilder` and the window at the ego's start compared with the scenario:
lanes, widths, lane ends, exits, stop lines, speed limits, mission, and the frame's (s, d)
of points along the lanes.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from cormcts_ros.maps.lanelet2_map import MapProjection, load_lanelet2_map
from cormcts_ros.maps.lanelet2_road import RoadWindow, RoadWindowBuilder
from cormcts_ros.maps.scenario_to_lanelet2 import (
    DEFAULT_ORIGIN_LAT_LON_DEG,
    main,
    scenario_map,
    write_scenario_map,
)
from cormcts_ros.planner import ConfigError
from cormcts_ros.worlds.scenario import (
    CURVED_SCENARIO_NAMES,
    SCENARIO_NAMES,
    ScenarioInstance,
    build_instance,
    load_scenario,
)

WIDTH_TOLERANCE_M = 0.05  # [m]
STATION_TOLERANCE_M = 1.0  # [m] lane ends, exits, stop lines
FRAME_TOLERANCE_M = 0.1  # [m] (s, d) of points
PROBE_STATIONS_M = (-50.0, 0.0, 30.0, 100.0, 200.0, 290.0)  # [m] relative to the ego


def _round_trip(
    instance_or_name: ScenarioInstance | str, tmp_path: Path, projection=MapProjection()
) -> tuple[ScenarioInstance, RoadWindow]:
    if isinstance(instance_or_name, str):
        instance = load_scenario(instance_or_name).nominal()
        route = write_scenario_map(instance_or_name, tmp_path / "map.osm")
    else:
        import lanelet2
        from lanelet2.io import Origin
        from lanelet2.projection import UtmProjector

        instance = instance_or_name
        converted = scenario_map(instance)
        lanelet2.io.write(
            str(tmp_path / "map.osm"),
            converted.lanelet_map,
            UtmProjector(Origin(*DEFAULT_ORIGIN_LAT_LON_DEG)),
        )
        route = converted.route_ids
    builder = RoadWindowBuilder(tmp_path / "map.osm", route, projection=projection)
    x, y, _ = instance.frame.to_world(
        instance.ego_s_m, instance.road.lane_center_d_m(instance.ego_lane)
    )
    return instance, builder.window(x, y)


def _assert_same_road(instance: ScenarioInstance, window: RoadWindow) -> None:
    expected, got = instance.road, window.road
    ego_s = instance.ego_s_m
    assert got.lane_count == expected.lane_count
    for want, have in zip(expected.lanes, got.lanes):
        assert have.width_m == pytest.approx(want.width_m, abs=WIDTH_TOLERANCE_M)
        assert have.speed_limit_mps == pytest.approx(want.speed_limit_mps, rel=1e-6)
        for name in ("start_s_m", "end_s_m"):
            want_s, have_s = getattr(want, name), getattr(have, name)
            window_edge = window.start_s_m if name == "start_s_m" else window.end_s_m
            inside = window.start_s_m < want_s - ego_s < window.end_s_m
            if inside:
                assert have_s == pytest.approx(want_s - ego_s, abs=STATION_TOLERANCE_M), name
            else:
                assert math.isinf(have_s), (name, have_s, window_edge)
    assert len(got.exits) == len(expected.exits)
    for want, have in zip(expected.exits, got.exits):
        assert have.from_lane == want.from_lane
        assert have.diverge_start_s_m == pytest.approx(
            want.diverge_start_s_m - ego_s, abs=STATION_TOLERANCE_M
        )
        assert have.diverge_end_s_m == pytest.approx(
            want.diverge_end_s_m - ego_s, abs=STATION_TOLERANCE_M
        )
    assert (got.intersection is None) == (expected.intersection is None)
    if expected.intersection is not None:
        assert got.intersection.left_turn_lane == expected.intersection.left_turn_lane
        assert got.intersection.stop_line_s_m == pytest.approx(
            expected.intersection.stop_line_s_m - ego_s, abs=STATION_TOLERANCE_M
        )
    mission = instance.mission
    assert window.mission.kind is mission.kind
    assert window.mission.target_lane == mission.target_lane
    for name in ("open_s_m", "close_s_m"):
        want_s = getattr(mission, name)
        have_s = getattr(window.mission, name)
        if math.isinf(want_s):
            assert math.isinf(have_s)
        else:
            assert have_s == pytest.approx(want_s - ego_s, abs=STATION_TOLERANCE_M)


def _assert_same_frame(instance: ScenarioInstance, window: RoadWindow) -> None:
    """World points on the scenario's lane centres map to the scenario's (s, d)."""
    ego_s = instance.ego_s_m
    x, y, _ = instance.frame.to_world(ego_s, instance.road.lane_center_d_m(instance.ego_lane))
    s, d = window.frame.to_road(x, y)
    assert s == pytest.approx(0.0, abs=FRAME_TOLERANCE_M)
    assert d == pytest.approx(
        instance.road.lane_center_d_m(instance.ego_lane), abs=FRAME_TOLERANCE_M
    )
    for lane in range(instance.road.lane_count):
        stations = [
            ego_s + s for s in PROBE_STATIONS_M if instance.road.lane_exists(lane, ego_s + s)
        ]
        center = instance.road.lane_center_d_m(lane)
        xs, ys, _ = instance.frame.to_world_array(
            np.array(stations), np.full(len(stations), center)
        )
        s_w, d_w = window.frame.to_road_array(xs, ys)
        np.testing.assert_allclose(s_w, np.array(stations) - ego_s, atol=FRAME_TOLERANCE_M)
        np.testing.assert_allclose(d_w, center, atol=FRAME_TOLERANCE_M)


@pytest.mark.parametrize("name", SCENARIO_NAMES + CURVED_SCENARIO_NAMES)
def test_round_trip_reproduces_the_scenario_road(name: str, tmp_path: Path) -> None:
    instance, window = _round_trip(name, tmp_path)
    _assert_same_road(instance, window)
    _assert_same_frame(instance, window)
    assert window.ego_s_m == pytest.approx(0.0, abs=FRAME_TOLERANCE_M)


def test_round_trip_through_the_projector_without_local_xy(tmp_path: Path) -> None:
    """lat/lon projected with UtmProjector about the converter's origin: the same road."""
    lat, lon = DEFAULT_ORIGIN_LAT_LON_DEG
    projection = MapProjection("utm", lat, lon, use_local_xy=False)
    instance, window = _round_trip("exit_curved", tmp_path, projection)
    _assert_same_road(instance, window)
    _assert_same_frame(instance, window)
    assert load_lanelet2_map(tmp_path / "map.osm", projection).coordinates == "utm"
    assert load_lanelet2_map(tmp_path / "map.osm").coordinates == "local_xy"


def _right_lane_begins_on_a_bend() -> ScenarioInstance:
    """Lane 0 begins 50 m ahead on a left bend, the ego is in lane 1; limits 60 / 70 km/h
    (not the traffic rules' defaults for their location)."""
    data = copy.deepcopy(dict(load_scenario("lane_end_curved").data))
    data["road"] = {
        "lanes": [
            {"width_m": 3.25, "speed_limit_kph": 60, "start_s_m": 50.0},
            {"width_m": 3.75, "speed_limit_kph": 70},
        ]
    }
    data["ego"] = {"s_m": 0.0, "lane": 1, "speed_kph": 20}
    data["vehicles"] = []
    return build_instance("right_lane_begins", data, seed=None)


def test_round_trip_with_a_lane_beginning_right_of_the_ego(tmp_path: Path) -> None:
    """Lane 0 is not the lane the map's base line follows: the window's line is shifted
    to its centre (curved, so its stations are not the base line's)."""
    instance, window = _round_trip(_right_lane_begins_on_a_bend(), tmp_path)
    _assert_same_road(instance, window)
    _assert_same_frame(instance, window)
    assert window.road.lanes[0].start_s_m == pytest.approx(50.0, abs=STATION_TOLERANCE_M)
    assert window.ego_d_m == pytest.approx(0.5 * (3.25 + 3.75), abs=FRAME_TOLERANCE_M)


def test_converter_command_writes_the_map_and_prints_the_route(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "exit.osm"
    assert main(["exit", str(out)]) == 0
    printed = capsys.readouterr().out.strip()
    route = [int(i) for i in printed.split(",")]
    assert out.is_file() and len(route) >= 3
    window = RoadWindowBuilder(out, route).window(0.0, 0.0)
    assert window.mission.kind.value == "take_exit"
    assert route[0] in window.lane_lanelet_ids[0]


def test_converter_command_rejects_an_unknown_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["no_such_scenario", str(tmp_path / "x.osm")]) == 2
    assert "no_such_scenario" in capsys.readouterr().err


def test_converter_lanelet_tags() -> None:
    """Shared bounds dashed, edges solid, one_way, subtype/location from the limit, the
    turn tagged left, lanes crossing the intersection tagged straight."""
    converted = scenario_map(load_scenario("intersection_left_turn").nominal())
    lanelets = list(converted.lanelet_map.laneletLayer)
    tags = [dict(ll.attributes) for ll in lanelets]
    assert all(t["one_way"] == "yes" and t["subtype"] == "road" for t in tags)
    assert all(t["location"] == "urban" and t["speed_limit"] == "50" for t in tags)
    turns = [t.get("turn_direction") for t in tags]
    assert turns.count("left") == 1 and turns.count("straight") == 1
    subtypes = {
        (ls.attributes["type"], ls.attributes["subtype"])
        for ls in converted.lanelet_map.lineStringLayer
    }
    assert subtypes == {("line_thin", "dashed"), ("line_thin", "solid")}
    with pytest.raises(ConfigError):
        write_scenario_map("no_such_scenario", "/nonexistent/x.osm")
