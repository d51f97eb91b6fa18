"""Lane-change and speed-command metrics on crafted decision sequences."""

from __future__ import annotations

import pytest

from cormcts_ros.planner import Maneuver
from cormcts_ros.worlds.maneuver_metrics import (
    LaneChangeEvent,
    aggregate_maneuver_metrics,
    lane_change_reversals,
    maneuver_metrics,
    max_abs_jerk_mps3,
    speed_command_changes_per_min,
)

LEFT, RIGHT = 1, -1
ACC, HOLD, DEC, STOP = (
    Maneuver.KEEP_LANE_ACCELERATE,
    Maneuver.KEEP_LANE_SAME_SPEED,
    Maneuver.KEEP_LANE_DECELERATE,
    Maneuver.STOP,
)
CLL, CLR = Maneuver.CHANGE_LANE_LEFT, Maneuver.CHANGE_LANE_RIGHT


def test_a_change_back_within_10_s_is_a_reversal_at_11_s_it_is_not() -> None:
    assert lane_change_reversals([LaneChangeEvent(5.0, LEFT), LaneChangeEvent(15.0, RIGHT)]) == 1
    assert lane_change_reversals([LaneChangeEvent(5.0, LEFT), LaneChangeEvent(16.0, RIGHT)]) == 0
    # the same direction twice is no reversal; A -> B -> A twice is two
    assert lane_change_reversals([LaneChangeEvent(0.0, LEFT), LaneChangeEvent(3.0, LEFT)]) == 0
    weave = [LaneChangeEvent(t, d) for t, d in ((0.0, LEFT), (4.0, RIGHT), (8.0, LEFT))]
    assert lane_change_reversals(weave) == 2
    assert lane_change_reversals(list(reversed(weave))) == 2  # order of the list is irrelevant
    with pytest.raises(ValueError):
        LaneChangeEvent(0.0, 0)


def test_speed_command_changes_per_minute() -> None:
    # 30 s of decisions: ACC ACC HOLD HOLD DEC (CLL: merge speed) CLR (same command) STOP
    stream = [ACC, ACC, HOLD, HOLD, DEC, CLL, CLR, STOP]
    # changes: ACC->HOLD, HOLD->DEC, DEC->merge, merge->STOP = 4 in 0.5 min
    assert speed_command_changes_per_min(stream, 30.0) == pytest.approx(8.0)
    assert speed_command_changes_per_min([HOLD] * 10, 60.0) == 0.0
    assert speed_command_changes_per_min([], 60.0) is None  # no decisions (SUMO's driver)


def test_max_jerk_and_the_episode_keys() -> None:
    assert max_abs_jerk_mps3([0.0, 0.5, -1.0, -1.0], 0.1) == pytest.approx(15.0)
    assert max_abs_jerk_mps3([1.0], 0.1) == 0.0
    events = [LaneChangeEvent(2.0, LEFT), LaneChangeEvent(9.0, RIGHT)]
    record = maneuver_metrics(events, 1, [ACC, CLL, HOLD, CLR], 60.0, [0.0, 1.0], 0.1)
    assert record == {
        "lane_change_starts": 2,
        "lane_change_aborts": 1,
        "lane_change_reversals": 1,
        "speed_command_changes_per_min": pytest.approx(3.0),
        "max_abs_jerk_mps3": pytest.approx(10.0),
    }
    other = dict(record, lane_change_reversals=0, speed_command_changes_per_min=None)
    row = aggregate_maneuver_metrics([record, other, {"outcome": "error"}])
    assert row["lane_change_reversals"] == 1 and row["lane_change_aborts"] == 2
    assert row["lane_change_reversals_per_100_episodes"] == pytest.approx(50.0)
    assert row["speed_command_changes_per_min"] == pytest.approx(3.0)
    assert row["lane_change_starts_per_episode"] == 2.0
