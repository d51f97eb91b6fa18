"""Command-line options that configure the core planner, shared by the evaluation CLIs.

``python -m cormcts_ros.eval`` (our world) and ``python -m cormcts_ros.sumo_eval`` (SUMO)
take the same planner options, so a figure from one can be re-measured in the other
with the same planner: ``--planner-config FILE``, then ``--node-budget``,
``--time-budget-s`` and ``--tree-reuse`` on top of it. FILE is either a YAML mapping of
:class:`PlannerConfig` overrides (``search: {node_budget: 3000}``) or a parameter file of
the planner node (``config/planner.yaml``), whose ``core.*`` parameters are the
core configuration the node would run: a profile is evaluated exactly as it is shipped.
"""

from __future__ import annotations

import argparse
from typing import Any

import yaml

from cormcts_ros.planner.config import ConfigError, PlannerConfig, config_from_dict, config_to_dict


def add_planner_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the planner options to ``parser``."""
    parser.add_argument(
        "--time-budget-s", type=float, default=None, help="planner time budget per call [s]"
    )
    parser.add_argument(
        "--node-budget",
        type=int,
        default=None,
        help=f"COR-MCTS node budget (default: {PlannerConfig().search.node_budget}; paper: 50)",
    )
    parser.add_argument(
        "--planner-config", default=None, help="YAML file with PlannerConfig overrides"
    )
    parser.add_argument(
        "--tree-reuse",
        action="store_true",
        help="COR-MCTS keeps its tree across cycles (core reuse.enabled; docs/planner.md)",
    )


def yaml_mapping(path: str | None, what: str) -> dict[str, Any]:
    """The mapping in the YAML file at ``path`` ({} for no path); ConfigError if it is not one."""
    if not path:
        return {}
    with open(path, encoding="utf-8") as stream:
        data = yaml.safe_load(stream) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{what} {path}: top level must be a mapping")
    return data


def is_ros_params_file(data: dict[str, Any]) -> bool:
    """Whether a YAML mapping is a ROS 2 parameter file (``node: {ros__parameters: ...}``)."""
    return bool(data) and all(
        isinstance(v, dict) and "ros__parameters" in v for v in data.values()
    )


def planner_overrides(data: dict[str, Any], what: str) -> PlannerConfig:
    """The core configuration of a :class:`PlannerConfig` mapping or of a node parameter file."""
    if not is_ros_params_file(data):
        return config_from_dict(PlannerConfig, data)
    from cormcts_ros.ros.params import core_config_from_values  # no rclpy: pure parameter handling

    if len(data) != 1:
        raise ConfigError(
            f"{what}: a parameter file for exactly one node is expected, got {sorted(data)}"
        )
    values = next(iter(data.values()))["ros__parameters"] or {}
    if not isinstance(values, dict):
        raise ConfigError(f"{what}: ros__parameters must be a mapping")
    return core_config_from_values(values)


def planner_config_from_args(args: argparse.Namespace) -> PlannerConfig:
    """The validated planner configuration the options describe (ConfigError if invalid)."""
    base = planner_overrides(
        yaml_mapping(args.planner_config, "--planner-config"), "--planner-config"
    )
    data = config_to_dict(base)
    if args.time_budget_s is not None:
        data["search"]["time_budget_s"] = args.time_budget_s
    if args.node_budget is not None:
        data["search"]["node_budget"] = args.node_budget
    if args.tree_reuse:
        data["reuse"]["enabled"] = True
    return config_from_dict(PlannerConfig, data)
