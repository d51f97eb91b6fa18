"""Maneuver -> SUMO command mapping, checked against a recording stand-in for libsumo (no SUMO
needed)."""

from __future__ import annotations

import pytest

from cormcts_ros.planner import EgoState, Lane, Maneuver, ManeuverConfig, Road
from cormcts_ros.worlds.sumo.actuation import (
    LANE_CHANGE_MODE_PLANNER,
    SPEED_MODE_PLANNER,
    SPEED_MODE_SUMO,
    ManeuverActuator,
)

LIMIT_MPS = 50.0 / 3.6
DT_S = 0.1
M = ManeuverConfig()


class RecordingVehicle:
    """Records the libsumo.vehicle calls the actuator makes."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def __getattr__(self, name: str):
        def record(*args):
            self.calls.append((name, *args))

        return record


class FakeSim:
    def __init__(self) -> None:
        self.vehicle = RecordingVehicle()


@pytest.fixture
def actuator() -> ManeuverActuator:
    road = Road((Lane(3.5, LIMIT_MPS), Lane(3.5, LIMIT_MPS, end_s_m=160.0)))
    return ManeuverActuator(FakeSim(), "ego", road, ManeuverConfig(), request_hold_s=0.5)


def test_engage_sets_the_documented_modes_and_not_31(actuator: ManeuverActuator) -> None:
    actuator.engage()
    calls = actuator.sim.vehicle.calls
    assert ("setLaneChangeMode", "ego", LANE_CHANGE_MODE_PLANNER) in calls
    assert ("setSpeedMode", "ego", SPEED_MODE_PLANNER) in calls
    assert SPEED_MODE_PLANNER & 1 == 0, "bit 0 (safe speed) would hide rear-end collisions"
    assert SPEED_MODE_PLANNER != 31
    assert LANE_CHANGE_MODE_PLANNER & 0xFF == 0, (
        "bits 0-7: SUMO must make no lane change of its own"
    )
    assert (LANE_CHANGE_MODE_PLANNER >> 8) & 3 == 1, (
        "bits 8-9 = 1: requests refused only on overlap"
    )


def test_release_hands_the_ego_back_to_sumo(actuator: ManeuverActuator) -> None:
    actuator.engage()
    actuator.release()
    calls = actuator.sim.vehicle.calls
    assert ("setSpeedMode", "ego", SPEED_MODE_SUMO) in calls and ("setSpeed", "ego", -1.0) in calls
    assert not actuator.engaged


def test_lane_change_left_requests_the_left_lane_for_one_hold(actuator: ManeuverActuator) -> None:
    actuator.command(Maneuver.CHANGE_LANE_LEFT, EgoState(10.0, 0.0, 5.0))
    assert actuator.sim.vehicle.calls == [("changeLane", "ego", 1, 0.5)]


def test_lane_change_into_no_lane_sends_no_request(actuator: ManeuverActuator) -> None:
    actuator.command(Maneuver.CHANGE_LANE_RIGHT, EgoState(10.0, 0.0, 5.0))
    assert actuator.sim.vehicle.calls == []


def test_running_lane_change_is_not_re_requested(actuator: ManeuverActuator) -> None:
    actuator.command(Maneuver.CHANGE_LANE_LEFT, EgoState(10.0, 1.9, 5.0))  # between the lanes
    assert actuator.sim.vehicle.calls == []


@pytest.mark.parametrize(
    ("maneuver", "speed_mps", "expected_mps"),
    [
        (Maneuver.KEEP_LANE_ACCELERATE, 5.0, 5.0 + M.accel_mps2 * DT_S),
        (Maneuver.KEEP_LANE_ACCELERATE, LIMIT_MPS, LIMIT_MPS),  # capped at the limit
        (Maneuver.KEEP_LANE_DECELERATE, 5.0, 5.0 - M.decel_mps2 * DT_S),
        (Maneuver.STOP, 5.0, 5.0 - M.stop_decel_mps2 * DT_S),
        (Maneuver.STOP, 0.1, 0.0),  # not below standstill
        (Maneuver.CHANGE_LANE_LEFT, 5.0, 5.0 + M.lane_change_accel_mps2 * DT_S),
    ],
)
def test_speed_follows_the_core_kinematics(
    actuator: ManeuverActuator, maneuver: Maneuver, speed_mps: float, expected_mps: float
) -> None:
    actuator.command(maneuver, EgoState(10.0, 0.0, speed_mps))
    assert actuator.step(speed_mps, DT_S) == pytest.approx(expected_mps)
    assert actuator.sim.vehicle.calls[-1] == ("setSpeed", "ego", pytest.approx(expected_mps))


def test_same_speed_holds_the_speed_at_the_decision(actuator: ManeuverActuator) -> None:
    actuator.command(Maneuver.KEEP_LANE_SAME_SPEED, EgoState(10.0, 0.0, 7.0))
    assert actuator.speed_command_mps(6.5, DT_S) == pytest.approx(7.0)


def test_lane_changes_ask_for_the_sumo_lane_of_the_band(actuator: ManeuverActuator) -> None:
    """On an edge whose lane 0 is band 1 (an added lane starts further on, on the right)."""
    actuator.set_edge_bands(1)
    ego = EgoState(50.0, 3.5, 10.0)  # band 1 = SUMO lane 0 of this edge
    assert not actuator.command(Maneuver.CHANGE_LANE_RIGHT, ego), "band 0 is not on this edge"
    assert actuator.command(Maneuver.CHANGE_LANE_LEFT, ego) is False  # no band 2 on this road
    three = ManeuverActuator(
        FakeSim(), "ego", Road((Lane(), Lane(), Lane())), ManeuverConfig(), request_hold_s=0.5
    )
    three.set_edge_bands(1)
    assert three.command(Maneuver.CHANGE_LANE_LEFT, ego)
    assert ("changeLane", "ego", 1, 0.5) in three.sim.vehicle.calls
