"""The evaluation command in SUMO (``sumo_eval``): options, parallel workers, results rows and
results.md."""

from __future__ import annotations

import json

import pytest

from support.sumo import require_sumo

require_sumo()
pytestmark = pytest.mark.sumo

from cormcts_ros.planner import (  # noqa: E402
    Agent,
    EgoState,
    Lane,
    Maneuver,
    PlannerConfig,
    Road,
    Scene,
)
from cormcts_ros.planner.decision import Decision, ManeuverValue  # noqa: E402
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS  # noqa: E402
from cormcts_ros.planner.supervised import make_decision_pipeline  # noqa: E402
from cormcts_ros.planner.supervisor import SupervisorConfig  # noqa: E402
from cormcts_ros.tools.evaluate.cli import plan_tasks, sumo_main  # noqa: E402
from cormcts_ros.tools.evaluate.tasks import episode_seed  # noqa: E402
from cormcts_ros.worlds.episode import plan_once  # noqa: E402

ROW_KEYS = {
    "world",
    "scenario",
    "planner",
    "nominal",
    "episodes",
    "success_rate",
    "success_ci95",
    "collisions",
    "stuck",
    "missed",
    "teleports",
    "mean_speed_mps",
    "plan_time_median_ms",
    "background_collisions",
}


def _rows(out) -> dict[tuple[str, str, bool], dict]:
    rows = json.loads((out / "results.json").read_text())
    return {(r["scenario"], r["planner"], r["nominal"]): r for r in rows}


def test_family_sweep_in_two_worker_processes(tmp_path) -> None:
    out = tmp_path / "sweep"
    code = sumo_main(
        [
            "--scenarios",
            "lane_end,exit",
            "--planners",
            "scripted_keep_lane,scripted_always_left",
            "--episodes",
            "2",
            "--seed",
            "40",
            "--out",
            str(out),
            "--jobs",
            "2",
            "--quiet",
        ]
    )
    assert code == 0
    rows = _rows(out)
    assert set(rows) == {
        (s, p, n)
        for s in ("lane_end", "exit")
        for p in ("scripted_keep_lane", "scripted_always_left")
        for n in (True, False)
    }
    for row in rows.values():
        assert ROW_KEYS <= set(row) and row["world"] == "sumo" and row["errors"] == 0
        assert row["episodes"] == (1 if row["nominal"] else 2)
    assert rows[("lane_end", "scripted_keep_lane", False)]["success_rate"] == 1.0
    assert rows[("exit", "scripted_keep_lane", False)]["success_rate"] == 1.0
    assert rows[("exit", "scripted_always_left", False)]["missed"] == 2
    episodes = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    family = [
        e
        for e in episodes
        if e["scenario"] == "exit" and e["planner"] == "scripted_keep_lane" and not e["nominal"]
    ]
    assert [e["seed"] for e in family] == [episode_seed(40, "exit", k) for k in range(2)]
    assert {e["outcome"] for e in family} == {"exit_taken"}
    md = (out / "results.md").read_text()
    assert "| lane_end | scripted_keep_lane | 2 | 100.0 (34–100) |" in md and "--episodes 2" in md
    assert (out / "episodes.parquet").stat().st_size > 1000


def test_nominal_runs_one_deterministic_episode(tmp_path) -> None:
    out = tmp_path / "nominal"
    assert (
        sumo_main(
            [
                "--scenarios",
                "lane_end",
                "--planners",
                "scripted_always_left",
                "--episodes",
                "5",
                "--nominal",
                "--out",
                str(out),
                "--jobs",
                "1",
                "--quiet",
            ]
        )
        == 0
    )
    row = _rows(out)[("lane_end", "scripted_always_left", True)]
    assert row["episodes"] == 1 and row["stuck"] == 1 and row["success_rate"] == 0.0


def test_unknown_names_are_rejected(tmp_path, capsys) -> None:
    assert sumo_main(["--planners", "banana", "--out", str(tmp_path), "--quiet"]) == 2
    assert "unknown planner 'banana'" in capsys.readouterr().err
    assert sumo_main(["--scenarios", "nowhere", "--out", str(tmp_path), "--quiet"]) == 2
    assert "nowhere" in capsys.readouterr().err


def test_planner_options_reach_every_episode(tmp_path) -> None:
    config = tmp_path / "planner.yaml"
    config.write_text("search: {exploration_c: 0.5}\n")
    tasks = plan_tasks(
        [
            "--scenarios",
            "exit",
            "--planners",
            "cor_mcts",
            "--episodes",
            "2",
            "--planner-config",
            str(config),
            "--node-budget",
            "123",
            "--tree-reuse",
            "--decision-period",
            "0.2",
        ],
        default_world="sumo",
    )
    assert len(tasks) == 3  # the nominal case and two family episodes
    for task in tasks:
        assert task.world == "sumo" and task.decision_rate_hz == 5.0
        assert task.planner_config["search"]["node_budget"] == 123
        assert task.planner_config["search"]["exploration_c"] == 0.5
        assert task.planner_config["reuse"]["enabled"] is True


def test_invalid_planner_options_are_rejected(tmp_path, capsys) -> None:
    assert (
        sumo_main(
            ["--planners", "cor_mcts", "--node-budget", "1", "--out", str(tmp_path), "--quiet"]
        )
        == 2
    )
    assert "search.node_budget" in capsys.readouterr().err


def test_supervisor_option_reaches_every_episode() -> None:
    on = plan_tasks(
        ["--scenarios", "exit", "--planners", "cor_mcts", "--episodes", "2", "--supervisor"],
        "sumo",
    )
    off = plan_tasks(["--scenarios", "exit", "--planners", "cor_mcts", "--episodes", "2"], "sumo")
    assert [t.supervisor for t in on] == [True] * 3 and [t.supervisor for t in off] == [False] * 3


class AlwaysLeft:
    """A planner that always asks for the left lane, whatever is there."""

    name = "always_left"

    def plan(self, scene, time_budget_s=None, now_s=None):
        values = tuple(
            ManeuverValue(m, True, 0.5, 0.9 if m is Maneuver.CHANGE_LANE_LEFT else 0.5, 4.5, 5)
            for m in ALL_MANEUVERS
        )
        return Decision(
            Maneuver.CHANGE_LANE_LEFT,
            values,
            "always_left",
            7,
            1,
            6,
            0.001,
            (Maneuver.CHANGE_LANE_LEFT,),
            "node_budget",
            5.0,
        )


class StillWorld:
    """A world that shows one scene and records what it is commanded."""

    time_s = 0.0
    accepts_decisions = True

    def __init__(self, scene: Scene) -> None:
        self._scene = scene
        self.commanded: list[Maneuver] = []

    def scene(self) -> Scene:
        return self._scene

    def command(self, maneuver: Maneuver) -> bool:
        self.commanded.append(maneuver)
        return maneuver.is_lane_change


def test_the_supervisor_refuses_a_lane_change_into_a_vehicle_alongside() -> None:
    """A vehicle 6 m behind in the left lane, 4 m/s faster: the supervisor's RSS gate turns
    the planner's CHANGE_LANE_LEFT into a keep-lane maneuver; without it the change is sent."""
    road = Road((Lane(), Lane()))
    scene = Scene.build(
        EgoState(0.0, 0.0, 8.0), [Agent(3, -6.0, road.lane_center_d_m(1), 12.0)], road
    )
    plain, supervised = StillWorld(scene), StillWorld(scene)
    assert plan_once(plain, AlwaysLeft()).maneuver == Maneuver.CHANGE_LANE_LEFT
    record = plan_once(
        supervised, make_decision_pipeline(AlwaysLeft(), SupervisorConfig(), PlannerConfig())
    )
    assert record.maneuver != Maneuver.CHANGE_LANE_LEFT and record.rule == "gate"
    assert (
        plain.commanded == [Maneuver.CHANGE_LANE_LEFT]
        and not supervised.commanded[0].is_lane_change
    )
