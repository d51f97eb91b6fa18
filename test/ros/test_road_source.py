"""The node's road sources without a node: a fixed road, and a map's rolling window (an ego
far from the route gets a window it is off: the cycle reports that as an ERROR)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from cormcts_ros.planner import EgoState, MissionKind
from cormcts_ros.ros.input_checks import off_road_m
from cormcts_ros.ros.params import ParamsError, road_specs
from cormcts_ros.ros.road_source import FixedRoad, MapRoad, make_road_source
from cormcts_ros.worlds.scenario import load_scenario
from msg_adapters import ego_to_odometry, time_from_ns

pytest.importorskip("lanelet2")


def _values(**changes: Any) -> dict[str, Any]:
    values: dict[str, Any] = {spec.name: spec.default for spec in road_specs()}
    values.update(changes)
    return values


@pytest.fixture(scope="module")
def exit_map(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, tuple[int, ...]]:
    from cormcts_ros.maps.scenario_to_lanelet2 import write_scenario_map

    path = tmp_path_factory.mktemp("maps") / "exit_curved.osm"
    return path, write_scenario_map("exit_curved", path)


def _odometry(s_m: float, d_m: float = 0.0) -> Any:
    frame = load_scenario("exit_curved").nominal().frame
    return ego_to_odometry(EgoState(s_m, d_m, 10.0), frame, time_from_ns(1))


def test_fixed_sources() -> None:
    none = make_road_source(_values(), set())
    assert isinstance(none, FixedRoad) and none.update(None).road is None
    scenario = make_road_source(_values(scenario="exit"), {"scenario"})
    road = scenario.update(_odometry(0.0)).road
    assert road is not None and road.mission.kind is MissionKind.TAKE_EXIT
    assert "goal ignored" in (scenario.set_goal(1.0, 2.0) or "")


def test_map_window_follows_the_ego_and_keeps_the_last_good_one(exit_map) -> None:
    path, route = exit_map
    source = make_road_source(
        _values(**{"road.map_path": str(path), "road.route_lanelet_ids": list(route)}),
        {"road.map_path", "road.route_lanelet_ids"},
    )
    assert isinstance(source, MapRoad)
    waiting = source.update(None)
    assert waiting.road is None and "waiting for ego odometry" in (waiting.problem or "")
    first = source.update(_odometry(0.0))
    assert first.road is not None and first.problem is None and not first.restationed
    assert first.road.mission.kind is MissionKind.TAKE_EXIT
    assert set(first.road.lane_ids[0]) & set(route)  # lane 0 runs along the route
    frame = load_scenario("exit_curved").nominal().frame
    x_m, y_m, _ = frame.to_world(0.0, 0.0)
    assert abs(first.road.frame.to_road(x_m, y_m)[1]) < 0.1  # the ego is on lane 0's centre
    far_x_m, far_y_m, _ = frame.to_world(0.0, 5000.0)
    lost = source.update(_odometry(0.0, 5000.0))  # far beside the route
    assert lost.road is not None
    s_m, d_m = lost.road.frame.to_road(far_x_m, far_y_m)
    ego = EgoState(float(s_m), float(d_m), 10.0)
    assert off_road_m(ego, lost.road.road, lost.road.frame) > 1000.0  # the cycle's ERROR
    assert source.set_goal(float("nan"), 0.0) == "goal ignored: non-finite position"


def test_map_source_needs_a_readable_map(tmp_path: Path) -> None:
    with pytest.raises(ParamsError, match="road.map_path"):
        make_road_source(_values(**{"road.source": "map"}), {"road.source"})
    missing = tmp_path / "nowhere.osm"
    with pytest.raises(ParamsError, match="road.map_path"):
        make_road_source(
            _values(**{"road.map_path": str(missing), "road.route_lanelet_ids": [1]}),
            {"road.map_path"},
        )
