"""The planner options of the evaluation CLIs: core YAML, node parameter files, overrides."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
import yaml

from cormcts_ros.planner import PlannerConfig
from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.profiles import paper_config, vehicle_config
from cormcts_ros.ros.params import core_config_from_values
from cormcts_ros.tools.evaluate.planner_options import (
    add_planner_arguments,
    planner_config_from_args,
)
from support.paths import REPO_ROOT as ROOT


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_planner_arguments(parser)
    return parser.parse_args(list(argv))


def test_no_options_give_the_core_defaults() -> None:
    assert planner_config_from_args(parse()) == PlannerConfig()


@pytest.mark.parametrize("name", ["planner.yaml", "planner_paper.yaml"])
def test_a_node_parameter_file_gives_the_core_settings_the_node_runs(name: str) -> None:
    path = ROOT / "config" / name
    values = yaml.safe_load(path.read_text(encoding="utf-8"))["/**"]["ros__parameters"]
    config = planner_config_from_args(parse("--planner-config", str(path)))
    assert config == core_config_from_values(values)
    assert config.search.node_budget == values["core.search.node_budget"]


def test_the_paper_file_gives_the_papers_planner_and_the_default_file_the_vehicle_profile():
    paper = parse("--planner-config", str(ROOT / "config" / "planner_paper.yaml"))
    assert planner_config_from_args(paper) == paper_config() == PlannerConfig()
    default = parse("--planner-config", str(ROOT / "config" / "planner.yaml"))
    assert planner_config_from_args(default) == vehicle_config()


def test_the_vehicle_profile_is_the_deep_mixed_return_search() -> None:
    config = planner_config_from_args(
        parse("--planner-config", str(ROOT / "config" / "planner.yaml"))
    )
    search = config.search
    assert (search.node_budget, search.backup, search.mixed_max_weight, search.time_budget_s) == (
        3000,
        "mixed_return",
        0.5,
        0.05,
    )


def test_flags_override_the_file(tmp_path: Path) -> None:
    path = tmp_path / "core.yaml"
    path.write_text("search: {node_budget: 400, exploration_c: 0.5}\n")
    config = planner_config_from_args(
        parse(
            "--planner-config",
            str(path),
            "--node-budget",
            "123",
            "--time-budget-s",
            "0.2",
            "--tree-reuse",
        )
    )
    assert (
        config.search.node_budget,
        config.search.exploration_c,
        config.search.time_budget_s,
    ) == (123, 0.5, 0.2)
    assert config.reuse.enabled


@pytest.mark.parametrize(
    "text, message",
    [
        ("- 1\n", "top level must be a mapping"),
        ("search: {node_budget: 1}\n", "search.node_budget"),
        ("/**: {ros__parameters: {core.search.backup: banana}}\n", "search.backup"),
        ("/**: {ros__parameters: [1]}\n", "ros__parameters must be a mapping"),
        ("a: {ros__parameters: {}}\nb: {ros__parameters: {}}\n", "exactly one node"),
    ],
)
def test_invalid_files_are_rejected_with_the_key(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        planner_config_from_args(parse("--planner-config", str(path)))
