"""The SUMO -> core adapter: frames, front bumper -> centre, neighbours, the road (with SUMO
running)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from support.sumo import require_sumo

require_sumo()
pytestmark = pytest.mark.sumo

from cormcts_ros.worlds.sumo.harness import SumoEpisode  # noqa: E402
from cormcts_ros.worlds.sumo.networks import NetworkParams, build_network  # noqa: E402
from cormcts_ros.worlds.sumo.perception import (  # noqa: E402
    reading_from_values,
    readings_from_arrays,
    sumo_angle_to_yaw_rad,
)
from cormcts_ros.worlds.sumo.scenarios import episode_spec  # noqa: E402


def test_sumo_angles_become_road_headings() -> None:
    assert sumo_angle_to_yaw_rad(90.0) == pytest.approx(0.0)  # SUMO: clockwise from north
    assert sumo_angle_to_yaw_rad(0.0) == pytest.approx(math.pi / 2)


def test_front_bumper_becomes_the_centre_and_speed_is_projected() -> None:
    network = build_network(NetworkParams("open_road"))
    straight = reading_from_values("a", network, 52.25, 3.5, 90.0, 10.0, 4.5, 1.8, "road", 1)
    assert (straight.s_m, straight.d_m, straight.speed_mps) == pytest.approx((50.0, 3.5, 10.0))
    turning = reading_from_values(
        "b", network, 10.0, 0.0, 60.0, 10.0, 4.0, 1.8, "road", 0
    )  # 30 deg to the left
    assert turning.heading_rad == pytest.approx(math.radians(30.0))
    assert turning.speed_mps == pytest.approx(10.0 * math.cos(math.radians(30.0)))
    assert turning.s_m == pytest.approx(10.0 - 2.0 * math.cos(math.radians(30.0)))


def test_scene_from_a_running_simulation_matches_the_episode_spec() -> None:
    spec = episode_spec("lane_end", seed=0, nominal=True)
    with SumoEpisode(spec) as episode:
        scene = episode.scene()
        assert scene.ego.s_m == pytest.approx(0.0, abs=0.6) and scene.ego.d_m == pytest.approx(
            0.0, abs=1e-6
        )
        assert scene.ego.speed_mps == pytest.approx(spec.ego_speed_mps, abs=0.3)
        (lead,) = scene.agents.to_agents()
        assert lead.s_m == pytest.approx(30.0, abs=1.0) and lead.d_m == pytest.approx(
            0.0, abs=1e-6
        )
        assert lead.speed_mps == pytest.approx(20.0 / 3.6, abs=0.2) and lead.length_m == 4.5
        assert scene.road is episode.network.road and scene.road.lane_end_s_m(1) < 160.0


def test_neighbours_cover_background_traffic_within_the_radius() -> None:
    spec = episode_spec("open_road", seed=3)
    with SumoEpisode(spec) as episode:
        agents = episode.scene().agents
        near = [v for v in (spec.lead, *spec.background) if abs(v.s_m) <= 190.0]
        assert len(agents) >= len(near) >= 2
        assert len(set(agents.ids.tolist())) == len(agents), "agent ids must be unique"


def test_on_a_curved_network_vehicles_are_projected_with_the_reference_line() -> None:
    """exit_curved bends right at R = 300 m: the ego and the lead sit on lane 0's centre."""
    spec = episode_spec("exit_curved", seed=0, nominal=True)
    with SumoEpisode(spec) as episode:
        scene = episode.scene()
        assert scene.ego.s_m == pytest.approx(0.0, abs=0.6)
        assert scene.ego.d_m == pytest.approx(0.0, abs=0.05)
        assert scene.ego.heading_rad == pytest.approx(0.0, abs=0.01)
        (lead,) = scene.agents.to_agents()
        assert lead.s_m == pytest.approx(30.0, abs=1.0) and lead.d_m == pytest.approx(
            0.0, abs=0.05
        )
        assert lead.speed_mps == pytest.approx(20.0 / 3.6, abs=0.2)
        for _ in range(100):  # 10 s along the bend
            episode.step()
        assert episode.reading.d_m == pytest.approx(0.0, abs=0.05)
        x, y = episode.sim.vehicle.getPosition("lead")
        assert math.hypot(x, y) > 30.0 and abs(y) > 1.0, "the lead is off the straight x axis"


def test_one_projection_call_for_all_vehicles_matches_one_by_one() -> None:
    network = build_network(NetworkParams("lane_end_curved"))
    frame = network.frame
    xs, ys, _ = frame.to_world_array(np.array([10.0, 80.0, 150.0]), np.array([0.0, 3.5, 1.0]))
    many = readings_from_arrays(
        ["a", "b", "c"],
        network,
        xs,
        ys,
        np.full(3, 45.0),
        np.full(3, 10.0),
        np.full(3, 4.5),
        np.full(3, 1.8),
        ["approach"] * 3,
        [0, 1, 0],
    )
    for i, reading in enumerate(many):
        one = reading_from_values(
            reading.sumo_id, network, xs[i], ys[i], 45.0, 10.0, 4.5, 1.8, "approach", 0
        )
        assert (one.s_m, one.d_m, one.speed_mps) == pytest.approx(
            (reading.s_m, reading.d_m, reading.speed_mps)
        )


def test_a_neighbour_changing_lanes_is_perceived_with_its_lateral_speed_and_heading() -> None:
    """SUMO's continuous lane change (``--lanechange.duration``) of the lead to the left:
    the agent moves left at SUMO's lateral speed, heading left; before it, both are 0."""
    spec = episode_spec("open_road", seed=0, nominal=True)
    with SumoEpisode(spec) as episode:
        episode.step()
        (lead,) = episode.scene().agents.to_agents()
        assert (lead.lateral_speed_mps, lead.heading_rad) == (0.0, pytest.approx(0.0, abs=1e-9))
        episode.sim.vehicle.setLaneChangeMode("lead", 512)  # let it follow the request
        episode.sim.vehicle.changeLane("lead", 1, 10.0)
        lateral_mps, headings_rad = [], []
        for _ in range(20):  # 2 s of the 3 s change
            episode.step()
            (lead,) = episode.scene().agents.to_agents()
            lateral_mps.append(lead.lateral_speed_mps)
            headings_rad.append(lead.heading_rad)
        duration_s = episode.config.planner.maneuver.lane_change_duration_s
        lane_width_m = episode.network.road.lanes[0].width_m
        assert lateral_mps == pytest.approx([lane_width_m / duration_s] * 20, rel=0.05)
        assert min(headings_rad) > 0.0 and lead.d_m > 1.0
