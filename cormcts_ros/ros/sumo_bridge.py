"""SUMO bridge: the real planner node drives a SUMO vehicle over DDS.

Runs one SUMO episode (:class:`cormcts_ros.worlds.sumo.harness.SumoEpisode`, libsumo in this
process) and, every SUMO step, publishes what a vehicle's perception would:

- ``ego/odometry`` (``nav_msgs/Odometry``) and ``perception/objects`` (the MarkerArray
  encoding), both built by the :mod:`msg_adapters` encode functions, sensor-data QoS,
  in the road frame of the generated network (``map``, straight along x);
- ``road/lanes`` (the road topic, :mod:`msg_adapters.road`): the network's road along the
  route, again when the ego enters a new road window, so ``planner_node`` with
  ``road.source: topic`` runs on any network without a params file;
- ``sumo_bridge/outcome`` (``std_msgs/String``, JSON, reliable + transient local): the
  episode's state while it runs and its judged result (outcome, detail, edge reached,
  time, speed...) once it ends.

It subscribes to ``planner/maneuver`` (``std_msgs/String``) and applies each maneuver
through :mod:`cormcts_ros.worlds.sumo.actuation` (lane-change requests with SUMO's own lane
changing off, speed commands; see docs/sumo.md). SUMO does not step until the first
maneuver arrives, so DDS discovery does not eat into the episode. Simulated time runs
at ``real_time_factor`` times wall time.

The planner node needs the network's road: ``python -m cormcts_ros.worlds.sumo.planner_params``
writes its params file. Run (each process with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
and its own ROS_DOMAIN_ID)::

    sumo_bridge --ros-args -p scenario:=exit -p ego_lane:=1
    planner_node --ros-args --params-file /tmp/planner_exit.yaml
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Any

from cormcts_ros.planner import ConfigError, Maneuver
from cormcts_ros.ros.node_main import run_node
from cormcts_ros.ros.params import (
    ParamsError,
    ParamSpec,
    check_unknown_parameters,
    declare_specs,
)
from cormcts_ros.ros.world_bridge import WorldBridgeNode

NODE_NAME = "sumo_bridge"
ROAD_BEHIND_EGO_M = 100.0  # [m] the published road starts this far behind the ego
ROAD_AHEAD_OF_GOAL_M = 200.0  # [m] and ends this far past the route's goal
OUTCOME_TOPIC = "sumo_bridge/outcome"
ON_FINISH_CHOICES = ("hold", "exit")


def bridge_specs() -> list[ParamSpec]:
    """Parameters of the bridge (read-only: set them at startup)."""
    from cormcts_ros.worlds.sumo.networks import SUMO_SCENARIO_NAMES

    ro = {"read_only": True}
    return [
        ParamSpec(
            "scenario",
            "exit",
            f"SUMO scenario: one of {', '.join(SUMO_SCENARIO_NAMES)}.",
            choices=SUMO_SCENARIO_NAMES,
            **ro,
        ),
        ParamSpec(
            "seed",
            0,
            "Episode seed (SUMO --seed and the family draw).",
            min_value=0,
            max_value=2**31 - 1,
            **ro,
        ),
        ParamSpec("nominal", True, "Run the nominal (paper) case: no background traffic.", **ro),
        ParamSpec(
            "ego_lane",
            -1,
            "Lane the ego starts in (-1 = the scenario's).",
            min_value=-1,
            max_value=8,
            **ro,
        ),
        ParamSpec(
            "feature_s_m",
            0.0,
            "[m] Lane end / diverge start / stop line (0 = the scenario's).",
            min_value=0.0,
            max_value=2000.0,
            **ro,
        ),
        ParamSpec(
            "real_time_factor",
            1.0,
            "[-] Simulated seconds per wall-clock second.",
            min_value=0.1,
            max_value=20.0,
            **ro,
        ),
        ParamSpec(
            "lane_change_hold_s",
            3.0,
            "[s] Simulated time a lane-change request stays active (renewed by "
            "every lane-change maneuver received).",
            min_value=0.1,
            max_value=30.0,
            **ro,
        ),
        ParamSpec(
            "stuck_time_s",
            10.0,
            "[s] Simulated time of the stuck test window.",
            min_value=1.0,
            max_value=600.0,
            **ro,
        ),
        ParamSpec(
            "wait_for_planner", True, "Do not step SUMO before the first maneuver arrives.", **ro
        ),
        ParamSpec(
            "on_finish",
            "hold",
            "After the outcome: 'hold' (keep publishing it) or 'exit' (stop the node).",
            choices=ON_FINISH_CHOICES,
            **ro,
        ),
    ]


class SumoBridgeNode(WorldBridgeNode):
    """Steps SUMO, publishes the ego and the objects, applies the planner's maneuvers."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, OUTCOME_TOPIC, **kwargs)
        values = declare_specs(self, bridge_specs())
        check_unknown_parameters(self, bridge_specs(), strict=False)
        self._episode = _start_episode(values)
        network = self._episode.network
        self._frame = network.frame
        self._wait = bool(values["wait_for_planner"])
        self._exit_on_finish = values["on_finish"] == "exit"
        self._pending: Maneuver | None = None
        self._received = 0
        self._applied = 0
        self._last_d_m = self._episode.reading.d_m
        self._result: dict[str, Any] | None = None
        self._published_road: Any = None
        step_s = self._episode.config.step_length_s
        self._timer = self.create_timer(step_s / float(values["real_time_factor"]), self._on_tick)
        self.get_logger().info(
            f"SUMO {network.name} (feature at {network.params.feature_s_m:g} m, seed "
            f"{self._episode.spec.seed}), "
            f"ego in lane {self._episode.spec.ego_lane}, mission {network.mission.kind.value}, "
            f"x{float(values['real_time_factor']):g} real time"
            + ("; waiting for planner/maneuver" if self._wait else "")
        )

    # --- callbacks ----------------------------------------------------------------------

    def on_maneuver(self, maneuver: Maneuver) -> None:
        self._pending = maneuver
        self._received += 1

    def _on_tick(self) -> None:
        episode = self._episode
        if self._result is not None:
            return
        if self._pending is not None:
            if episode.accepts_decisions:
                episode.command(self._pending)
                self._applied += 1
            self._pending = None
        if self._applied or self._received or not self._wait:
            if episode.step().terminal:
                self._finish()
                return
        self._publish_perception()

    def _publish_perception(self) -> None:
        episode = self._episode
        ego = episode.ego_state()
        self._publish_road_at(ego.s_m)
        lateral_mps = (ego.d_m - self._last_d_m) / episode.config.step_length_s
        self._last_d_m = ego.d_m
        self.publish_perception(ego, episode.scene().agents.to_agents(), self._frame, lateral_mps)

    def _publish_road_at(self, ego_s_m: float) -> None:
        """Publish the network's road on road/lanes when the ego enters a new road window (a
        planner with ``road.source: topic`` needs no scenario parameters)."""
        network = self._episode.network
        road = network.road_at(ego_s_m)
        if road is self._published_road:
            return
        self._published_road = road
        s_to_m = max(network.goal_s_m, ego_s_m) + ROAD_AHEAD_OF_GOAL_M
        self.publish_road(
            network.frame, road, network.mission, ego_s_m - ROAD_BEHIND_EGO_M, s_to_m
        )

    def _finish(self) -> None:
        result = self._episode.result("planner_node")
        self._episode.close()
        self._result = {
            k: v for k, v in dataclasses.asdict(result).items() if k != "plan_times_ms"
        }
        self._result.update(
            status="finished", maneuvers_received=self._received, maneuvers_applied=self._applied
        )
        log = self.get_logger().info if result.success else self.get_logger().warning
        log(
            f"episode {result.outcome}: {result.detail} (t={result.sim_time_s:.1f} s, "
            f"{result.mean_speed_mps:.2f} m/s, {self._applied} maneuvers applied)"
        )
        self.publish_outcome()
        if self._exit_on_finish:
            raise SystemExit(0)

    def outcome_dict(self) -> dict[str, Any]:
        """The outcome payload: the result once finished, else the running state."""
        if self._result is not None:
            return self._result
        r, ep = self._episode.reading, self._episode
        return {
            "status": "running" if self._applied or not self._wait else "waiting",
            "scenario": ep.spec.scenario,
            "t_s": round(ep.steps * ep.config.step_length_s, 2),
            "ego": {
                "s_m": round(r.s_m, 2),
                "d_m": round(r.d_m, 3),
                "edge": r.edge_id,
                "speed_mps": round(r.speed_mps, 3),
            },
            "maneuvers_received": self._received,
            "maneuvers_applied": self._applied,
        }

    def destroy_node(self) -> None:
        self._episode.close()
        super().destroy_node()


def _start_episode(values: dict[str, Any]):
    """The SUMO episode the parameters describe (raises ParamsError for bad combinations)."""
    from cormcts_ros.worlds.sumo.harness import HarnessConfig, SumoEpisode
    from cormcts_ros.worlds.sumo.scenarios import episode_spec, with_overrides

    try:
        spec = episode_spec(str(values["scenario"]), int(values["seed"]), bool(values["nominal"]))
        lane = int(values["ego_lane"])
        feature = float(values["feature_s_m"])
        spec = with_overrides(
            spec, ego_lane=None if lane < 0 else lane, feature_s_m=feature if feature > 0 else None
        )
        config = HarnessConfig(
            decision_period_s=float(values["lane_change_hold_s"]),
            stuck_time_s=float(values["stuck_time_s"]),
        )
        return SumoEpisode(spec, config)
    except ConfigError as exc:
        raise ParamsError(str(exc)) from exc


def main(args: list[str] | None = None) -> int:
    """Console entry point (``sumo_bridge``); the shared node main with one more startup error."""
    return run_node(
        SumoBridgeNode,
        NODE_NAME,
        args,
        {
            ImportError: lambda exc: (
                f"the SUMO extra is not installed ({exc}): pip install 'cormcts_ros[sumo]'"
            )
        },
    )


if __name__ == "__main__":
    sys.exit(main())
