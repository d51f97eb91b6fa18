"""Who was at fault in a collision: every world's rule (cormcts_ros.worlds.fault)."""

from __future__ import annotations

import math

import pytest

from cormcts_ros.worlds.fault import (
    BRAKE_WINDOW_S,
    CUT_IN_RESPONSIBILITY_S,
    REAR_END_MAX_EGO_DECEL_MPS2,
    EgoAtImpact,
    EgoMotionMemory,
    OtherAtImpact,
    classify_collision,
)


def ego(**kw) -> EgoAtImpact:
    base = dict(
        s_m=100.0,
        d_m=0.0,
        lateral_speed_mps=0.0,
        changing_lane=False,
        hardest_braking_mps2=1.0,
        since_lane_change_s=math.inf,
    )
    return EgoAtImpact(**{**base, **kw})


def other(**kw) -> OtherAtImpact:
    base = dict(s_m=95.5, d_m=0.0, lateral_speed_mps=0.0, reacts_to_ego=False)
    return OtherAtImpact(**{**base, **kw})


@pytest.mark.parametrize(
    "ego_state, other_state, expected",
    [
        # changing lanes (to the left, d 3.5): hit from the target lane's side, or from ahead
        (ego(changing_lane=True, target_d_m=3.5), other(d_m=1.0), ("ego_lane_change", True)),
        (ego(changing_lane=True, target_d_m=3.5), other(s_m=104.0), ("ego_lane_change", True)),
        (ego(lateral_speed_mps=0.5), other(d_m=0.5), ("ego_lane_change", True)),
        # ... or by a follower moving toward the target lane too
        (
            ego(changing_lane=True, d_m=1.0, target_d_m=3.5),
            other(d_m=0.2, lateral_speed_mps=0.8),
            ("ego_lane_change", True),
        ),
        # a follower in the lane the ego leaves ran into it: as if it had kept its lane
        (
            ego(changing_lane=True, d_m=1.0, target_d_m=3.5),
            other(d_m=0.0),
            ("rear_ended", False),
        ),
        (
            ego(changing_lane=True, d_m=1.0, target_d_m=3.5, hardest_braking_mps2=5.0),
            other(d_m=0.0),
            ("ego_hard_brake", True),
        ),
        (ego(), other(s_m=104.0, d_m=-1.5, lateral_speed_mps=0.8), ("other_cut_in", False)),
        # moving sideways away from the ego is not a cut-in: it was ahead, the ego ran into it
        (ego(), other(s_m=104.0, d_m=-1.5, lateral_speed_mps=-0.8), ("ego_rear_end", True)),
        (ego(), other(s_m=104.0), ("ego_rear_end", True)),
        (
            ego(since_lane_change_s=1.5, since_lane_change_start_s=4.5),
            other(),
            ("ego_cut_in", True),
        ),
        # ... not when the follower changed into that lane itself since the ego's change began
        (
            ego(since_lane_change_s=1.5, since_lane_change_start_s=4.5),
            other(since_lane_change_s=2.0),
            ("rear_ended", False),
        ),
        (
            ego(since_lane_change_s=1.5, since_lane_change_start_s=4.5),
            other(since_lane_change_s=6.0),  # it changed lanes before the ego did
            ("ego_cut_in", True),
        ),
        (
            ego(hardest_braking_mps2=REAR_END_MAX_EGO_DECEL_MPS2 + 1.0),
            other(),
            ("ego_hard_brake", True),
        ),
        (ego(hardest_braking_mps2=REAR_END_MAX_EGO_DECEL_MPS2), other(), ("rear_ended", False)),
        (
            ego(since_lane_change_s=2.0 * CUT_IN_RESPONSIBILITY_S),
            other(reacts_to_ego=True),
            ("rear_ended_reactive", False),
        ),
    ],
)
def test_collision_classification(ego_state, other_state, expected) -> None:
    assert classify_collision(ego_state, other_state) == expected


def test_ego_memory_keeps_the_hardest_recent_braking_and_the_last_lane_change() -> None:
    memory = EgoMotionMemory()
    assert memory.hardest_braking_mps2() == 0.0 and memory.since_lane_change_s(5.0) == math.inf
    dt = 0.1
    steps = [(-6.0, True), (-2.0, True)] + [(-1.0, False)] * 4
    for k, (accel, changing) in enumerate(steps):
        memory.update(k * dt, accel, changing)
        if k < 2:  # a lane change in progress has not ended
            assert memory.since_lane_change_s(k * dt) == math.inf
            assert memory.since_lane_change_start_s(k * dt) == math.inf
    assert memory.hardest_braking_mps2() == pytest.approx(6.0)
    assert memory.since_lane_change_s(5 * dt) == pytest.approx(3 * dt)  # it ended at 2 dt
    assert memory.since_lane_change_start_s(5 * dt) == pytest.approx(5 * dt)  # began at 0
    memory.update(6 * dt, 0.0, True)  # a new change under way: the completed one still counts
    assert memory.since_lane_change_start_s(6 * dt) == pytest.approx(6 * dt)
    t = 5 * dt
    while t < 5 * dt + BRAKE_WINDOW_S + 0.2:  # all the braking falls out of the window
        t += dt
        memory.update(t, 0.5, False)
    assert memory.hardest_braking_mps2() == 0.0
