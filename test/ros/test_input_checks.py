"""The node's input checks at topic level (in process): one bad object is dropped while the
others are planned around, implausible egos, header stamps against the node clock, clock
jumps and a missing ``/clock`` under ``use_sim_time``."""

from __future__ import annotations

import math
from typing import Any

import pytest

from cormcts_ros.planner import Agent, EgoState
from msg_adapters import Level, status_level, status_values
from support.planner_harness import FAST, FEED_PERIOD_S, Harness

pytestmark = pytest.mark.ros

SIM_START_NS = 1_000_000_000_000  # [ns] the simulated clock starts at 1000 s
CLOCK_STEP_NS = 20_000_000  # [ns] /clock advances this much per 20 ms of wall time (RTF 1)


class SimClock:
    """Publishes /clock from a test node: advancing, paused, or jumped."""

    def __init__(self, harness: Harness) -> None:
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock

        self.now_ns = SIM_START_NS
        self.running = True
        self.publishing = True
        node = harness.feeder
        self._msg_type = Clock
        self._pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        node.create_timer(CLOCK_STEP_NS / 1e9, self._tick)

    def _tick(self) -> None:
        if self.running:
            self.now_ns += CLOCK_STEP_NS
        if self.publishing:
            msg = self._msg_type()
            msg.clock.sec, msg.clock.nanosec = divmod(self.now_ns, 1_000_000_000)
            self._pub.publish(msg)


def _problems(values: dict[str, Any]) -> str:
    return " | ".join(values["problems"])


# --- per-object validation -----------------------------------------------------------------


def _spoil_object(fault: str) -> Any:
    """A corruption of the object list's second object (id 2), by fault name."""

    def spoil(msg: Any) -> None:
        marker = msg.markers[2]
        if fault == "duplicate_id":
            marker.id = 1
        elif fault == "wrong_frame":
            marker.header.frame_id = "odom"
        elif fault == "implausible_size":
            marker.scale.x = marker.scale.y = 1e6
        elif fault == "implausible_speed":
            marker.points[0].x = 1e6
        elif fault == "implausible_position":
            marker.pose.position.x = 1e300
        elif fault == "non_finite":
            marker.pose.position.y = math.nan

    return spoil


@pytest.mark.ros_args(FAST)
@pytest.mark.parametrize(
    "fault",
    [
        "duplicate_id",
        "wrong_frame",
        "implausible_size",
        "implausible_speed",
        "implausible_position",
        "non_finite",
    ],
)
def test_one_bad_object_is_dropped_and_the_rest_planned_around(
    harness: Harness, fault: str
) -> None:
    harness.agents = [Agent(1, 30.0, 0.0, 5.0), Agent(2, 60.0, 3.5, 5.0), Agent(3, 90.0, 0.0, 5.0)]
    harness.corrupt_objects = _spoil_object(fault)
    values = harness.wait_level(Level.WARN, count=3)
    last = values[-1]
    assert not last["fallback"] and last["nodes"] > 1  # planned, not the input fallback
    assert last["objects"] == 2  # the two good objects
    assert f"1 of 3 objects dropped ({fault}: 1)" in _problems(last)
    status = harness.last_status()
    assert status_level(status) is Level.WARN and fault in status.message
    assert int(status_values(status)[f"dropped_{fault}"]) == 1  # per message

    def dropped_total() -> int:
        return int(status_values(harness.last_status())["objects_dropped_total"])

    assert harness.wait_for(lambda: dropped_total() >= 2), dropped_total()  # summed over messages
    harness.corrupt_objects = None  # the object is good again: OK
    assert harness.wait_level(Level.OK)[-1]["objects"] == 3


@pytest.mark.ros_args(FAST + ["-p", "input.max_objects:=3"])
def test_relevance_filter_keeps_the_nearest_objects(harness: Harness) -> None:
    harness.agents = [Agent(i, 25.0 * i - 100.0, 3.5, 5.0) for i in range(1, 20)]
    harness.agents.append(Agent(99, 2000.0, 0.0, 5.0))  # far beyond the horizon
    values = harness.wait_level(Level.OK, count=2)
    assert values[-1]["objects"] == 3
    diag = status_values(harness.last_status())
    assert int(diag["objects_in_message"]) == 20 and int(diag["objects_out_of_range"]) == 17


# --- ego plausibility ----------------------------------------------------------------------


@pytest.mark.ros_args(FAST)
def test_ego_driving_backwards_is_not_planned_from(harness: Harness) -> None:
    harness.wait_level(Level.OK)
    harness.ego = EgoState(0.0, 0.0, -20.0)
    values = harness.wait_level(Level.ERROR)
    assert values[-1]["fallback"] and "driving backwards at -20.00 m/s" in _problems(values[-1])
    assert harness.recorder.maneuvers[-1] != "KEEP_LANE_ACCELERATE"


@pytest.mark.ros_args(FAST)
def test_ego_off_the_known_road_is_an_error_with_the_distance(harness: Harness) -> None:
    harness.wait_level(Level.OK)
    harness.ego = EgoState(0.0, 14.0, 20.0 / 3.6)  # lane_end: two 3.5 m lanes, left edge 5.25 m
    values = harness.wait_level(Level.ERROR)
    assert values[-1]["fallback"]
    assert "the ego is 8.8 m off the known road" in _problems(values[-1])
    assert "off the known road" in harness.last_status().message


@pytest.mark.ros_args(FAST)
def test_ego_position_jump_warns_and_planning_goes_on(harness: Harness) -> None:
    harness.wait_level(Level.OK)
    harness.ego = EgoState(80.0, 0.0, 20.0 / 3.6)  # 80 m in 50 ms: a localization jump
    harness.agents = [Agent(1, 110.0, 0.0, 20.0 / 3.6)]
    assert harness.wait_for(
        lambda: any(
            "position jumped 80.0 m" in _problems(v) and not v["fallback"]
            for _, v in harness.recorder.values[-5:]
        )
    )
    assert harness.wait_level(Level.OK)[-1]["ego"]["s_m"] == pytest.approx(80.0)


# --- stamps ----------------------------------------------------------------------------------


@pytest.mark.ros_args(FAST)
@pytest.mark.parametrize(
    "offset_ns, reason",
    [
        (-2_000_000_000, "stale by its stamp"),  # 2 s old, arriving now
        (3_600_000_000_000, "in the future"),  # 1 h ahead
        (None, "header stamp is zero"),
    ],
)
def test_bad_stamps_are_not_fresh(harness: Harness, offset_ns: int | None, reason: str) -> None:
    clock = harness.feeder.get_clock()
    harness.stamp_ns = (
        (lambda: 0) if offset_ns is None else (lambda: clock.now().nanoseconds + offset_ns)
    )
    values = harness.wait_level(Level.ERROR)
    assert values[-1]["fallback"] and reason in _problems(values[-1])
    harness.stamp_ns = None  # good stamps again (newer, or older than a future one): planning
    assert not harness.wait_level(Level.OK)[-1]["fallback"]


@pytest.mark.ros_args(FAST)
def test_out_of_order_messages_do_not_replace_newer_ones(harness: Harness) -> None:
    harness.wait_level(Level.OK)
    clock = harness.feeder.get_clock()
    flip = {"n": 0}

    def alternate() -> int:  # every other message 1 s in the past
        flip["n"] += 1
        return clock.now().nanoseconds - (1_000_000_000 if flip["n"] % 2 else 0)

    harness.stamp_ns = alternate
    start = len(harness.recorder.values)
    assert harness.wait_for(lambda: len(harness.recorder.values) >= start + 10)
    tail = [v for _, v in harness.recorder.values[start + 2 :]]
    assert all(v["level"] == "OK" for v in tail), [v["problems"] for v in tail]
    assert int(status_values(harness.last_status())["out_of_order_dropped_total"]) > 0


# --- clocks --------------------------------------------------------------------------------


@pytest.mark.ros_args(FAST + ["-p", "cormcts_planner:use_sim_time:=true"])
def test_no_clock_under_sim_time_is_an_error_diagnostic(harness: Harness) -> None:
    assert harness.wait_for(lambda: len(harness.recorder.diagnostics) > 0, 10.0)
    status = harness.last_status()
    assert status_level(status) is Level.ERROR and "no clock" in status.message
    assert not harness.recorder.values  # nothing planned without a clock


@pytest.mark.ros_args(FAST + ["-p", "cormcts_planner:use_sim_time:=true"])
def test_sim_clock_jumps_and_pauses(harness: Harness) -> None:
    sim = SimClock(harness)
    harness.stamp_ns = lambda: sim.now_ns
    values = harness.wait_level(Level.OK, count=3)
    # every stamp the node publishes is on the sim clock, the JSON stamp_ns included
    assert abs(values[-1]["stamp_ns"] - sim.now_ns) < 2_000_000_000
    assert harness.recorder.diagnostics[-1].header.stamp.sec >= SIM_START_NS // 1_000_000_000
    # inputs stop and the clock jumps back 20 s: never OK on the frozen inputs
    harness.feeding = False
    start = len(harness.recorder.values)
    sim.now_ns -= 20_000_000_000
    assert harness.wait_for(lambda: len(harness.recorder.values) >= start + 10)
    after = [v for _, v in harness.recorder.values[start + 1 :]]
    assert all(v["level"] == "ERROR" and v["fallback"] for v in after), after[:2]
    history = [v for _, v in harness.recorder.values[start:]]
    assert any("node clock jumped back" in _problems(v) for v in history)
    assert any("before the node clock jumped back" in _problems(v) for v in after)
    # inputs resume on the new time base: planning resumes
    harness.feeding = True
    assert not harness.wait_level(Level.OK)[-1]["fallback"]
    # a forward jump with inputs stopped: stale, not OK
    harness.feeding = False
    start = len(harness.recorder.values)
    sim.now_ns += 20_000_000_000
    assert harness.wait_for(lambda: len(harness.recorder.values) >= start + 5)
    after = [v for _, v in harness.recorder.values[start + 1 :]]
    assert all(v["level"] == "ERROR" for v in after), after[:2]
    # the clock pauses: the wall-clock watchdog reports it
    sim.running = False
    assert harness.wait_for(lambda: "clock paused" in harness.last_status().message, 10.0), (
        harness.last_status().message
    )
    assert status_level(harness.last_status()) is Level.ERROR
    assert FEED_PERIOD_S > 0
