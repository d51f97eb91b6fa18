"""Scenario files with a geometry section: the curved variants, validation, and the frame
the node's ``scenario`` road source and the fake perception use."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cormcts_ros.planner import ConfigError, ReferenceLineFrame, StraightRoadFrame
from cormcts_ros.ros.params import road_frame_from_values, road_settings_from_values, road_specs
from cormcts_ros.worlds.scenario import (
    CURVED_SCENARIO_NAMES,
    CURVED_SUFFIX,
    FAMILY_SCENARIO_NAMES,
    SCENARIO_NAMES,
    SOURCE_TREE_SCENARIO_DIR,
    build_instance,
    frame_from_geometry,
    load_scenario,
    sample_instance,
)

BEHIND_START_M = 100.0  # [m] a curved line covers this much behind the ego's start
TOLERANCE_M = 0.05  # [m]


def _values(**changes: object) -> dict[str, object]:
    values: dict[str, object] = {spec.name: spec.default for spec in road_specs()}
    values.update(changes)
    return values


def test_every_shipped_scenario_file_has_a_curved_variant() -> None:
    """The paper's scenarios each ship a curved variant; the generated families (straight
    layouts, issue #17) do not yet."""
    files = {p.stem for p in SOURCE_TREE_SCENARIO_DIR.glob("*.yaml")}
    straight = {name for name in files if not name.endswith(CURVED_SUFFIX)}
    assert straight == set(SCENARIO_NAMES) | set(FAMILY_SCENARIO_NAMES)
    assert files - straight == set(CURVED_SCENARIO_NAMES)


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_curved_variant_is_the_same_scenario_on_a_curved_line(name: str) -> None:
    straight, curved = load_scenario(name), load_scenario(name + CURVED_SUFFIX)
    assert isinstance(straight.frame, StraightRoadFrame)
    assert isinstance(curved.frame, ReferenceLineFrame)
    assert {
        k: v for k, v in curved.data.items() if k not in ("name", "description", "geometry")
    } == {k: v for k, v in straight.data.items() if k not in ("name", "description")}
    assert curved.family == straight.family
    a, b = straight.nominal(), curved.nominal()
    assert (a.road, a.mission, a.vehicles, a.ego_s_m, a.goal_s_m) == (
        b.road,
        b.mission,
        b.vehicles,
        b.ego_s_m,
        b.goal_s_m,
    )
    line = curved.frame.line
    assert line.start_s_m <= b.ego_s_m - BEHIND_START_M
    goals = [sample_instance(curved, seed).goal_s_m for seed in range(20)] + [b.goal_s_m]
    assert line.end_s_m >= max(goals)
    curvature = np.abs(curved.frame.curvature_array(np.linspace(0.0, 300.0, 301)))
    assert curvature.max() == pytest.approx(1.0 / 300.0)  # a real bend within reach
    assert sample_instance(curved, 3) == sample_instance(curved, 3)


def test_ego_in_lane_0_deep_in_a_300_m_bend_projects_to_the_lane_centre() -> None:
    """The reported failure: 100 m into a 300 m-radius bend the straight frame says d = 16.5 m."""
    radius_m, s_m = 300.0, 100.0
    x_m, y_m = radius_m * math.sin(s_m / radius_m), radius_m * (1.0 - math.cos(s_m / radius_m))
    settings = road_settings_from_values(_values(scenario="lane_end_curved"))
    s, d = settings.frame.to_road(x_m, y_m)
    assert s == pytest.approx(s_m, abs=TOLERANCE_M) and d == pytest.approx(0.0, abs=TOLERANCE_M)
    assert settings.road.lane_at_d(d) == 0 and settings.road.on_road(d)
    assert settings.frame.road_heading_rad(s) == pytest.approx(s_m / radius_m, abs=1e-6)
    _, d_straight = StraightRoadFrame().to_road(x_m, y_m)
    assert d_straight == pytest.approx(16.5, abs=0.1)  # what the straight frame made of it


def test_node_scenario_source_places_the_curved_line_with_road_frame_parameters() -> None:
    base = road_settings_from_values(_values(scenario="exit_curved")).frame
    placed = road_settings_from_values(
        _values(
            scenario="exit_curved",
            **{
                "road_frame.origin_x_m": 500.0,
                "road_frame.origin_y_m": -20.0,
                "road_frame.heading_rad": 1.0,
                "road_frame.frame_id": "odom",
            },
        )
    ).frame
    assert isinstance(placed, ReferenceLineFrame) and placed.frame_id == "odom"
    x, y, _ = base.to_world(150.0, 3.5)
    c, s = math.cos(1.0), math.sin(1.0)
    assert placed.to_world(150.0, 3.5)[:2] == pytest.approx(
        (500.0 + c * x - s * y, -20.0 + s * x + c * y)
    )
    instance = load_scenario("exit_curved").nominal()  # what the fake perception passes
    assert road_frame_from_values(_values(scenario="exit_curved"), instance.frame) == base


def test_straight_scenarios_and_parameters_keep_the_straight_frame() -> None:
    values = _values(
        scenario="lane_end",
        **{
            "road_frame.origin_x_m": 3.0,
            "road_frame.origin_y_m": 4.0,
            "road_frame.heading_rad": 0.2,
        },
    )
    expected = StraightRoadFrame(3.0, 4.0, 0.2, "map")
    assert road_settings_from_values(values).frame == expected
    parameters = dict(values, scenario="", **{"road.source": "parameters"})
    assert road_settings_from_values(parameters).frame == expected


def test_geometry_kinds_and_their_placement() -> None:
    assert frame_from_geometry(None) == StraightRoadFrame()
    assert frame_from_geometry({"kind": "straight", "heading_rad": 0.5}) == StraightRoadFrame(
        0.0, 0.0, 0.5
    )
    arc = frame_from_geometry({"kind": "arc", "radius_m": -250.0, "curve_start_s_m": 50.0})
    assert arc.curvature_per_m(20.0) == 0.0 and arc.curvature_per_m(60.0) == pytest.approx(
        -1 / 250
    )
    clothoid = frame_from_geometry(
        {"kind": "clothoid", "start_curvature_per_m": 0.0, "end_curvature_per_m": 0.004}
    )
    assert clothoid.curvature_per_m(500.0) == pytest.approx(0.004 * 600.0 / 1200.0)
    s_curve = frame_from_geometry(
        {"kind": "s_curve", "radius_m": 200.0, "origin_x_m": 10.0, "origin_y_m": 20.0}
    )
    assert s_curve.to_world(0.0, 0.0) == pytest.approx((10.0, 20.0, 0.0), abs=1e-9)
    assert s_curve.curvature_per_m(100.0) == pytest.approx(1 / 200)
    assert s_curve.curvature_per_m(300.0) == pytest.approx(-1 / 200)


@pytest.mark.parametrize(
    "geometry, message",
    [
        ({"kind": "arc", "radius_m": 300.0, "radius": 1.0}, r"geometry.radius: unknown key"),
        ({"kind": "spiral"}, r"geometry.kind: unknown kind 'spiral'"),
        ({"kind": "arc"}, r"geometry.radius_m: required"),
        ({"kind": "arc", "radius_m": 10.0}, r"geometry.radius_m: .* tighter than"),
        ({"kind": "arc", "radius_m": "wide"}, r"geometry.radius_m: must be a number"),
        ({"kind": "s_curve", "radius_m": 300.0, "transition_m": -1.0}, "geometry.transition_m"),
        ({"kind": "straight", "radius_m": 300.0}, r"geometry.radius_m: unknown key"),
        ({"kind": "arc", "radius_m": 300.0, "length_m": 0.0}, r"geometry.length_m"),
        ([1, 2], "geometry: must be a mapping"),
    ],
)
def test_bad_geometry_is_rejected_by_name(geometry: object, message: str) -> None:
    data = dict(load_scenario("lane_end").data, geometry=geometry)
    with pytest.raises(ConfigError, match=message):
        build_instance("bad", data, seed=None)
