"""The curved reference line: projection world <-> road against exact geometry, the
vectorised API, velocities, curvature and its speed limit, the straight frame unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cormcts_ros.planner import ConfigError, StraightRoadFrame
from cormcts_ros.planner.reference_line import (
    CURVE_SPEED_CAP_MPS,
    DEFAULT_MAX_LATERAL_ACCEL_MPS2,
    EXTENSION_M,
    CurvatureSpeedConfig,
    ReferenceLine,
    ReferenceLineFrame,
    curvature_speed_limit_mps,
)
from cormcts_ros.planner.road_geometry import (
    CurvatureProfile,
    Placement,
    arc_line,
    clothoid_line,
    line_from_profile,
    s_curve_line,
    straight_line,
)

TOLERANCE_M = 0.05  # [m] the required projection accuracy (issue 13)
MAX_LATERAL_M = 10.0  # [m] points this far either side of the line are projected exactly
TRUTH_STEP_M = 0.01  # [m] step of the independent integration the truth comes from


def _random_road_points(
    rng: np.random.Generator, start_s_m: float, end_s_m: float, count: int = 4000
) -> tuple[np.ndarray, np.ndarray]:
    s = rng.uniform(start_s_m, end_s_m, count)
    d = rng.uniform(-MAX_LATERAL_M, MAX_LATERAL_M, count)
    return s, d


def _arc_world(radius_m: float, s_m: np.ndarray, d_m: np.ndarray) -> tuple[np.ndarray, ...]:
    """Exact world position of (s, d) on an arc leaving the origin along +x (centre (0, R))."""
    theta = s_m / radius_m
    return (radius_m - d_m) * np.sin(theta), radius_m - (radius_m - d_m) * np.cos(theta)


def _truth_from_curvature(kappa, length_m: float) -> tuple[np.ndarray, ...]:
    """Stations, x, y, heading of the curve kappa(s) from the origin along +x, integrated
    with the trapezoid rule at TRUTH_STEP_M (independent of the builders)."""
    s = np.linspace(0.0, length_m, int(round(length_m / TRUTH_STEP_M)) + 1)
    k = kappa(s)
    theta = np.concatenate(([0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * np.diff(s))))
    c, sn = np.cos(theta), np.sin(theta)
    x = np.concatenate(([0.0], np.cumsum(0.5 * (c[1:] + c[:-1]) * np.diff(s))))
    y = np.concatenate(([0.0], np.cumsum(0.5 * (sn[1:] + sn[:-1]) * np.diff(s))))
    return s, x, y, theta


def _check_against_truth(frame: ReferenceLineFrame, truth, rng: np.random.Generator) -> float:
    """Worst error of to_road and to_world against the truth, at random (s, d)."""
    s_truth, x_truth, y_truth, th_truth = truth
    index = rng.integers(0, s_truth.size, 4000)
    s, th = s_truth[index], th_truth[index]
    d = rng.uniform(-MAX_LATERAL_M, MAX_LATERAL_M, index.size)
    x, y = x_truth[index] - d * np.sin(th), y_truth[index] + d * np.cos(th)
    s_back, d_back = frame.to_road_array(x, y)
    x_back, y_back, _ = frame.to_world_array(s, d)
    return float(
        max(
            np.abs(s_back - s).max(),
            np.abs(d_back - d).max(),
            np.hypot(x_back - x, y_back - y).max(),
        )
    )


# --- exact geometry ----------------------------------------------------------------------


@pytest.mark.parametrize("radius_m", [100.0, 150.0, 300.0, 600.0, 1000.0, -100.0, -300.0, -1000.0])
def test_arcs_project_exactly_both_ways(radius_m: float) -> None:
    length_m = min(700.0, 2.5 * abs(radius_m))  # up to 2.5 rad of bend: no part comes back
    frame = ReferenceLineFrame(arc_line(radius_m, Placement(start_s_m=-50.0, length_m=length_m)))
    s, d = _random_road_points(np.random.default_rng(1), -50.0, length_m - 50.0)
    x, y = _arc_world(radius_m, s, d)
    s_back, d_back = frame.to_road_array(x, y)
    assert np.abs(s_back - s).max() <= TOLERANCE_M
    assert np.abs(d_back - d).max() <= TOLERANCE_M
    x_back, y_back, yaw = frame.to_world_array(s, d)
    assert np.hypot(x_back - x, y_back - y).max() <= TOLERANCE_M
    assert np.allclose(np.cos(yaw), np.cos(s / radius_m)) and np.allclose(
        np.sin(yaw), np.sin(s / radius_m)
    )


def test_clothoid_matches_an_independent_integration() -> None:
    length_m, k0, k1 = 400.0, -0.002, 0.01  # through straight into a 100 m radius
    frame = ReferenceLineFrame(clothoid_line(k0, k1, Placement(length_m=length_m)))
    truth = _truth_from_curvature(lambda s: k0 + (k1 - k0) * s / length_m, length_m)
    assert _check_against_truth(frame, truth, np.random.default_rng(2)) <= TOLERANCE_M


@pytest.mark.parametrize("radius_m, transition_m", [(300.0, 40.0), (-100.0, 20.0), (150.0, 0.0)])
def test_s_curve_matches_an_independent_integration(radius_m: float, transition_m: float) -> None:
    arc_m, start_m, length_m = 120.0, 30.0, 700.0
    frame = ReferenceLineFrame(
        s_curve_line(
            radius_m, Placement(length_m=length_m), start_m, arc_m, transition_m=transition_m
        )
    )
    k = 1.0 / radius_m
    t, a = max(transition_m, 1e-9), arc_m  # a zero transition is a step
    knots = np.array([start_m, start_m + t, start_m + t + a, start_m + 3 * t + a])
    knots = np.append(knots, [knots[-1] + a, knots[-1] + a + t])

    def kappa(s: np.ndarray) -> np.ndarray:
        return np.interp(s, knots, [0.0, k, k, -k, -k, 0.0])

    truth = _truth_from_curvature(kappa, length_m)
    assert _check_against_truth(frame, truth, np.random.default_rng(3)) <= TOLERANCE_M


def test_points_just_past_the_ends_project_along_the_end_tangents() -> None:
    line = arc_line(200.0, Placement(length_m=300.0))
    frame = ReferenceLineFrame(line)
    rng = np.random.default_rng(4)
    beyond = rng.uniform(0.0, 0.9 * EXTENSION_M, 500)
    d = rng.uniform(-MAX_LATERAL_M, MAX_LATERAL_M, 500)
    for s in (line.start_s_m - beyond, line.end_s_m + beyond):
        x, y, yaw = frame.to_world_array(s, d)
        s_back, d_back = frame.to_road_array(x, y)
        assert np.abs(s_back - s).max() <= TOLERANCE_M and np.abs(d_back - d).max() <= TOLERANCE_M
        assert np.allclose(frame.curvature_array(s), 0.0)  # straight past the ends
    end_heading = line.heading_rad[-1]
    _, _, yaw_far = frame.to_world_array(line.end_s_m + 30.0, 0.0)
    assert math.isclose(math.cos(yaw_far), math.cos(end_heading), abs_tol=1e-12)
    far_x, far_y, _ = frame.to_world_array(line.end_s_m + 5.0 * EXTENSION_M, 0.0)
    far_s, _ = frame.to_road_array(far_x, far_y)
    assert far_s == pytest.approx(line.end_s_m + EXTENSION_M)  # s stays bounded


def test_origin_pose_is_the_pose_at_station_zero_and_s_offset_is_the_first_station() -> None:
    placement = Placement(12.0, -7.0, 0.7, start_s_m=-100.0, length_m=400.0)
    frame = ReferenceLineFrame(arc_line(300.0, placement))
    x, y, yaw = frame.to_world(0.0, 0.0)
    assert (x, y, yaw) == pytest.approx((12.0, -7.0, 0.7), abs=1e-9)
    assert frame.line.start_s_m == -100.0 and frame.line.end_s_m == pytest.approx(300.0)
    assert frame.to_road(12.0, -7.0) == pytest.approx((0.0, 0.0), abs=1e-9)


# --- polylines -----------------------------------------------------------------------------


def test_a_coarse_polyline_of_an_arc_is_fitted_exactly() -> None:
    radius_m = 300.0
    u = np.arange(0.0, 600.0 + 1e-9, 10.0)  # points every 10 m, as a map would give them
    line = ReferenceLine.from_polyline(np.column_stack(_arc_world(radius_m, u, 0.0 * u)))
    frame = ReferenceLineFrame(line)
    assert line.length_m == pytest.approx(600.0, abs=1e-3)
    s, d = _random_road_points(np.random.default_rng(5), 0.0, 600.0)
    s_back, d_back = frame.to_road_array(*_arc_world(radius_m, s, d))
    assert np.abs(s_back - s).max() <= TOLERANCE_M and np.abs(d_back - d).max() <= TOLERANCE_M
    assert np.allclose(line.curvature_per_m, 1.0 / radius_m, rtol=1e-2)


def test_polyline_duplicates_are_dropped_and_bad_input_rejected() -> None:
    line = ReferenceLine.from_polyline([[0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
    assert line.length_m == pytest.approx(20.0) and np.allclose(line.y_m, 0.0)
    with pytest.raises(ConfigError, match="2 distinct points"):
        ReferenceLine.from_polyline([[1.0, 1.0], [1.0, 1.0]])
    with pytest.raises(ConfigError, match="finite N x 2"):
        ReferenceLine.from_polyline([[0.0, 0.0], [math.nan, 1.0]])


@st.composite
def smooth_lines(draw) -> ReferenceLine:
    """Lines of bounded curvature (radius >= 100 m) turning at most 3 rad in total."""
    pieces = draw(st.integers(1, 5))
    lengths = [draw(st.floats(30.0, 150.0)) for _ in range(pieces)]
    stations = np.concatenate(([0.0], np.cumsum(lengths)))
    budget = 3.0 / stations[-1]  # mean |kappa| that turns 3 rad over the line
    bound = min(0.01, budget)
    curvatures = tuple(draw(st.floats(-bound, bound)) for _ in stations)
    placement = Placement(
        draw(st.floats(-1e3, 1e3)),
        draw(st.floats(-1e3, 1e3)),
        draw(st.floats(-math.pi, math.pi)),
        0.0,
        float(stations[-1]),
    )
    return line_from_profile(CurvatureProfile(tuple(stations), curvatures), placement)


@settings(max_examples=60, deadline=None)
@given(truth_line=smooth_lines(), step_m=st.floats(2.0, 10.0), seed=st.integers(0, 2**16))
def test_random_smooth_polylines_project_within_tolerance(
    truth_line: ReferenceLine, step_m: float, seed: int
) -> None:
    truth = ReferenceLineFrame(truth_line)
    count = max(2, int(round(truth_line.length_m / step_m)) + 1)
    stations = np.linspace(truth_line.start_s_m, truth_line.end_s_m, count)
    points = np.column_stack(truth.to_world_array(stations, 0.0)[:2])
    fitted = ReferenceLineFrame(ReferenceLine.from_polyline(points))
    s, d = _random_road_points(np.random.default_rng(seed), 0.0, truth_line.length_m, 300)
    x, y, _ = truth.to_world_array(s, d)
    s_back, d_back = fitted.to_road_array(x, y)
    assert np.abs(s_back - s).max() <= TOLERANCE_M
    assert np.abs(d_back - d).max() <= TOLERANCE_M
    x_back, y_back, _ = fitted.to_world_array(s_back, d_back)
    assert np.hypot(x_back - x, y_back - y).max() <= TOLERANCE_M  # round trip on the fit


# --- API -----------------------------------------------------------------------------------


def test_vectorised_and_scalar_methods_agree() -> None:
    frame = ReferenceLineFrame(s_curve_line(-200.0, Placement(1.0, 2.0, 0.4, -60.0, 600.0)))
    rng = np.random.default_rng(6)
    s, d = _random_road_points(rng, -100.0, 580.0, 200)
    x, y, yaw = frame.to_world_array(s, d)
    s_arr, d_arr = frame.to_road_array(x, y)
    vx, vy = rng.normal(0.0, 10.0, (2, s.size))
    along, lateral = frame.velocity_to_road_array(s, vx, vy)
    heading, curvature = frame.heading_array(s), frame.curvature_array(s)
    for i in range(s.size):
        assert frame.to_world(s[i], d[i]) == pytest.approx((x[i], y[i], yaw[i]), abs=1e-9)
        assert frame.to_road(x[i], y[i]) == pytest.approx((s_arr[i], d_arr[i]), abs=1e-9)
        assert frame.road_heading_rad(s[i]) == pytest.approx(heading[i], abs=1e-12)
        assert frame.curvature_per_m(s[i]) == pytest.approx(curvature[i], abs=1e-15)
        assert frame.velocity_to_road(s[i], vx[i], vy[i]) == pytest.approx(
            (along[i], lateral[i]), abs=1e-9
        )
    grid_s, grid_d = np.meshgrid(s[:5], d[:4])  # any shape, broadcast
    gx, gy, _ = frame.to_world_array(grid_s, grid_d)
    back_s, back_d = frame.to_road_array(gx, gy)
    assert back_s.shape == (4, 5) and np.allclose(back_s, grid_s) and np.allclose(back_d, grid_d)


def _old_straight_to_road(frame: StraightRoadFrame, x: float, y: float) -> tuple[float, float]:
    dx, dy = x - frame.origin_x_m, y - frame.origin_y_m
    c, s = math.cos(frame.heading_rad), math.sin(frame.heading_rad)
    return dx * c + dy * s, -dx * s + dy * c


def test_straight_frame_is_unchanged_and_its_arrays_are_bit_identical() -> None:
    frame = StraightRoadFrame(13.5, -4.25, 0.61, "odom")
    rng = np.random.default_rng(7)
    x, y = rng.uniform(-500.0, 500.0, (2, 100))
    s_arr, d_arr = frame.to_road_array(x, y)
    wx, wy, wyaw = frame.to_world_array(s_arr, d_arr)
    along, lateral = frame.velocity_to_road_array(s_arr, x, y)
    for i in range(x.size):
        s, d = frame.to_road(float(x[i]), float(y[i]))
        assert (s, d) == _old_straight_to_road(frame, float(x[i]), float(y[i]))
        assert (s_arr[i], d_arr[i]) == (s, d)
        assert (wx[i], wy[i], wyaw[i]) == frame.to_world(s, d)
        assert (along[i], lateral[i]) == frame.velocity_to_road(s, float(x[i]), float(y[i]))
    assert frame.to_world(10.0, 2.0) == (
        13.5 + 10.0 * math.cos(0.61) - 2.0 * math.sin(0.61),
        -4.25 + 10.0 * math.sin(0.61) + 2.0 * math.cos(0.61),
        0.61,
    )
    assert np.all(frame.heading_array(s_arr) == 0.61) and np.all(frame.curvature_array(s_arr) == 0)


def test_a_straight_reference_line_agrees_with_the_straight_frame() -> None:
    straight = StraightRoadFrame(5.0, 6.0, -1.2)
    line = ReferenceLineFrame(straight_line(Placement(5.0, 6.0, -1.2, -100.0, 400.0)))
    rng = np.random.default_rng(8)
    s, d = _random_road_points(rng, -100.0, 300.0, 500)
    x, y, _ = straight.to_world_array(s, d)
    assert np.allclose(np.column_stack(line.to_road_array(x, y)), np.column_stack((s, d)))


def test_velocity_projection_on_a_curve() -> None:
    radius_m = 300.0
    frame = ReferenceLineFrame(arc_line(radius_m, Placement(length_m=500.0)))
    s, d = np.array([0.0, 100.0, 250.0]), np.array([0.0, 3.5, -2.0])
    theta = s / radius_m  # exact road heading there
    along_mps, lateral_mps = 12.0, -0.8
    vx = along_mps * np.cos(theta) - lateral_mps * np.sin(theta)
    vy = along_mps * np.sin(theta) + lateral_mps * np.cos(theta)
    s_proj, _ = frame.to_road_array(*_arc_world(radius_m, s, d))
    along, lateral = frame.velocity_to_road_array(s_proj, vx, vy)
    assert np.allclose(along, along_mps, atol=1e-6) and np.allclose(
        lateral, lateral_mps, atol=1e-6
    )
    straight_along, _ = StraightRoadFrame().velocity_to_road(100.0, vx[1], vy[1])
    assert straight_along < along_mps - 0.3  # the straight frame would lose this speed


@pytest.mark.parametrize("radius_m", [100.0, 300.0, -500.0])
def test_curvature_of_an_arc_is_one_over_its_radius(radius_m: float) -> None:
    frame = ReferenceLineFrame(arc_line(radius_m, Placement(length_m=200.0)))
    assert np.allclose(frame.curvature_array(np.linspace(0.0, 200.0, 77)), 1.0 / radius_m)
    clothoid = ReferenceLineFrame(clothoid_line(0.0, 1.0 / radius_m, Placement(length_m=200.0)))
    assert clothoid.curvature_per_m(100.0) == pytest.approx(0.5 / radius_m)


def test_curvature_speed_limit() -> None:
    assert curvature_speed_limit_mps(1.0 / 300.0, 2.0) == pytest.approx(math.sqrt(600.0))
    assert curvature_speed_limit_mps(-1.0 / 300.0, 2.0) == pytest.approx(math.sqrt(600.0))
    assert curvature_speed_limit_mps(0.0) == CURVE_SPEED_CAP_MPS
    limits = curvature_speed_limit_mps(np.array([0.0, 0.01, 1e-6]), 3.0, 40.0)
    assert limits == pytest.approx([40.0, math.sqrt(300.0), 40.0])
    config = CurvatureSpeedConfig()
    assert not config.enabled and config.max_lateral_accel_mps2 == DEFAULT_MAX_LATERAL_ACCEL_MPS2
    with pytest.raises(ConfigError, match="curvature_speed.max_lateral_accel_mps2"):
        CurvatureSpeedConfig(max_lateral_accel_mps2=0.0)


def test_window_and_reanchoring_keep_the_geometry() -> None:
    frame = ReferenceLineFrame(s_curve_line(250.0, Placement(start_s_m=-100.0, length_m=900.0)))
    part = frame.line.window(120.0, 380.0)
    assert part.start_s_m <= 120.0 and part.end_s_m >= 380.0 and part.length_m < 270.0
    s = np.linspace(120.0, 380.0, 50)
    assert np.allclose(np.column_stack(part.evaluate(s)), np.column_stack(frame.line.evaluate(s)))
    shifted = ReferenceLineFrame(part.reanchored(0.0))
    x, y, _ = frame.to_world_array(s, 2.0)
    s_new, d_new = shifted.to_road_array(x, y)
    assert np.allclose(s_new, s - part.start_s_m) and np.allclose(d_new, 2.0)
    with pytest.raises(ConfigError):
        frame.line.window(10.0, 10.0)


def test_placing_a_frame_moves_it_rigidly() -> None:
    frame = ReferenceLineFrame(arc_line(-400.0, Placement(length_m=300.0)))
    placed = frame.placed(100.0, -50.0, 0.5, "odom")
    assert placed.frame_id == "odom"
    x, y, yaw = frame.to_world(150.0, 1.5)
    px, py, pyaw = placed.to_world(150.0, 1.5)
    c, s = math.cos(0.5), math.sin(0.5)
    assert (px, py) == pytest.approx((100.0 + c * x - s * y, -50.0 + s * x + c * y))
    assert math.cos(pyaw - yaw - 0.5) == pytest.approx(1.0)
    straight = StraightRoadFrame(3.0, 0.0, 0.0).placed(1.0, 1.0, math.pi / 2, "map")
    assert (straight.origin_x_m, straight.origin_y_m) == pytest.approx((1.0, 4.0))
    assert straight.heading_rad == pytest.approx(math.pi / 2)


def test_non_finite_input_gives_nan_not_an_error() -> None:
    frame = ReferenceLineFrame(arc_line(300.0, Placement(length_m=300.0)))
    assert all(math.isnan(v) for v in frame.to_road(math.nan, 1.0) + frame.to_road(math.inf, 0.0))
    assert all(math.isnan(v) for v in frame.to_world(math.inf, 0.0))
    s, d = frame.to_road_array(np.array([10.0, np.nan, np.inf]), np.array([0.0, 0.0, 1.0]))
    assert (
        s[0] == pytest.approx(300.0 * math.atan2(10.0, 300.0))
        and np.isnan(s[1:]).all()
        and np.isnan(d[1:]).all()
    )
    x, _, _ = frame.to_world_array(np.array([np.nan, 10.0]), 0.0)
    assert np.isnan(x[0]) and x[1] == pytest.approx(frame.to_world(10.0, 0.0)[0])


def test_equal_geometry_compares_equal() -> None:
    a = arc_line(300.0, Placement(length_m=100.0))
    assert a == arc_line(300.0, Placement(length_m=100.0)) and hash(a) == hash(a.reanchored(0.0))
    assert a != arc_line(301.0, Placement(length_m=100.0)) and a != a.reanchored(1.0)
