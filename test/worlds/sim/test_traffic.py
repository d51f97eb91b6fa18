"""World traffic mechanics: IDM following, MOBIL lane changes, lane ends, turning, reacting to the
ego."""

from __future__ import annotations

import numpy as np

from cormcts_ros.planner import Intersection
from cormcts_ros.worlds.scenario import VehicleSpec
from cormcts_ros.worlds.sim import Body, IdmParams, Traffic, WorldConfig
from cormcts_ros.worlds.sim.idm import idm_accel
from cormcts_ros.worlds.sim.mobil import MobilInputs, mobil_accepts
from support.sim_worlds import road

DT = 0.1
FAR_BEHIND = Body(-1000.0, 0.0, 0.0, 4.5, 1.8, 0)  # an ego that interacts with nobody


def run(traffic: Traffic, seconds: float, ego=lambda t, tr: FAR_BEHIND, each=None) -> None:
    for k in range(int(round(seconds / DT))):
        t = k * DT
        traffic.step(t, DT, ego(t, traffic))
        if each is not None:
            each(t + DT, traffic)


def test_idm_free_road_accelerates_to_desired_speed_and_stops_behind_standing_leader() -> None:
    p = IdmParams()
    assert idm_accel(5.0, 10.0, np.inf, 0.0, p) > 0.0
    assert abs(float(idm_accel(10.0, 10.0, np.inf, 0.0, p))) < 1e-9
    assert (
        float(idm_accel(10.0, 10.0, 5.0, 0.0, p)) == -p.max_decel_mps2
    )  # clipped to the braking limit


def test_idm_follower_settles_behind_slow_lead_at_its_speed() -> None:
    vehicles = (VehicleSpec(1, 0.0, 0, 12.0), VehicleSpec(2, 60.0, 0, 5.0, role="lead"))
    traffic = Traffic(road(lanes=1), vehicles, WorldConfig(), np.random.default_rng(0))
    run(traffic, 60.0)
    follower, lead = traffic.index_of(1), traffic.index_of(2)
    gap = traffic.s_m[lead] - traffic.s_m[follower] - 4.5
    assert abs(traffic.speed_mps[follower] - 5.0) < 0.1
    assert abs(traffic.speed_mps[lead] - 5.0) < 1e-6  # the lead keeps its set speed
    p = WorldConfig().idm
    assert (
        p.min_gap_m + 5.0 * p.time_headway_s <= gap <= 1.5 * (p.min_gap_m + 5.0 * p.time_headway_s)
    )


def test_idm_traffic_brakes_for_the_ego_as_a_leader() -> None:
    """The world reacts to the ego: a vehicle behind a slow ego slows down to the ego's speed."""
    vehicles = (VehicleSpec(1, 0.0, 0, 12.0),)
    traffic = Traffic(road(lanes=1), vehicles, WorldConfig(), np.random.default_rng(0))
    ego_s = {"s": 50.0}

    def ego(t: float, tr: Traffic) -> Body:
        ego_s["s"] += 4.0 * DT
        return Body(ego_s["s"], 0.0, 4.0, 4.5, 1.8, 0)

    run(traffic, 40.0, ego)
    assert abs(traffic.speed_mps[0] - 4.0) < 0.2
    assert ego_s["s"] - traffic.s_m[0] > 4.5


def test_mobil_rules() -> None:
    p = WorldConfig().mobil
    gain = MobilInputs(own_now=-1.0, own_after=0.5)
    assert mobil_accepts(gain, to_right=False, mandatory=False, params=p)
    assert not mobil_accepts(
        MobilInputs(0.0, 0.1), to_right=False, mandatory=False, params=p
    )  # below threshold
    unsafe = MobilInputs(-1.0, 1.0, new_follower_now=0.0, new_follower_after=-5.0)
    assert not mobil_accepts(unsafe, to_right=False, mandatory=True, params=p)
    assert mobil_accepts(MobilInputs(0.0, -0.5), to_right=True, mandatory=True, params=p)


def test_mobil_overtakes_a_slow_lead_when_the_left_lane_is_free() -> None:
    vehicles = (VehicleSpec(1, 0.0, 0, 13.0), VehicleSpec(2, 40.0, 0, 5.0, role="lead"))
    traffic = Traffic(road(lanes=2), vehicles, WorldConfig(), np.random.default_rng(0))
    run(traffic, 30.0)
    car, lead = traffic.index_of(1), traffic.index_of(2)
    assert traffic.lane_changes >= 1
    assert traffic.s_m[car] > traffic.s_m[lead] + 20.0  # it passed the lead
    assert traffic.lane[lead] == 0 and traffic.d_m[lead] == 0.0  # the lead never changes lanes
    assert traffic.traffic_collisions == 0


def test_mobil_waits_for_a_safe_gap() -> None:
    """A fast car coming up in the left lane: the slow-lead follower changes only once it has
    passed."""
    vehicles = (
        VehicleSpec(1, 0.0, 0, 13.0),
        VehicleSpec(2, 25.0, 0, 5.0, role="lead"),
        VehicleSpec(3, -8.0, 1, 13.9),
    )
    traffic = Traffic(road(lanes=2), vehicles, WorldConfig(), np.random.default_rng(0))
    seen: list[tuple[float, float, int]] = []
    run(
        traffic,
        20.0,
        each=lambda t, tr: seen.append(
            (tr.s_m[tr.index_of(1)], tr.s_m[tr.index_of(3)], int(tr.lane[tr.index_of(1)]))
        ),
    )
    first_change = next(k for k, (_, _, lane) in enumerate(seen) if lane == 1)
    car_s, fast_s, _ = seen[first_change]
    assert fast_s - car_s > 4.5  # the fast car was ahead when the change started
    assert traffic.traffic_collisions == 0


def test_vehicle_waits_at_its_lane_end_until_the_gap_opens_then_merges() -> None:
    vehicles = (VehicleSpec(1, 20.0, 1, 10.0),)
    traffic = Traffic(
        road(lanes=2, ends={1: 100.0}), vehicles, WorldConfig(), np.random.default_rng(0)
    )
    blocking = {"on": True}

    def ego(t: float, tr: Traffic) -> Body:  # the ego drives beside it, then leaves far ahead
        if blocking["on"]:
            return Body(float(tr.s_m[0]), 0.0, float(tr.speed_mps[0]), 4.5, 1.8, 0)
        return Body(5000.0, 0.0, 0.0, 4.5, 1.8, 0)

    run(traffic, 40.0, ego)
    front = traffic.s_m[0] + 2.25
    assert 90.0 < front <= 100.0 and traffic.speed_mps[0] < 0.05  # standing at the lane end
    assert traffic.lane[0] == 1
    blocking["on"] = False
    run(traffic, 30.0, ego)
    assert traffic.lane[0] == 0 and traffic.d_m[0] == 0.0  # merged
    assert traffic.s_m[0] > 150.0  # and drove on


def test_turning_vehicles_leave_at_the_stop_line() -> None:
    inter = Intersection(100.0, 1)
    vehicles = (VehicleSpec(1, 50.0, 1, 8.0, role="lead"), VehicleSpec(2, 40.0, 0, 8.0))
    traffic = Traffic(
        road(lanes=2, ends={1: 100.0}, intersection=inter),
        vehicles,
        WorldConfig(),
        np.random.default_rng(0),
    )
    run(traffic, 10.0)
    assert traffic.index_of(1) is None  # turned left and left the world
    assert traffic.index_of(2) is not None and traffic.s_m[traffic.index_of(2)] > 100.0


def test_overlapping_traffic_is_counted_once_per_new_pair() -> None:
    """Two vehicles placed overlapping count as one traffic collision, not one per step."""
    vehicles = (
        VehicleSpec(1, 0.0, 0, 5.0, role="lead"),
        VehicleSpec(2, 2.0, 0, 5.0, role="lead"),
        VehicleSpec(3, 50.0, 0, 5.0, role="lead"),
    )
    traffic = Traffic(road(lanes=1), vehicles, WorldConfig(), np.random.default_rng(0))
    run(traffic, 1.0)
    assert traffic.traffic_collisions == 1
