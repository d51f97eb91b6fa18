"""Fake perception: runs a scenario and closes the loop with the planner over topics.

Publishes ego odometry (``ego/odometry``) and the tracked objects
(``perception/objects``, the MarkerArray encoding of :mod:`msg_adapters.objects`) at
``publish_rate_hz``, in world coordinates on the scenario's road (its ``geometry``,
straight or curved, placed by ``road_frame.*`` as the planner node places it);
subscribes to ``planner/maneuver`` and moves the ego with the simple kinematics of
:mod:`cormcts_ros.worlds.fake_world`. The episode's outcome (running, success,
failure, timeout, with a message such as "ego passed the lane end in lane 0, not
stuck") is logged and published as JSON on ``fake_perception/outcome`` (transient local).
Until the first maneuver arrives the world holds its first state (``wait_for_planner``), so
the planner drives the whole episode however long it takes to start. When the episode ends
the world holds its final state (``on_finish: hold``) or restarts
(``loop``); publishing goes on until the node is stopped.

Run: ``fake_perception`` (console script) or ``python -m cormcts_ros.ros.fake_perception``;
with no arguments it runs the nominal lane_end scenario, the planner node's default road.
"""

from __future__ import annotations

import sys
from typing import Any

from cormcts_ros.planner import ConfigError, Maneuver
from cormcts_ros.planner.config import LATERAL_PROFILES
from cormcts_ros.ros import topics
from cormcts_ros.ros.node_main import run_node
from cormcts_ros.ros.params import (
    ParamsError,
    ParamSpec,
    check_unknown_parameters,
    declare_specs,
    road_frame_from_values,
)
from cormcts_ros.ros.world_bridge import WorldBridgeNode
from cormcts_ros.worlds.fake_world import FakeWorld, FakeWorldConfig
from cormcts_ros.worlds.scenario import DEFAULT_SCENARIO, load_scenario, sample_instance

NODE_NAME = "fake_perception"
ROAD_BEHIND_START_M = 100.0  # [m] the published road starts this far behind the ego's start
ROAD_PAST_GOAL_M = 200.0  # [m] and ends this far past the episode's goal
ON_FINISH_CHOICES = ("hold", "loop")
TRAFFIC_MODELS = ("idm", "constant_speed")


def fake_perception_specs() -> list[ParamSpec]:
    """Parameters of the fake perception node (all read-only: set them at startup)."""
    d = FakeWorldConfig()
    ro = {"read_only": True}
    return [
        ParamSpec(
            "scenario",
            DEFAULT_SCENARIO,
            "Scenario to run: a shipped name or a scenario file path.",
            **ro,
        ),
        ParamSpec(
            "seed",
            -1,
            "-1 = the scenario's nominal case; >= 0 = a randomised instance of its family.",
            min_value=-1,
            max_value=2**31 - 1,
            **ro,
        ),
        ParamSpec(
            "publish_rate_hz",
            10.0,
            "[Hz] Rate of the ego odometry and object messages (= world step rate).",
            min_value=0.5,
            max_value=200.0,
            **ro,
        ),
        ParamSpec(
            "wait_for_planner",
            True,
            "Hold the world (publishing its first state) until the first maneuver arrives, so "
            "a planner that starts late (first run: kernels compile) drives the whole episode.",
            **ro,
        ),
        ParamSpec(
            "on_finish",
            "hold",
            "After the outcome: 'hold' the final state or 'loop' (restart the scenario).",
            choices=ON_FINISH_CHOICES,
            **ro,
        ),
        ParamSpec(
            "traffic_model",
            d.traffic_model,
            "Other vehicles: 'idm' (follow the vehicle ahead) or 'constant_speed'.",
            choices=TRAFFIC_MODELS,
            **ro,
        ),
        ParamSpec(
            "extra_vehicles",
            d.extra_vehicles,
            "Additional vehicles placed ahead of the ego every 25 m, "
            "alternating lanes (benchmarks).",
            min_value=0,
            max_value=1000,
            **ro,
        ),
        ParamSpec(
            "lane_change_duration_s",
            d.lane_change_duration_s,
            "[s] Duration of the ego's lane change.",
            min_value=0.5,
            max_value=20.0,
            **ro,
        ),
        ParamSpec(
            "lane_change_profile",
            d.lane_change_profile,
            f"Lateral profile of the ego's lane change: one of {', '.join(LATERAL_PROFILES)}.",
            choices=LATERAL_PROFILES,
            **ro,
        ),
        ParamSpec(
            "accel_mps2",
            d.accel_mps2,
            "[m/s^2] KEEP_LANE_ACCELERATE.",
            min_value=0.0,
            max_value=10.0,
            **ro,
        ),
        ParamSpec(
            "decel_mps2",
            d.decel_mps2,
            "[m/s^2] KEEP_LANE_DECELERATE.",
            min_value=0.0,
            max_value=10.0,
            **ro,
        ),
        ParamSpec(
            "stop_decel_mps2",
            d.stop_decel_mps2,
            "[m/s^2] STOP.",
            min_value=0.0,
            max_value=12.0,
            **ro,
        ),
        ParamSpec(
            "stuck_time_s",
            d.stuck_time_s,
            "[s] Standing this long ends the episode as stuck.",
            min_value=0.5,
            max_value=600.0,
            **ro,
        ),
        ParamSpec(
            "road_frame.frame_id",
            "map",
            "World frame of the published messages (same as the planner's).",
            **ro,
        ),
        ParamSpec(
            "road_frame.origin_x_m",
            0.0,
            "[m] World x of the road origin (a curved scenario's line is shifted by it).",
            **ro,
        ),
        ParamSpec("road_frame.origin_y_m", 0.0, "[m] World y of the road origin.", **ro),
        ParamSpec(
            "road_frame.heading_rad",
            0.0,
            "[rad] World yaw of the road direction (a curved scenario's line is rotated by it).",
            **ro,
        ),
    ]


class FakePerceptionNode(WorldBridgeNode):
    """Publishes a scenario's ego and objects; drives the ego by the planner's maneuvers."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, topics.OUTCOME_TOPIC, **kwargs)
        values = declare_specs(self, fake_perception_specs())
        check_unknown_parameters(self, fake_perception_specs(), strict=False)
        rate_hz = float(values["publish_rate_hz"])
        try:
            scenario = load_scenario(str(values["scenario"]))
            seed = int(values["seed"])
            instance = scenario.nominal() if seed < 0 else sample_instance(scenario, seed)
            config = FakeWorldConfig(
                dt_s=1.0 / rate_hz,
                traffic_model=str(values["traffic_model"]),
                lane_change_duration_s=float(values["lane_change_duration_s"]),
                lane_change_profile=str(values["lane_change_profile"]),
                accel_mps2=float(values["accel_mps2"]),
                decel_mps2=float(values["decel_mps2"]),
                stop_decel_mps2=float(values["stop_decel_mps2"]),
                stuck_time_s=float(values["stuck_time_s"]),
                extra_vehicles=int(values["extra_vehicles"]),
            )
        except ConfigError as exc:
            raise ParamsError(f"scenario: {exc}") from exc
        self._frame = road_frame_from_values(values, instance.frame)  # the planner's frame
        self._world = FakeWorld(instance, config)
        self._loop = values["on_finish"] == "loop"
        self._waiting_for_planner = bool(values["wait_for_planner"])
        self._episode = 1
        self.publish_road(
            self._frame,
            instance.road,
            instance.mission,
            instance.ego_s_m - ROAD_BEHIND_START_M,
            instance.goal_s_m + ROAD_PAST_GOAL_M,
        )
        self.create_timer(config.dt_s, self._on_tick)
        self.get_logger().info(
            f"running {instance.name} ({scenario.source}) at {rate_hz:g} Hz with "
            f"{len(self._world.vehicles)} vehicles; frame {self._frame.frame_id!r}"
        )

    def on_maneuver(self, maneuver: Maneuver) -> None:
        if self._waiting_for_planner:
            self._waiting_for_planner = False
            self.get_logger().info("first maneuver received: the episode starts")
        self._world.command(maneuver)

    def _on_tick(self) -> None:
        was_finished = self._world.outcome.finished
        if not self._waiting_for_planner:
            self._world.step()
        self.publish_perception(
            self._world.ego_state(), self._world.agents(), self._frame, self._world.ego_lateral_mps
        )
        if self._world.outcome.finished and not was_finished:
            self._report_final()

    def _report_final(self) -> None:
        outcome = self._world.outcome
        log = self.get_logger().info if outcome.status == "success" else self.get_logger().warning
        log(f"episode {self._episode} {outcome.status}: {outcome.message}")
        self.publish_outcome()
        if self._loop:
            self._world.reset()
            self._episode += 1

    def outcome_dict(self) -> dict[str, Any]:
        """The outcome payload (also used by tests and the demo)."""
        w, o = self._world, self._world.outcome
        return {
            "status": o.status,
            "outcome": o.outcome.value,
            "message": o.message,
            "episode": self._episode,
            "t_s": round(w.time_s, 2),
            "scenario": w.instance.name,
            "events": list(o.events),
            "lane_ends_passed": list(o.lane_ends_passed),
            "ego": {
                "s_m": round(w.ego_s_m, 2),
                "d_m": round(w.ego_d_m, 3),
                "lane": w.ego_lane,
                "speed_mps": round(w.ego_speed_mps, 3),
            },
            "maneuver": w.maneuver.name,
            "lane_changes": w.lane_changes,
            "refused_lane_changes": w.refused_lane_changes,
            "vehicles": len(w.vehicles),
        }


def main(args: list[str] | None = None) -> int:
    """Console entry point (``fake_perception``); Jazzy shutdown idiom."""
    return run_node(FakePerceptionNode, NODE_NAME, args)


if __name__ == "__main__":
    sys.exit(main())
