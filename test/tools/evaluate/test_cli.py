"""The evaluation command in the own world: outputs, required keys, seeds, executors, errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cormcts_ros.tools.evaluate.cli import main, plan_tasks
from cormcts_ros.tools.evaluate.results import read_episodes, wilson_interval
from cormcts_ros.tools.evaluate.tasks import episode_seed
from support.results import RESULT_ROW_KEYS


def test_cli_writes_results_with_required_keys(tmp_path: Path) -> None:
    out = tmp_path / "out"
    code = main(
        [
            "--scenarios",
            "exit",
            "--planners",
            "idm_mobil,cor_mp",
            "--episodes",
            "2",
            "--jobs",
            "1",
            "--seed",
            "3",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    rows = json.loads((out / "results.json").read_text())
    assert [(r["planner"], r["nominal"], r["episodes"]) for r in rows] == [
        ("idm_mobil", True, 1),
        ("cor_mp", True, 1),
        ("idm_mobil", False, 2),
        ("cor_mp", False, 2),
    ]
    for row in rows:
        assert row["scenario"] == "exit" and row["world"] == "sim"
        for key in RESULT_ROW_KEYS:
            assert key in row, key
        assert 0.0 <= row["success_rate"] <= 1.0 and row["plan_time_median_ms"] > 0.0
        successes = round(row["success_rate"] * row["episodes"])
        assert row["success_ci95"] == [
            round(x, 4) for x in wilson_interval(successes, row["episodes"])
        ]
    episodes = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(episodes) == 6
    parquet = read_episodes(out / "episodes.parquet")
    assert [(e["planner"], e["seed"], e["outcome"], e["decision_digest"]) for e in parquet] == [
        (e["planner"], e["seed"], e["outcome"], e["decision_digest"]) for e in episodes
    ]
    family_seeds = {
        r["planner"]: [
            e["seed"] for e in episodes if e["planner"] == r["planner"] and not e["nominal"]
        ]
        for r in rows
    }
    assert (
        family_seeds["idm_mobil"]
        == family_seeds["cor_mp"]
        == [episode_seed(3, "exit", k) for k in range(2)]
    )
    assert (
        (out / "results.md")
        .read_text()
        .startswith("# Closed-loop evaluation: own closed-loop world")
    )
    for name in ("path_exit.png", "plan_time_violin.png"):
        assert (out / "plots" / name).stat().st_size > 10_000
    assert (out / "trajectories" / "exit__cor_mp.json").is_file()


def test_cli_in_parallel_gives_the_same_outcomes(tmp_path: Path) -> None:
    args = [
        "--scenarios",
        "lane_end",
        "--planners",
        "idm_mobil",
        "--episodes",
        "3",
        "--no-plots",
        "--no-progress",
    ]
    assert main(args + ["--jobs", "1", "--out", str(tmp_path / "a")]) == 0
    assert main(args + ["--jobs", "2", "--out", str(tmp_path / "b")]) == 0

    def outcomes(d: str) -> list[tuple]:
        lines = (tmp_path / d / "episodes.jsonl").read_text().splitlines()
        return [
            (
                e["nominal"],
                e["episode"],
                e["seed"],
                e["outcome"],
                e["final_s_m"],
                e["decision_digest"],
            )
            for e in map(json.loads, lines)
        ]

    assert outcomes("a") == outcomes("b")


def test_cli_rejects_unknown_planner_and_scenario(tmp_path: Path, capsys) -> None:
    assert main(["--planners", "magic", "--out", str(tmp_path)]) == 2
    assert "magic" in capsys.readouterr().err
    assert main(["--scenarios", "nowhere", "--out", str(tmp_path)]) == 2
    assert main(["--rate-hz", "3", "--out", str(tmp_path)]) == 2
    bad = tmp_path / "world.yaml"
    bad.write_text("controller: {aeb: false}\n")
    assert main(["--world-config", str(bad), "--out", str(tmp_path)]) == 2
    assert "controller.aeb" in capsys.readouterr().err


def test_cli_supervisor_flag_records_the_rules(tmp_path: Path) -> None:
    out = tmp_path / "sup"
    assert (
        main(
            [
                "--scenarios",
                "open_road",
                "--planners",
                "cor_mp",
                "--nominal",
                "--supervisor",
                "--jobs",
                "1",
                "--no-plots",
                "--no-progress",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    (row,) = json.loads((out / "results.json").read_text())
    assert row["supervisor"] is True and set(row["supervisor_rules"]) >= {
        "gate",
        "abort",
        "hold",
        "hysteresis",
        "recovery",
    }
    assert (
        sum(row["supervisor_rules"].values()) > 0
    )  # at least one cycle was decided by a supervisor rule
    (episode,) = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert episode["supervisor"] is True and "planner_decision_changes_per_min" in episode
    trace = json.loads((out / "trajectories" / "open_road__cor_mp.json").read_text())
    assert {p["rule"] for p in trace["plans"]} - {
        "planner"
    }  # per-cycle rules are in the trajectory dump
    text = (out / "results.md").read_text()
    assert "--supervisor" in text and "decision stability" in text


def test_results_name_the_planner_config_they_ran_with(tmp_path: Path) -> None:
    config = tmp_path / "core.yaml"
    config.write_text("search: {node_budget: 60}\n")
    out = tmp_path / "out"
    assert (
        main(
            [
                "--scenarios",
                "exit",
                "--planners",
                "cor_mcts",
                "--nominal",
                "--jobs",
                "1",
                "--out",
                str(out),
                "--planner-config",
                str(config),
                "--no-plots",
                "--no-progress",
            ]
        )
        == 0
    )
    assert f"--planner-config {config}" in (out / "results.md").read_text()
    rows = json.loads((out / "results.json").read_text())
    assert rows[0]["plans"] > 0


def test_the_ray_executor_gives_the_local_executor_s_results(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    args = [
        "--scenarios",
        "lane_end,exit",
        "--planners",
        "cor_mcts",
        "--episodes",
        "2",
        "--no-plots",
        "--quiet",
    ]
    assert main(args + ["--jobs", "1", "--out", str(tmp_path / "local")]) == 0
    assert main(args + ["--executor", "ray", "--jobs", "2", "--out", str(tmp_path / "ray")]) == 0

    def episodes(d: str) -> list[tuple]:
        return [
            (
                e["scenario"],
                e["nominal"],
                e["episode"],
                e["seed"],
                e["outcome"],
                e["final_s_m"],
                e["decision_digest"],
            )
            for e in read_episodes(tmp_path / d / "episodes.parquet")
        ]

    assert episodes("ray") == episodes("local") and len(episodes("local")) == 6
    assert "--executor ray" in (tmp_path / "ray" / "results.md").read_text()


def test_one_seed_scheme_seeds_the_world_and_the_planner() -> None:
    tasks = plan_tasks(
        [
            "--scenarios",
            "exit",
            "--planners",
            "cor_mcts,idm_mobil",
            "--episodes",
            "3",
            "--seed",
            "7",
        ]
    )
    family = [t for t in tasks if not t.nominal]
    assert [t.seed for t in family if t.planner == "cor_mcts"] == [
        episode_seed(7, "exit", k) for k in range(3)
    ]
    assert all(t.planner_config["search"]["seed"] == t.seed for t in tasks)
    assert all(0 <= t.seed < 2**31 for t in tasks)
    assert [t.seed for t in tasks if t.nominal] == [7, 7]


def test_cli_runs_the_own_world_with_non_reactive_traffic(tmp_path: Path) -> None:
    modes = {}
    for traffic in ("reactive", "non_reactive"):
        out = tmp_path / traffic
        args = ["--scenarios", "lane_end", "--planners", "idm_mobil", "--episodes", "2"]
        args += ["--jobs", "1", "--traffic", traffic, "--out", str(out), "--no-progress"]
        assert main(args + ["--no-plots"]) == 0
        episodes = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
        modes[traffic] = {e["traffic_mode"] for e in episodes}
        assert all("at_fault" in e and "collision_kind" in e for e in episodes)
    assert modes == {"reactive": {"reactive"}, "non_reactive": {"non_reactive"}}
