"""The harness detects every failure kind from SUMO's state, so its numbers can be trusted.

Deliberately bad scripted policies on the nominal (paper) scenarios, fixed seeds, short
episodes: each must end with exactly the outcome it provokes, and a sensible driver must
succeed on the same roads.
"""

from __future__ import annotations

import dataclasses

import pytest

from support.sumo import require_sumo

require_sumo()
pytestmark = pytest.mark.sumo

from cormcts_ros.planner import (
    ConfigError,  # noqa: E402
    Maneuver,  # noqa: E402
)
from cormcts_ros.tools.evaluate.planners import make_eval_planner  # noqa: E402
from cormcts_ros.worlds.outcome import EpisodeOutcome as Outcome  # noqa: E402
from cormcts_ros.worlds.sumo import harness  # noqa: E402
from cormcts_ros.worlds.sumo.harness import EGO_ID, HarnessConfig, SumoEpisode  # noqa: E402
from cormcts_ros.worlds.sumo.scenarios import episode_spec  # noqa: E402

SEED = 7


def nominal(name: str):
    return episode_spec(name, SEED, nominal=True)


def run_episode(spec, planner: str, config: HarnessConfig | None = None):
    return harness.run_episode(spec, make_eval_planner(planner), config, name=planner)


def test_collision_is_detected_when_the_ego_rams_the_lead() -> None:
    spec = nominal("lane_end")
    result = run_episode(spec, "scripted_ram")
    assert result.outcome == Outcome.COLLISION.value and result.ego_collisions == 1
    assert "ran into lead" in result.detail
    lead_rear_s_m = (
        spec.lead.s_m + spec.lead.speed_mps * result.sim_time_s - 4.5
    )  # the lead holds 20 km/h
    assert result.final_s_m == pytest.approx(lead_rear_s_m, abs=2.0), (
        "bumper to bumper with the lead"
    )


def test_stuck_at_the_lane_end_is_detected() -> None:
    result = run_episode(nominal("lane_end"), "scripted_always_left")
    assert result.outcome == Outcome.STUCK.value
    assert result.final_lane == 1 and result.lane_changes == 1
    assert (
        "before the end of lane 1" in result.detail and "crash into the lane end" in result.detail
    )
    spec_end = 160.0
    assert spec_end - 15.0 < result.final_s_m < spec_end, "stuck at the end of the dropped lane"


def test_missed_exit_is_detected_by_the_edge_reached() -> None:
    result = run_episode(nominal("exit"), "scripted_always_left")
    assert result.outcome == Outcome.MISSED_EXIT.value and result.final_edge == "main"


def test_missed_turn_is_detected_by_the_edge_reached() -> None:
    result = run_episode(nominal("intersection_left_turn"), "scripted_always_right")
    assert result.outcome == Outcome.MISSED_TURN.value and result.final_edge == "straight"


def test_ego_teleport_is_a_failure() -> None:
    config = HarnessConfig(
        stuck_time_s=0.0, time_to_teleport_s=5.0
    )  # our stuck test off: SUMO must catch it
    result = run_episode(nominal("lane_end"), "scripted_stop", config)
    assert result.outcome == Outcome.TELEPORT.value and "teleported" in result.detail


def test_timeout_when_never_passing_the_slow_lead_on_the_open_road() -> None:
    result = run_episode(nominal("open_road"), "scripted_keep_lane")
    assert result.outcome == Outcome.TIMEOUT.value and result.sim_time_s == pytest.approx(
        70.0, abs=0.2
    )
    assert result.mean_speed_mps == pytest.approx(20.0 / 3.6, abs=0.4), (
        "it followed the 20 km/h lead"
    )


@pytest.mark.parametrize(
    ("name", "edge"), [("lane_end", "after"), ("exit", "ramp"), ("intersection_left_turn", "left")]
)
def test_a_sensible_driver_succeeds(name: str, edge: str) -> None:
    result = run_episode(nominal(name), "scripted_keep_lane")
    assert Outcome(result.outcome).success, result.detail
    assert result.final_edge == edge and result.ego_collisions == 0 and result.lane_changes == 0


def test_sumo_driver_takes_the_exit_on_its_route() -> None:
    result = run_episode(nominal("exit"), "sumo_driver")
    assert (
        result.outcome == Outcome.EXIT_TAKEN.value
        and result.final_edge == "ramp"
        and result.decisions == 0
    )


def test_our_planner_runs_closed_loop_and_is_judged() -> None:
    result = run_episode(nominal("open_road"), "cor_mcts")
    assert result.outcome in {o.value for o in Outcome}
    assert result.decisions >= 50 and len(result.plan_times_ms) == result.decisions
    assert all(t > 0.0 for t in result.plan_times_ms)


def test_episodes_are_deterministic_with_background_traffic() -> None:
    spec = episode_spec("lane_end_3to2", seed=11)
    assert spec.background and spec.arrivals
    first, second = (run_episode(spec, "scripted_keep_lane") for _ in range(2))
    strip = {"wall_time_s": 0.0, "plan_times_ms": ()}
    assert dataclasses.replace(first, **strip) == dataclasses.replace(second, **strip)


def test_planner_lane_change_requests_wait_while_the_lane_is_taken() -> None:
    """SUMO refuses a TraCI lane change into a vehicle alongside (lane-change mode 256)."""
    spec = episode_spec("open_road", SEED, nominal=True)
    with SumoEpisode(spec) as episode:
        ego_front_m = episode.sim.vehicle.getLanePosition(EGO_ID)
        episode.sim.vehicle.add(
            "blocker",
            "mission",
            typeID="bg",
            depart="now",
            departLane="1",
            departPos=f"{ego_front_m + 0.6:.2f}",
            departSpeed=f"{spec.ego_speed_mps:.2f}",
        )
        episode.step()  # inserts the blocker (no decision yet: the ego holds its lane and speed)
        assert "blocker" in episode.sim.vehicle.getIDList()
        episode.sim.vehicle.setSpeedMode("blocker", 0)
        for _ in range(20):  # 2 s: the blocker drives beside the ego at the ego's speed
            episode.sim.vehicle.setSpeed("blocker", episode.sim.vehicle.getSpeed(EGO_ID))
            episode.command(Maneuver.CHANGE_LANE_LEFT)
            episode.step()
        assert episode.sim.vehicle.getLaneIndex(EGO_ID) == 0, (
            "the change must wait while the lane is taken"
        )
        assert episode.actuator.lane_change_requests >= 1
        episode.sim.vehicle.remove("blocker")
        for _ in range(40):  # the same requests, with the lane free: the change happens
            episode.command(Maneuver.CHANGE_LANE_LEFT)
            episode.step()
        assert episode.sim.vehicle.getLaneIndex(EGO_ID) == 1


def test_lane_change_safety_is_judged_by_the_planner_not_by_sumo() -> None:
    """A request into a free but short gap is carried out: SUMO's own gap rule does not veto it.

    The follower in the target lane is 2 m behind the ego's rear at the ego's speed and
    does not give way (its speed is held): SUMO's secure-gap check (lane-change mode 512)
    refuses this change for as long as the request lasts, mode 256 only refuses an
    overlap. Whether such a cut-in is safe is the planner's call; when it is not, the
    collision shows in the outcome instead of being prevented.
    """
    spec = episode_spec("open_road", SEED, nominal=True)
    with SumoEpisode(spec) as episode:
        vehicle = episode.sim.vehicle
        ego_rear_m = vehicle.getLanePosition(EGO_ID) - vehicle.getLength(EGO_ID)
        vehicle.add(
            "follower",
            "mission",
            typeID="bg",
            depart="now",
            departLane="1",
            departPos=f"{ego_rear_m - 2.0:.2f}",
            departSpeed=f"{spec.ego_speed_mps:.2f}",
        )
        episode.step()
        assert "follower" in vehicle.getIDList()
        vehicle.setLaneChangeMode("follower", 0)
        for _ in range(25):  # 2.5 s of the same request; the follower does not slow down for it
            vehicle.setSpeed("follower", spec.ego_speed_mps)
            episode.command(Maneuver.CHANGE_LANE_LEFT)
            episode.step()
        assert vehicle.getLaneIndex(EGO_ID) == 1, (
            "the planner's request must not wait for SUMO's secure gap"
        )


def test_unknown_policy_is_a_clear_error() -> None:
    with pytest.raises(ConfigError, match="unknown planner 'banana'"):
        make_eval_planner("banana")
