"""The planner node's road and mission parameters for a generated SUMO network.

The planner node (``planner_node``) reads its road from ROS parameters; for the SUMO
bridge it must be told the road the SUMO network really has (lane ends, the exit's
diverge window, the stop line, as read back from the network). :func:`planner_parameters`
gives those parameters (``scenario: ''`` plus ``road.*``, ``mission.*``,
``road_frame.*``), :func:`write_params_file` writes them as a ROS 2 params file::

    cormcts sumo-params exit --feature-s 100 --out /tmp/planner_exit.yaml
    planner_node --ros-args --params-file /tmp/planner_exit.yaml

Pure Python (no rclpy).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import yaml

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.road import StraightRoadFrame
from cormcts_ros.planner.scene import MissionKind
from cormcts_ros.worlds.sumo.networks import SumoNetwork


def planner_parameters(network: SumoNetwork) -> dict[str, Any]:
    """Parameters that give the planner node exactly the network's road, mission and frame.

    Straight networks only: the node's road parameters describe a straight road (a curved
    network's reference line cannot be passed as parameters).
    """
    road, mission, frame = network.road, network.mission, network.frame
    if not isinstance(frame, StraightRoadFrame):
        raise ConfigError(
            f"network {network.name}: curved; the planner node's road parameters describe a "
            "straight road only"
        )
    params: dict[str, Any] = {
        "scenario": "",
        "road_frame.frame_id": frame.frame_id,
        "road_frame.origin_x_m": float(frame.origin_x_m),
        "road_frame.origin_y_m": float(frame.origin_y_m),
        "road_frame.heading_rad": float(frame.heading_rad),
        "road.lane_widths_m": [float(lane.width_m) for lane in road.lanes],
        "road.lane_speed_limits_mps": [float(lane.speed_limit_mps) for lane in road.lanes],
        "road.lane_start_s_m": [float(lane.start_s_m) for lane in road.lanes],
        "road.lane_end_s_m": [float(lane.end_s_m) for lane in road.lanes],
        "mission.kind": mission.kind.value,
    }
    if road.exits:
        params.update(
            {
                "road.exit_from_lanes": [int(e.from_lane) for e in road.exits],
                "road.exit_diverge_start_s_m": [float(e.diverge_start_s_m) for e in road.exits],
                "road.exit_diverge_end_s_m": [float(e.diverge_end_s_m) for e in road.exits],
                "road.exit_names": [e.name for e in road.exits],
                "mission.exit_index": 0,
            }
        )
    if road.intersection is not None:
        inter = road.intersection
        params.update(
            {
                "road.intersection.enabled": True,
                "road.intersection.stop_line_s_m": float(inter.stop_line_s_m),
                "road.intersection.left_turn_lane": int(inter.left_turn_lane),
                "road.intersection.name": inter.name,
            }
        )
        if mission.kind is MissionKind.TURN_LEFT:
            params["mission.window_m"] = float(mission.close_s_m - mission.open_s_m)
    return params


def write_params_file(
    path: Path, network: SumoNetwork, extra: dict[str, Any] | None = None, node_name: str = "/**"
) -> Path:
    """Write ``planner_parameters(network)`` (plus ``extra``) as a ROS 2 params file (inf as
    .inf)."""
    params = {**planner_parameters(network), **(extra or {})}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        yaml.safe_dump({node_name: {"ros__parameters": params}}, sort_keys=True), encoding="utf-8"
    )
    return path


def main(argv: list[str] | None = None) -> int:
    """CLI: write the planner params file of a SUMO scenario's network."""
    from cormcts_ros.worlds.sumo.networks import NetworkParams, build_network
    from cormcts_ros.worlds.sumo.scenarios import get_scenario

    parser = argparse.ArgumentParser(
        prog="python -m cormcts_ros.worlds.sumo.planner_params",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument("scenario", help="SUMO scenario name (lane_end, exit, ...)")
    parser.add_argument(
        "--feature-s",
        type=float,
        default=None,
        help="[m] lane end / diverge start / stop line (default: the scenario's nominal)",
    )
    parser.add_argument("--out", required=True, help="params file to write")
    args = parser.parse_args(argv)
    scenario = get_scenario(args.scenario)
    feature = scenario.nominal_feature_s_m if args.feature_s is None else args.feature_s
    path = write_params_file(Path(args.out), build_network(NetworkParams(args.scenario, feature)))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
